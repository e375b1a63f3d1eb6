"""The vector env: one compiled call for N envs, equal to N single envs stepped one by one."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from bimanual.envs import ENV_ID, CarryBallEnv, CarryBallVectorEnv, EnvConfig
from bimanual.envs.config import RESIDUAL


def _actions(space: gym.Space, steps: int, seed: int) -> list[np.ndarray]:
    space.seed(seed)
    return [space.sample() for _ in range(steps)]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_single_envs_stepped_one_by_one(
    short: EnvConfig, mode: AutoresetMode
) -> None:
    """Across truncations (30-step episodes) and terminations (strong residual torques)."""
    config = EnvConfig(**{**short.__dict__, "action_mode": RESIDUAL, "residual_fraction": 0.3})
    n = 4
    ours = CarryBallVectorEnv(n, config, autoreset_mode=mode)
    reference = SyncVectorEnv([lambda: CarryBallEnv(config)] * n, autoreset_mode=mode)
    o1, i1 = ours.reset(seed=40)
    o2, i2 = reference.reset(seed=40)
    assert np.array_equal(o1, o2)
    assert np.array_equal(i1["operator_seed"], i2["operator_seed"])
    ended = {"terminated": 0, "truncated": 0}
    for a in _actions(ours.action_space, 75, seed=2):
        a = a * (np.arange(n)[:, None] >= 2)  # envs 0, 1 keep the ball, 2, 3 push hard
        r1 = ours.step(a)
        r2 = reference.step(a)
        for x, y in zip(r1[:4], r2[:4], strict=True):
            assert np.array_equal(x, y)
        ended["terminated"] += int(r1[2].sum())
        ended["truncated"] += int(r1[3].sum())
        if mode == AutoresetMode.SAME_STEP and "final_obs" in r1[4]:
            mask = r1[4]["_final_obs"]
            assert np.array_equal(mask, r2[4]["_final_obs"])
            for i in np.flatnonzero(mask):
                assert np.array_equal(r1[4]["final_obs"][i], r2[4]["final_obs"][i])
    assert ended["terminated"] > 0 and ended["truncated"] > 0


def test_make_vec_uses_the_batched_env(short: EnvConfig) -> None:
    envs = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", config=short)
    assert isinstance(envs.unwrapped, CarryBallVectorEnv)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (3, *envs.single_observation_space.shape)
    obs, rewards, terminated, truncated, _ = envs.step(envs.action_space.sample())
    assert envs.observation_space.contains(obs)
    assert rewards.shape == terminated.shape == truncated.shape == (3,)


def test_bad_vector_arguments(short: EnvConfig) -> None:
    with pytest.raises(ValueError, match=r"^num_envs: "):
        CarryBallVectorEnv(0, short)
    with pytest.raises(ValueError, match=r"^agent_rate_hz: "):
        CarryBallVectorEnv(2, short, agent_rate_hz=7.0)
