"""The ``[learn]`` extra: PPO trains on the SB3 adapter, saves, reloads and is evaluated.

Skipped, and only then, when Stable-Baselines3 or torch is not installed (``pip install -e
'.[learn]'``; CI installs it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bimanual.envs import EnvConfig

pytest.importorskip("torch")
sb3 = pytest.importorskip("stable_baselines3")


def test_ppo_trains_saves_and_is_evaluated_against_the_controllers(
    short: EnvConfig, tmp_path: Path
) -> None:
    from bimanual.envs.evaluate import EVAL_METRICS, evaluate, markdown
    from bimanual.envs.sb3 import sb3_vec_env

    env = sb3_vec_env(4, short)
    env.seed(0)
    model = sb3.PPO("MlpPolicy", env, n_steps=16, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=128)  # 128 steps of 4 envs: episodes of 30 steps end and restart
    assert model.num_timesteps == 128
    model.save(tmp_path / "policy.zip")
    loaded = sb3.PPO.load(tmp_path / "policy.zip", device="cpu")
    obs = env.reset()
    assert np.array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )

    def policy(o: np.ndarray) -> np.ndarray:
        return loaded.predict(o, deterministic=True)[0]

    def stiff(o: np.ndarray) -> np.ndarray:
        return np.ones(14, dtype=np.float32)

    policies = {"ppo": policy, "x4": stiff}
    result = evaluate(policies, short, seeds=[1, 2, 3], processes=1)
    assert result["variants"] == ["ppo", "x4", "pd-ff", "fuzzy-pd-ff"]
    assert len(result["rows"]) == 12
    assert sum(result["outcomes"]["x4"].values()) == 3  # x4 gains may lose the ball: counted
    table = result["statistics"][EVAL_METRICS[-1]]  # the start-up window: 0.3 s runs
    assert table["per_variant"]["pd-ff"]["n"] == 3
    assert table["versus"]["pd-ff"]["operators"] == ["human-1", "human-2", "human-3"]
    assert "| ppo |" in markdown(result)


def test_sb3_adapter_hands_sb3_the_ends_of_episodes(short: EnvConfig) -> None:
    from bimanual.envs.sb3 import sb3_vec_env

    env = sb3_vec_env(2, short)
    env.seed(1)
    obs = env.reset()
    ends = []
    for _ in range(31):  # 30 steps an episode: the 30th ends both
        obs, rewards, dones, infos = env.step(np.zeros((2, 14), dtype=np.float32))
        ends.append(dones.copy())
        if dones.any():
            assert all(infos[i]["TimeLimit.truncated"] for i in np.flatnonzero(dones))
            assert all(infos[i]["terminal_observation"].shape == obs[i].shape for i in range(2))
            assert all(infos[i]["outcome"] == "completed" for i in range(2))
    assert [bool(d.all()) for d in ends].index(True) == 29
    assert rewards.dtype == np.float32 and obs.shape == (2, 19)
