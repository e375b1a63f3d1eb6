r"""The compiled MuJoCo loop stepped a few ticks at a time, the leader's targets given per call.

:func:`~bimanual.backends.mujoco.closed_loop.simulate_engine` runs a whole run whose leader
targets are known before it starts. The Gymnasium environment (an action between agent
steps) and the live teleoperation (a device position between control periods) know the
next targets only as they come: :class:`EngineSession` advances the same compiled loop
(:func:`~bimanual.backends.mujoco.compiled_loop.engine_ticks`, its per-tick kernel, no
Python call per tick) ``m`` ticks per call, on targets :math:`x_{k+1}, \dots, x_{k+m}`
passed with the call, from the session's last target :math:`x_k`.

The kernel reads row :math:`j` of its recording and writes row :math:`j + 1`; a call runs
ticks :math:`0 .. m - 1` of a chunk whose row 0 is the session's last row and whose target
0 its last target, so that the kernel sees what it sees in a whole run at tick :math:`k`.
Only the time column depends on the tick's index in the chunk: it is written again as
:math:`(k + j + 1)\,\Delta t`, the product the kernel forms in a whole run. So a session fed
a run's targets in chunks of any sizes records that run to the bit
(``tests/mujoco/test_mujoco_session.py``).
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections import deque
from typing import Any

import numpy as np

from bimanual.backends.mujoco.closed_loop import (
    SENSED,
    check_supported,
    repeat_last_sensed,
    run_end_event,
)
from bimanual.backends.mujoco.compiled_loop import (
    engine_args,
    engine_start,
    engine_ticks,
)
from bimanual.backends.mujoco.controllers import EngineController
from bimanual.backends.mujoco.native import MAX_CONTACTS
from bimanual.backends.mujoco.results import ENGINE_SIGNALS, EngineResults, engine_columns
from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.backends.mujoco.world import World, build_world
from bimanual.scenario.loading import Scenario
from bimanual.sim.results import OUTCOME_OF_STATUS
from bimanual.tick.step import N_COLUMNS, RUNNING, TickState, signal_slices

_COLS = signal_slices()
_T = _COLS["t"].start
_BALL = engine_columns()["ball"]
#: Width of a row of the engine's own signals.
N_EXTRA = sum(w for _, w in ENGINE_SIGNALS)


def copy_world(world: World) -> World:
    """``world`` with a copy of its data (``mj_copyData``): the model is shared, which no
    step changes, so a run on the copy is a run on a world built anew (tested)."""
    return dataclasses.replace(world, data=copy.copy(world.data))


class EngineSession:
    """A MuJoCo closed loop of ``scenario`` advanced by :meth:`step` (module docstring).

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (its operator is not used: the targets come with each call).
    config : MujocoTable
        The engine's settings.
    target0 : ndarray (3,)
        The leader's first target [m, root frame] (row 0's ``x_cmd``); by default the
        leader's starting hand.
    record : bool
        Keep every row for :meth:`results`; otherwise only the last ``keep_rows``.
    keep_rows : int
        Rows kept while not recording (a live session's memory stays flat).
    world : World, optional
        A world of ``scenario`` and ``config`` that no run has stepped, whose data the
        session copies (:func:`copy_world`) instead of compiling the world again (~25 ms).

    Attributes
    ----------
    ticks : int
        Ticks run so far.
    last_row, last_extra : ndarray
        The latest recorded row (the analytic columns) and its engine columns.
    chunk_rows, chunk_extra : ndarray
        The last :meth:`step`'s rows ``1 .. ran`` (row 0 the row before it).
    """

    def __init__(
        self,
        scenario: Scenario,
        config: MujocoTable,
        target0: np.ndarray | None = None,
        *,
        record: bool = True,
        keep_rows: int = 20_000,
        world: World | None = None,
    ) -> None:
        check_supported(scenario)
        self.scenario, self.config = scenario, config
        self.dt = scenario.dt
        self.world = build_world(scenario, config) if world is None else copy_world(world)
        self.control = EngineController(scenario)
        self.eng = engine_args(self.world, scenario, config)
        first = scenario.leader.fk(scenario.q0_leader)[:3, 3] if target0 is None else target0
        self._targets = np.zeros((2, 3))
        self._targets[0] = first
        self.chunk_rows = np.zeros((2, N_COLUMNS))
        self.chunk_extra = np.zeros((2, N_EXTRA))
        st = self.control.state
        engine_start(self.eng, self._targets, self.chunk_rows, self.chunk_extra, st.q_d, st.dq_d)
        self.ticks = 0
        self.record, self.keep_rows = record, keep_rows
        self._kept: deque[tuple[np.ndarray, np.ndarray]] = deque(
            [(self.chunk_rows[:1].copy(), self.chunk_extra[:1].copy())]
        )
        self._kept_rows = 1
        self.last_row, self.last_extra = self.chunk_rows[0].copy(), self.chunk_extra[0].copy()
        self._ball0 = self.last_extra[_BALL].copy()
        self.wall_s = 0.0  # wall time inside the compiled loop [s]

    @property
    def state(self) -> TickState:
        """The controller's state (the leader's command ``q_l``, the reference, the law's
        ``memory``, which an agent writes before a step)."""
        return self.control.state

    @property
    def target(self) -> np.ndarray:
        """The leader's last target [m]."""
        return self._targets[0]

    @property
    def status(self) -> int:
        """The run's status code (:mod:`bimanual.tick.step`)."""
        return int(self.eng.state[0])

    def running(self) -> bool:
        """True while no terminal event ended the run."""
        return self.status == RUNNING

    def step(self, targets: np.ndarray) -> int:
        """Run ``len(targets)`` ticks, tick :math:`i` toward ``targets[i]`` [m] (fewer if the
        run ends; none after it ended); return how many ran."""
        targets = np.asarray(targets, dtype=np.float64)
        m = targets.shape[0]
        if m < 1 or not self.running():
            return 0
        self._reserve(m)
        chunk_t, rows, extra = self._targets[: m + 1], self.chunk_rows[: m + 1], self.chunk_extra
        chunk_t[1:] = targets
        rows[0], extra[0] = self.last_row, self.last_extra
        start = time.perf_counter()
        ran = int(engine_ticks(self.control.loop, self.eng, chunk_t, rows, extra[: m + 1], 0, m))
        self.wall_s += time.perf_counter() - start
        if ran < 0:
            raise RuntimeError(f"MuJoCo reported more than {MAX_CONTACTS} contacts")
        # the time column as a whole run's kernel writes it: (k + j + 1) dt
        if ran == 1:  # a live period: no array made for one value
            rows[1, _T] = (self.ticks + 1) * self.dt
        else:
            rows[1 : ran + 1, _T] = np.arange(self.ticks + 1, self.ticks + ran + 1) * self.dt
        self.ticks += ran
        if ran:
            # the chunk's row 0 is the last row kept: its sensors were read by this call's
            # first tick (the kernel wrote them there), so they go into the row kept
            kept = self._kept[-1][0]
            for name in SENSED:
                kept[-1, _COLS[name]] = rows[0, _COLS[name]]
            # the new last row, which no tick has read yet, repeats the row before, as a
            # whole run's last row does (not what a longer chunk left in the buffer)
            repeat_last_sensed(rows[: ran + 1])
            self._targets[0] = chunk_t[ran]
            self.last_row, self.last_extra = rows[ran].copy(), extra[ran].copy()
            self._keep(rows[1 : ran + 1], extra[1 : ran + 1])
        return ran

    def _reserve(self, m: int) -> None:
        """Chunk buffers of at least ``m + 1`` rows, C-contiguous (one compiled type)."""
        if self.chunk_rows.shape[0] < m + 1:
            target0 = self._targets[0].copy()
            self._targets = np.zeros((m + 1, 3))
            self._targets[0] = target0
            self.chunk_rows = np.zeros((m + 1, N_COLUMNS))
            self.chunk_extra = np.zeros((m + 1, N_EXTRA))

    def _keep(self, rows: np.ndarray, extra: np.ndarray) -> None:
        """Keep the chunk's rows (all of them while recording, else the latest ones)."""
        self._kept.append((rows.copy(), extra.copy()))
        self._kept_rows += len(rows)
        while not self.record and self._kept_rows - len(self._kept[0][0]) >= self.keep_rows:
            self._kept_rows -= len(self._kept.popleft()[0])

    def recorded(self) -> tuple[np.ndarray, np.ndarray]:
        """The rows kept (all since the start while recording) and their engine columns."""
        return (
            np.concatenate([r for r, _ in self._kept]),
            np.concatenate([e for _, e in self._kept]),
        )

    def end_event(self) -> dict[str, Any]:
        """The timed event of the run's end (``completed`` while it runs)."""
        t = self.ticks * self.dt
        if self.running():
            return {"t": t, "event": "completed"}
        return run_end_event(self.status, t, self.last_row, self.last_extra, self._ball0)

    def results(
        self, events: list[dict[str, Any]] | None = None, outcome: str | None = None
    ) -> EngineResults:
        """The rows kept as a ``simulate --backend mujoco`` run's results.

        ``events`` precede the end's event; ``outcome`` replaces the run's status's (e.g.
        ``input_lost``).
        """
        rows, extra = self.recorded()
        return EngineResults(
            self.scenario,
            rows,
            outcome or OUTCOME_OF_STATUS[self.status],
            [*(events or []), self.end_event()],
            self.wall_s,
            engine=self.config,
            extra=extra,
            contact_inverse_inertia=self.world.inverse_inertia,
        )
