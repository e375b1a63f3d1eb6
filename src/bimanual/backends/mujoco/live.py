"""MuJoCo driven live: the teleoperation's backend on contact physics.

:class:`LiveEngine` is :class:`~bimanual.sim.live.LiveSimulation` (the device map, its
anchor, the catch-up of stalled periods, the events, the snapshot's fields, the rendered
force) with the plant of :class:`~bimanual.backends.mujoco.session.EngineSession`: each
control period runs the compiled MuJoCo loop's ticks toward the device's target, no Python
call per tick. The snapshot shows the engine's measured arms and its ball; a saved session
is a ``simulate --backend mujoco`` run directory (``engine.parquet`` too).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from bimanual.backends.mujoco.results import EngineResults, engine_columns
from bimanual.backends.mujoco.session import EngineSession
from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.backends.mujoco.world import World, build_world
from bimanual.scenario.loading import Scenario
from bimanual.sim.live import LiveSimulation, switched_loop
from bimanual.sim.results import OUTCOME_OF_STATUS, Results
from bimanual.tick.step import RUNNING

_BALL = engine_columns()["ball"]
#: Rows a session keeps while not recording: the last 20 s at 1 kHz (as the analytic ring).
_KEEP_ROWS = 20_000


class LiveEngine(LiveSimulation):
    """A live simulation on MuJoCo (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The scenario; its operator is ignored (the device is the operator).
    engine : MujocoTable
        The engine's settings.
    controller : str, optional
        A registered controller; the scenario's by default.
    """

    def __init__(
        self, scenario: Scenario, engine: MujocoTable, controller: str | None = None
    ) -> None:
        self.engine = engine
        self._recording = False
        self._world: World | None = None  # the world as built: every reset copies it
        self._session: EngineSession | None = None
        super().__init__(scenario, controller)
        # Load the compiled loop (numba's cache) now, with one tick that the reset discards:
        # its first call would otherwise stall the paced loop's first period.
        self.session.step(self.session.target[None])
        self.reset()

    @property
    def recording(self) -> bool:
        """Keep every tick for :meth:`save` (else the last 20 s)."""
        return self._recording

    @recording.setter
    def recording(self, value: bool) -> None:
        self._recording = value
        if self._session is not None:
            self._session.record = value

    @property
    def session(self) -> EngineSession:
        """The engine's loop (after :meth:`reset`)."""
        assert self._session is not None
        return self._session

    def reset(self) -> None:
        """Back to the initial state (on a copy of the world as built); a new recording."""
        if self._world is None:
            self._world = build_world(self.scenario, self.engine)
        self._session = EngineSession(
            self.scenario, self.engine, record=self._recording, keep_rows=_KEEP_ROWS,
            world=self._world,
        )  # fmt: skip
        self._state = self._session.state
        self._target = np.ascontiguousarray(self._session.target.copy())
        self._anchor: np.ndarray | None = None
        self._chunk = np.zeros((1, 3))
        self._events: list[dict[str, Any]] = []
        self._input_lost = False
        self._wall = 0.0

    def _switch_loop(self) -> None:
        """The engine controller's loop switched (:func:`~bimanual.sim.live.switched_loop`)."""
        control = self.session.control
        control.loop = switched_loop(self.scenario, control.loop.held.params, control.state)
        control.state, control.scratch = control.loop.held.state, control.loop.held.scratch
        self._state = control.state

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.session.ticks * self.dt

    @property
    def running(self) -> bool:
        """False once the ball is lost or the state diverged."""
        return self.session.running()

    @property
    def outcome(self) -> str | None:
        """None while the task goes on; the terminal outcome once it ended."""
        status = self.session.status
        return None if status == RUNNING else OUTCOME_OF_STATUS[status]

    def _advance(self, target: np.ndarray, n_ticks: int) -> None:
        if n_ticks < 1 or not self.running:
            return
        if self._chunk.shape[0] != n_ticks:
            self._chunk = np.empty((n_ticks, 3))
        if n_ticks == 1:
            self._chunk[0] = target
        else:  # caught-up periods share the move evenly (LiveSimulation._advance)
            share = np.arange(1, n_ticks + 1)[:, None] / n_ticks
            self._chunk[:] = self._target + share * (target - self._target)
            self._chunk[-1] = target
        start = time.perf_counter()
        self.session.step(self._chunk)
        self._wall += time.perf_counter() - start
        self._target = target.copy()
        if not self.running:
            self._events.append({**self.session.end_event(), "t": self.t})

    def _last_row(self) -> np.ndarray:
        return self.session.last_row

    def snapshot(self) -> dict[str, Any]:
        """The analytic snapshot's fields, with the engine's measured arms and ball."""
        snap = super().snapshot()
        row, c = self.session.last_row, self._cols
        q_l, q_f = row[c["q_l"]], row[c["q_f"]]
        snap.update(
            backend="mujoco",
            frames_left=self.scenario.leader.frame_positions(q_l).tolist(),
            frames_right=self.scenario.follower.frame_positions(q_f).tolist(),
            q_left=q_l.tolist(),
            q_right=q_f.tolist(),
            ball_center=self.session.last_extra[_BALL].tolist(),
        )
        return snap

    def results(self) -> Results:
        """Everything kept so far (while not recording, the last 20 s) as engine results."""
        rows, extra = self.session.recorded()
        outcome = self.outcome or ("input_lost" if self._input_lost else "completed")
        events = [*self._events]
        if outcome == "completed":
            events.append({"t": self.t, "event": "completed"})
        return EngineResults(
            self.scenario,
            rows,
            outcome,
            events,
            self._wall,
            engine=self.engine,
            extra=extra,
            contact_inverse_inertia=self.session.world.inverse_inertia,
        )
