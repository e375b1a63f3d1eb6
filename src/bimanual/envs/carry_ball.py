"""``bimanual/CarryBall-v0``: keep the ball between the hands while a human moves the leader.

The agent is the follower's controller, or part of it: every agent period it sets the gain
multipliers of PD + feed-forward, or a residual torque on top (:mod:`bimanual.envs.spaces`),
and the scenario's compiled loop (:func:`bimanual.tick.step.run_ticks`, the one ``simulate``
runs) advances ``control_rate_hz / agent_rate_hz`` ticks with the action held. An episode is
one seeded human-like operator (:mod:`bimanual.envs.episode`); it terminates when the ball is
dropped or damaged or the state diverges, and is truncated at its duration. The reward is in
:mod:`bimanual.envs.reward`, the configuration in :class:`~bimanual.envs.config.EnvConfig`.

With ``backend="mujoco"`` (``gymnasium.make("bimanual/CarryBall-v0", backend="mujoco")``) the
plant is MuJoCo's (:class:`~bimanual.backends.mujoco.session.EngineSession`, the compiled
MuJoCo loop advanced one agent step at a time): the same spaces, reward, episodes and
results, the ball a rigid body held by contact and friction.

With ``record=True`` the environment keeps the episode's recording, and :meth:`results`
gives it as the :class:`~bimanual.sim.results.Results` of a ``simulate`` run: the same
metrics, the same paired statistics (:mod:`bimanual.envs.evaluate`).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded

from bimanual.ball import ball_state
from bimanual.envs.config import MUJOCO, EnvConfig, refuse_renamed_fields
from bimanual.envs.episode import Episode, base_scenario, new_episode
from bimanual.envs.reward import CostWeights, step_rewards
from bimanual.envs.spaces import (
    N_OBS,
    ActionMap,
    ObservationMap,
    action_space,
    checked_actions,
    new_memory,
    observation_space,
)
from bimanual.scenario.loading import Scenario
from bimanual.sim.batch import N_SENSED, sensed_of
from bimanual.sim.results import OUTCOME_OF_STATUS, Results, outcome_event
from bimanual.tick.step import N_COLUMNS, RUNNING, run_ticks

if TYPE_CHECKING:
    from bimanual.backends.mujoco.settings import MujocoTable


class Problem:
    """What the single and the vector environment share: the base scenario and the maps.

    Parameters
    ----------
    config : EnvConfig
        Checked here (``ValueError`` naming the argument).
    """

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self.base: Scenario = base_scenario(config)
        time = self.base.config.time
        config.check(time.control_rate_hz, time.duration_s)
        self.ticks = config.ticks_per_step(time.control_rate_hz)
        self.n_steps = round(self.base.n_ticks / self.ticks)
        torque_limit = np.asarray(self.base.config.follower.torque_limit_nm, dtype=float)
        self.actions = ActionMap(config, torque_limit)
        self.observations = ObservationMap(config, self.ticks * self.base.dt)
        self.weights = CostWeights.of(config, torque_limit)
        self.action_space = action_space(config)
        self.action_shape: tuple[int, ...] = (self.action_space.shape[0],)
        self.observation_space = observation_space()
        self.engine = engine_of(config, self.base)


def engine_of(config: EnvConfig, base: Scenario) -> MujocoTable | None:
    """The MuJoCo engine's settings of ``backend="mujoco"`` (None: the analytic model).

    The extra's absence, a scenario the engine does not model and a bad engine file are
    refused here, in one line, before any episode.
    """
    if config.backend != MUJOCO:
        return None
    from bimanual.backends.mujoco import load_engine_config
    from bimanual.backends.mujoco.closed_loop import check_supported
    from bimanual.backends.mujoco.library import mujoco

    mujoco()
    check_supported(base)
    return load_engine_config(config.engine)


def config_of(config: EnvConfig | None, overrides: dict[str, Any]) -> EnvConfig:
    """``config`` (the defaults if None) with keyword ``overrides`` (gymnasium.make's kwargs).

    A former field name is refused by a one-line InputError naming the new one.
    """
    refuse_renamed_fields(overrides)
    return replace(config or EnvConfig(), **overrides)


class CarryBallEnv(gym.Env[np.ndarray, np.ndarray]):
    """The carry-the-ball task for one follower (see the module docstring).

    Parameters
    ----------
    config : EnvConfig, optional
        The task's configuration; keyword arguments override its fields
        (``gymnasium.make("bimanual/CarryBall-v0", action_mode="residual")``).
    record : bool
        Keep every episode's recording for :meth:`results`.
    """

    # Gymnasium declares metadata an instance variable of Env, so no ClassVar here
    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self, config: EnvConfig | None = None, *, record: bool = False, **overrides: Any
    ) -> None:
        self.problem = Problem(config_of(config, overrides))
        self.action_space = self.problem.action_space
        self.observation_space = self.problem.observation_space
        self.record = record
        p = self.problem
        self._rec = np.zeros((1, p.ticks + 1, N_COLUMNS))
        self._sensed = np.zeros((1, N_SENSED))
        self._memory = new_memory(1)
        self._obs = np.zeros((1, N_OBS), dtype=np.float32)
        self._episode: Episode | None = None
        self._step = 0
        self._ended = False
        self._last_row = np.zeros(N_COLUMNS)
        self._rows: list[np.ndarray] = []

    @property
    def episode(self) -> Episode:
        """The current episode (after :meth:`reset`)."""
        if self._episode is None:
            raise RuntimeError("CarryBallEnv: call reset() before step()")
        return self._episode

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Draw a new episode; ``options={"operator_seed": s}`` picks its operator."""
        super().reset(seed=seed)
        forced = (options or {}).get("operator_seed")
        p = self.problem
        ep = new_episode(
            p.base, p.config, self.np_random, forced, self._episode, p.engine, self.record
        )
        self._episode, self._step, self._ended = ep, 0, False
        self._last_row = ep.row0.copy()
        self._rows = [ep.row0[None].copy()] if self.record else []
        sensed_of(ep.state, ep.state.hand_l, self._sensed[0])
        return self._observe(), {"operator_seed": ep.operator_seed}

    def _observe(self) -> np.ndarray:
        force0 = np.array([self.episode.force0])
        self.problem.observations.observe(self._sensed, self._last_row[None], force0, self._obs)
        return self._obs[0].copy()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Hold ``action`` over one agent period: ``ticks_per_step`` ticks of the loop.

        Raises
        ------
        gymnasium.error.ResetNeeded
            After the episode ended (terminated or truncated), until :meth:`reset`.
        ValueError
            If ``action`` is not a finite array of the action space's shape.
        """
        ep, p = self.episode, self.problem
        if self._ended:
            raise ResetNeeded("CarryBallEnv: the episode has ended; call reset() before step()")
        a = checked_actions(action, p.action_shape)
        ep.state.memory[:] = p.actions.memory(a[None], self._memory)[0]
        hand_l0 = ep.state.hand_l.copy()
        k = self._step * p.ticks
        if ep.session is None:
            done = int(run_ticks(ep.loop, ep.targets[k : k + p.ticks + 1], self._rec[0], p.ticks))
            status = int(ep.state.status[0])
        else:
            done = ep.session.step(ep.targets[k + 1 : k + p.ticks + 1])
            self._rec[0, 1 : done + 1] = ep.session.chunk_rows[1 : done + 1]
            status = ep.session.status
        sensed_of(ep.state, hand_l0, self._sensed[0])
        if done:
            self._last_row = self._rec[0, done].copy()
        if self.record and ep.session is None:
            self._rows.append(self._rec[0, 1 : done + 1].copy())
        terminated = status != RUNNING
        reward = step_rewards(
            self._rec,
            np.array([done]),
            np.array([ep.force0]),
            np.array([terminated]),
            np.array([p.n_steps - self._step]),
            p.weights,
        )[0]
        self._step += 1
        truncated = not terminated and self._step >= p.n_steps
        self._ended = terminated or truncated
        info = {"outcome": OUTCOME_OF_STATUS[status]} if terminated or truncated else {}
        return self._observe(), float(reward), terminated, truncated, info

    def results(self) -> Results:
        """The recorded episode as a ``simulate`` run's results (needs ``record=True``)."""
        if not self.record:
            raise RuntimeError("CarryBallEnv: results() needs record=True")
        ep = self.episode
        if ep.session is not None:  # it kept every row: an EngineResults, engine.parquet too
            return ep.session.results()
        data = np.concatenate(self._rows)
        status = int(ep.state.status[0])
        if status == RUNNING:
            events = [{"t": float(data[-1, 0]), "event": "completed"}]
        else:
            ball = ep.scenario.ball
            events = [outcome_event(status, data[-1], lambda delta: ball_state(ball, delta))]
        return Results(ep.scenario, data, OUTCOME_OF_STATUS[status], events)
