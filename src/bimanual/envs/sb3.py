"""The vector environment as a Stable-Baselines3 ``VecEnv`` (needs the ``[learn]`` extra).

Stable-Baselines3 steps its own ``VecEnv`` interface, not Gymnasium's ``VectorEnv``: this
adapter runs :class:`~bimanual.envs.vector.CarryBallVectorEnv` in its ``"SameStep"``
autoreset mode (what SB3 expects) and hands SB3 the end of an episode as it wants it,
``terminal_observation`` and ``TimeLimit.truncated`` in each ended environment's info. No
sub-environment runs in a Python loop or a subprocess: the batch is one compiled call.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

from bimanual.envs.config import EnvConfig
from bimanual.envs.vector import CarryBallVectorEnv


class CarryBallVecEnv(VecEnv):
    """``num_envs`` carry-the-ball environments for SB3 (configuration as the vector env's)."""

    def __init__(self, num_envs: int, config: EnvConfig | None = None, **overrides: Any) -> None:
        self.batch = CarryBallVectorEnv(
            num_envs, config, autoreset_mode=AutoresetMode.SAME_STEP, **overrides
        )
        super().__init__(
            num_envs, self.batch.single_observation_space, self.batch.single_action_space
        )
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        """New episodes; the seed set by ``seed()`` (if any) seeds environment i with s + i."""
        seed = self._seeds[0]
        obs, _ = self.batch.reset(seed=seed)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Keep the actions for :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """One batched step; ended environments start anew in the same step."""
        assert self._actions is not None
        obs, rewards, terminated, truncated, info = self.batch.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i] = {
                "terminal_observation": info["final_obs"][i],
                "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
                "outcome": info["final_info"]["outcome"][i],
            }
        return obs, rewards.astype(np.float32), dones, infos

    def close(self) -> None:
        """Nothing to release."""

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The batch's attribute, once per requested environment."""
        return [getattr(self.batch, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the batch."""
        setattr(self.batch, attr_name, value)

    def env_method(
        self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any
    ) -> list[Any]:
        """Call a method of the batch, once per requested environment."""
        return [
            getattr(self.batch, method_name)(*args, **kwargs) for _ in self._get_indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """No sub-environment is wrapped."""
        return [False for _ in self._get_indices(indices)]
