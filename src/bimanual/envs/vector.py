"""N carry-the-ball environments stepped in one compiled call.

:class:`CarryBallVectorEnv` is a :class:`gymnasium.vector.VectorEnv` whose ``step`` runs
every sub-environment's ticks in one call of :func:`bimanual.sim.batch.step_batch` (the
tick's own compiled loop, no Python between environments or ticks); the actions, rewards and
observations are mapped for the whole batch at once in numpy. Python runs per sub-environment
only when one starts a new episode.

It behaves as ``gymnasium.vector.SyncVectorEnv`` over N :class:`~bimanual.envs.carry_ball.
CarryBallEnv` does, sample for sample (tested): ``reset(seed=s)`` seeds sub-environment
``i`` with ``s + i``, a finished sub-environment draws its next episode from its own
generator, and both autoreset modes behave as gymnasium's (``"NextStep"``, the default: the
step after the end returns the new episode's first observation with reward 0;
``"SameStep"``: the end's observation goes to ``info["final_obs"]``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from bimanual.envs.carry_ball import Problem, config_of
from bimanual.envs.config import ANALYTIC, EnvConfig
from bimanual.envs.episode import Episode, new_episode
from bimanual.envs.reward import step_rewards
from bimanual.envs.spaces import N_OBS, checked_actions, new_memory
from bimanual.sim.batch import N_SENSED, SENSED, loop_list, sensed_of, step_batch
from bimanual.sim.results import OUTCOME_OF_STATUS
from bimanual.tick.step import N_COLUMNS, RUNNING

_STATUS = SENSED["status"][0]


class CarryBallVectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """``num_envs`` carry-the-ball environments in one batch.

    Parameters
    ----------
    num_envs : int
        N, the batch's size.
    config : EnvConfig, optional
        As :class:`~bimanual.envs.carry_ball.CarryBallEnv`'s; keyword arguments override it.
    autoreset_mode : str or AutoresetMode
        ``"NextStep"`` (default) or ``"SameStep"``.
    """

    def __init__(
        self,
        num_envs: int,
        config: EnvConfig | None = None,
        *,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **overrides: Any,
    ) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs: must be an int >= 1, got {num_envs!r}")
        mode = AutoresetMode(autoreset_mode)
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode: only 'NextStep' and 'SameStep' are supported")
        chosen = config_of(config, overrides)
        if chosen.backend != ANALYTIC:
            raise ValueError(
                f"backend: the vector environment runs the analytic model, not "
                f"{chosen.backend!r} (gymnasium.make or a SyncVectorEnv of it runs MuJoCo)"
            )
        self.problem = p = Problem(chosen)
        self.num_envs = n = num_envs
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode}
        self.single_action_space = p.action_space
        self.single_observation_space = p.observation_space
        self.action_space = batch_space(p.action_space, n)
        self.observation_space = batch_space(p.observation_space, n)
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._episodes: list[Episode | None] = [None] * n
        self._loops: Any = None
        self._targets = np.zeros((n, p.base.n_ticks + 1, 3))
        self._window = np.zeros((p.ticks + 1, 3))
        self._steps = np.zeros(n, dtype=np.int64)  # agent steps done in the episode
        self._force0 = np.zeros(n)
        self._memory = new_memory(n)
        self._rec = np.zeros((n, p.ticks + 1, N_COLUMNS))
        self._sensed = np.zeros((n, N_SENSED))
        self._done = np.zeros(n, dtype=np.int64)
        self._last_rows = np.zeros((n, N_COLUMNS))
        self._obs = np.zeros((n, N_OBS), dtype=np.float32)
        self._autoreset = np.zeros(n, dtype=bool)

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """New episodes for every sub-environment; ``seed`` as ``SyncVectorEnv`` takes it."""
        n = self.num_envs
        seeds = [seed + i for i in range(n)] if isinstance(seed, int) else seed or [None] * n
        if len(seeds) != n:
            raise ValueError(f"seed: a list of {n} seeds is needed, got {len(seeds)}")
        infos: dict[str, Any] = {}
        for i, s in enumerate(seeds):
            if s is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(s)
            infos = self._add_info(infos, self._new_episode(i), i)
        self._autoreset[:] = False
        return self._observe(np.ones(n, dtype=bool)).copy(), infos

    def _new_episode(self, i: int) -> dict[str, Any]:
        """Sub-environment ``i``'s next episode, from its generator; returns its reset info."""
        rng = self._rngs[i]
        assert rng is not None
        previous = self._episodes[i]
        ep = new_episode(self.problem.base, self.problem.config, rng, None, previous)
        self._episodes[i] = ep
        if self._loops is None:
            self._loops = loop_list([ep.loop] * self.num_envs)
        if previous is None or ep.loop is not previous.loop:
            self._loops[i] = ep.loop
        self._targets[i] = ep.targets
        self._steps[i] = 0
        self._force0[i] = ep.force0
        self._last_rows[i] = ep.row0
        sensed_of(ep.state, ep.state.hand_l, self._sensed[i])
        return {"operator_seed": ep.operator_seed}

    def _observe(self, which: np.ndarray) -> np.ndarray:
        """Refresh the observations of the sub-environments ``which`` (a mask)."""
        obs = self.problem.observations.observe(
            self._sensed[which], self._last_rows[which], self._force0[which], self._obs[which]
        )
        self._obs[which] = obs
        return self._obs

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One agent period of every sub-environment, in one compiled call."""
        p = self.problem
        if self._loops is None:
            raise RuntimeError("CarryBallVectorEnv: call reset() before step()")
        infos: dict[str, Any] = {}
        restarting = self._autoreset.copy()  # NextStep: these start anew instead of stepping
        for i in np.flatnonzero(restarting):
            infos = self._add_info(infos, self._new_episode(int(i)), int(i))
        active = ~restarting
        shape = (self.num_envs, *p.action_shape)
        p.actions.memory(checked_actions(actions, shape), self._memory)
        starts = self._steps * p.ticks
        step_batch(
            self._loops, active, self._targets, starts, self._memory, p.ticks, self._window,
            self._rec, self._sensed, self._done,
        )  # fmt: skip
        ran = self._done > 0
        self._last_rows[ran] = self._rec[ran, self._done[ran]]
        terminated = active & (self._sensed[:, _STATUS] != RUNNING)
        rewards = step_rewards(
            self._rec, self._done, self._force0, terminated, p.n_steps - self._steps, p.weights
        )
        self._steps[active] += 1
        truncated = active & ~terminated & (self._steps >= p.n_steps)
        rewards = np.where(active, rewards, 0.0)
        self._observe(np.ones(self.num_envs, dtype=bool))
        ended = terminated | truncated
        for i in np.flatnonzero(ended):
            infos = self._end(int(i), infos)
        self._autoreset = ended & (self.autoreset_mode == AutoresetMode.NEXT_STEP)
        return self._obs.copy(), rewards, terminated, truncated, infos

    def _end(self, i: int, infos: dict[str, Any]) -> dict[str, Any]:
        """The info of sub-environment ``i``'s last step; SameStep starts its next episode."""
        status = int(self._sensed[i, _STATUS])
        info = {"outcome": OUTCOME_OF_STATUS[status]}
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            final = {"final_obs": self._obs[i].copy(), "final_info": info}
            infos = self._add_info(infos, final, i)
            info = self._new_episode(i)
            self._observe(np.arange(self.num_envs) == i)
        return self._add_info(infos, info, i)
