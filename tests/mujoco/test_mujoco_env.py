"""``gymnasium.make(..., backend="mujoco")``: Gymnasium's checker, and the plant it steps."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.backends.mujoco.results import EngineResults
from bimanual.envs import ENV_ID, CarryBallEnv, CarryBallVectorEnv, EnvConfig
from bimanual.experiments.comparison import human_operator
from bimanual.scenario.loading import Scenario

#: 0.1 s episodes: 10 agent steps of 10 ticks.
DURATION_S = 0.1


def test_gymnasium_make_on_mujoco_passes_check_env(paper: Scenario) -> None:
    env = gym.make(ENV_ID, scenario=paper, duration_s=DURATION_S, backend="mujoco")
    assert isinstance(env.unwrapped, CarryBallEnv)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)


def test_a_zero_action_episode_is_the_pd_ff_run_on_mujoco(
    paper: Scenario, engine: MujocoTable
) -> None:
    """Zero gain multipliers are pd-ff's gains: the episode is ``simulate --backend mujoco``
    of pd-ff on the episode's operator, row for row (the same compiled loop, in agent steps),
    also as the second episode, on a copy of the first one's world."""
    config = EnvConfig(scenario=paper, duration_s=DURATION_S, backend="mujoco")
    env = CarryBallEnv(config, record=True)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for operator in (3, 7):  # the second episode's world is a copy of the first one's
        env.reset(seed=0, options={"operator_seed": operator})
        steps = 1
        while not any(env.step(zero if operator == 7 else zero + 1)[2:4]):
            steps += 1
        assert steps == 10
    ours = env.results()
    pd_ff = paper.with_overrides({"time.duration_s": DURATION_S}).with_controller("pd-ff")
    reference = simulate_engine(pd_ff, engine, human_operator(pd_ff, 7))
    assert isinstance(ours, EngineResults)
    assert ours.outcome == reference.outcome == "completed"
    assert np.array_equal(ours.data, reference.data)
    assert np.array_equal(ours.extra, reference.extra)


def test_the_backend_is_checked(paper: Scenario) -> None:
    with pytest.raises(ValueError, match=r"^backend: unknown backend 'mujuco'"):
        CarryBallEnv(EnvConfig(scenario=paper, duration_s=DURATION_S), backend="mujuco")
    with pytest.raises(ValueError, match=r"^engine: the MuJoCo backend's setting"):
        CarryBallEnv(EnvConfig(scenario=paper, duration_s=DURATION_S), engine="x.toml")
    with pytest.raises(ValueError, match=r"^backend: the vector environment runs the analytic"):
        CarryBallVectorEnv(2, EnvConfig(scenario=paper, duration_s=DURATION_S, backend="mujoco"))
