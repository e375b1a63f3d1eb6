"""Gymnasium environments over the compiled tick: ``bimanual/CarryBall-v0``.

Importing this package registers the environment with Gymnasium::

    import gymnasium as gym
    import bimanual.envs  # noqa: F401  (registers bimanual/CarryBall-v0)

    env = gym.make("bimanual/CarryBall-v0", action_mode="gains", agent_rate_hz=100.0)
    envs = gym.make_vec(
        "bimanual/CarryBall-v0", num_envs=64, vectorization_mode="vector_entry_point"
    )

- :class:`~bimanual.envs.carry_ball.CarryBallEnv`: one follower (:mod:`~bimanual.envs.carry_ball`);
- :class:`~bimanual.envs.vector.CarryBallVectorEnv`: N of them in one compiled call;
- :class:`~bimanual.envs.config.EnvConfig`: the action mode, the agent's rate, the reward's
  weights, the observation's units and the randomisation ranges;
- :mod:`~bimanual.envs.evaluate`: a policy against ``pd-ff`` and ``fuzzy-pd-ff`` on held-out
  operators, with the paired statistics of ``bimanual compare``.
"""

from gymnasium.envs.registration import register, registry

from bimanual.envs.carry_ball import CarryBallEnv
from bimanual.envs.config import ACTION_MODES, TRAINING_SEEDS, EnvConfig, Range
from bimanual.envs.vector import CarryBallVectorEnv

ENV_ID = "bimanual/CarryBall-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="bimanual.envs.carry_ball:CarryBallEnv",
        vector_entry_point="bimanual.envs.vector:CarryBallVectorEnv",
    )

__all__ = [
    "ACTION_MODES",
    "ENV_ID",
    "TRAINING_SEEDS",
    "CarryBallEnv",
    "CarryBallVectorEnv",
    "EnvConfig",
    "Range",
]
