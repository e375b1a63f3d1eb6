"""The vector environment as a Stable-Baselines3 ``VecEnv`` (needs the ``[learn]`` extra).

Stable-Baselines3 steps its own ``VecEnv`` interface, not Gymnasium's ``VectorEnv``:
:func:`sb3_vec_env` runs :class:`~bimanual.envs.vector.CarryBallVectorEnv` in its
``"SameStep"`` autoreset mode (what SB3 expects) and hands SB3 the end of an episode as it
wants it, ``terminal_observation`` and ``TimeLimit.truncated`` in each ended environment's
info. No sub-environment runs in a Python loop or a subprocess: the batch is one compiled call.

Stable-Baselines3 is imported when the adapter is made, not with this module, so that the
package imports whole without the extra.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode

from bimanual.envs.config import EnvConfig
from bimanual.envs.vector import CarryBallVectorEnv


def sb3_vec_env(num_envs: int, config: EnvConfig | None = None, **overrides: Any) -> Any:
    """``num_envs`` carry-the-ball environments as an SB3 ``VecEnv`` (configured as the batch)."""
    from stable_baselines3.common.vec_env import VecEnv  # the [learn] extra

    class CarryBallVecEnv(VecEnv):
        """The batch behind SB3's interface."""

        def __init__(self) -> None:
            self.batch = CarryBallVectorEnv(
                num_envs, config, autoreset_mode=AutoresetMode.SAME_STEP, **overrides
            )
            b = self.batch
            super().__init__(num_envs, b.single_observation_space, b.single_action_space)
            self._actions: np.ndarray | None = None

        def reset(self) -> np.ndarray:
            """New episodes; a seed set by ``seed(s)`` seeds environment i with s + i."""
            obs, _ = self.batch.reset(seed=self._seeds[0])
            self._reset_seeds()
            return obs

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = actions

        def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
            """One batched step; ended environments start anew in the same step."""
            assert self._actions is not None
            obs, rewards, terminated, truncated, info = self.batch.step(self._actions)
            return (
                obs,
                rewards.astype(np.float32),
                terminated | truncated,
                _infos(info, terminated, truncated),
            )

        def close(self) -> None:
            """Nothing to release."""

        def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
            return [getattr(self.batch, attr_name) for _ in self._get_indices(indices)]

        def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
            setattr(self.batch, attr_name, value)

        def env_method(
            self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any
        ) -> list[Any]:
            method = getattr(self.batch, method_name)
            return [method(*args, **kwargs) for _ in self._get_indices(indices)]

        def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
            return [False for _ in self._get_indices(indices)]

    return CarryBallVecEnv()


def _infos(
    info: dict[str, Any], terminated: np.ndarray, truncated: np.ndarray
) -> list[dict[str, Any]]:
    """SB3's per-environment infos from the vector env's SameStep ``info``."""
    infos: list[dict[str, Any]] = [{} for _ in range(terminated.shape[0])]
    for i in np.flatnonzero(terminated | truncated):
        infos[i] = {
            "terminal_observation": info["final_obs"][i],
            "TimeLimit.truncated": bool(truncated[i] and not terminated[i]),
            "outcome": info["final_info"]["outcome"][i],
        }
    return infos
