"""The reactive operator's stage in the loop: the operator's tick between two of the robot's.

A reactive operator's handle depends on the force the simulation renders, so its targets
cannot be made before the run (``sim/run.py`` ``operator_targets``). :class:`ReactiveStepper`
runs the loop one tick at a time instead: before tick ``j`` it hands the ball's force at
:math:`t_j` (the recording's row ``j``, column ``force``) to the operator's tick
(:func:`bimanual.operator.reactive.reactive_tick`: the channel, the passivity port, the
hand), whose target for :math:`t_{j+1}` the robot's tick (:func:`~bimanual.tick.step.run_ticks`
with ``n = 1``) then moves the leader to. The compiled tick itself is unchanged, so every
other operator's run is too (``scripts/trace_digests.py --check``); the operator's own signals
are its trace (:data:`bimanual.operator.reactive.TRACE`), one row per recorded row.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bimanual._jit import compiled
from bimanual.operator.reactive import Arm, Stage, reactive_tick, trace_slices
from bimanual.tick.step import run_ticks, signal_slices

_F0, _F1 = signal_slices()["force"].start, signal_slices()["force"].stop
_H0, _H1 = signal_slices()["hand_l"].start, signal_slices()["hand_l"].stop
_HANDLE = trace_slices()["handle"]


class ReactiveStepper:
    """Runs a loop tick by tick with a reactive operator (its ``stage`` and ``trace``).

    ``trace`` holds the plan of every tick and the state at :math:`t_0`
    (:func:`bimanual.operator.reactive.start_trace`); each call continues from the tick
    the last one reached, so a run in chunks is the run in one call.
    """

    def __init__(
        self, stage: Stage, trace: np.ndarray, arm: Arm, reference_at_start: bool = False
    ) -> None:
        self.stage = stage
        self.trace = trace
        self.arm = arm  #: the human's arm the stage was made for (for its record)
        #: render the force's change from the run's first row (``stage.reference`` set then)
        self.reference_at_start = reference_at_start
        self.done = 0
        self._pair = np.zeros((2, 3))
        self._pair[1] = self.first_target()

    def first_target(self) -> np.ndarray:
        """The leader's target at :math:`t_0`: the handle's start, mapped to the root frame."""
        st = self.stage
        return np.asarray(st.origin + st.scale * st.rotation @ self.trace[0, _HANDLE])

    def __call__(self, loop: Any, rec: np.ndarray, m: int) -> int:
        """Run up to ``m`` ticks; ``rec[0]`` holds the current row, ``rec[1..m]`` receive the
        next. Returns the ticks run (fewer when the run ended)."""
        m = min(m, self.trace.shape[0] - 1 - self.done)
        if self.done == 0 and self.reference_at_start:
            self.stage.reference[:] = rec[0, _F0:_F1]
        ran = int(reactive_ticks(loop, self.stage, self.trace, self.done, self._pair, rec, m))
        self.done += ran
        return ran


@compiled
def reactive_ticks(loop, stage, trace, j0, pair, rec, m):
    """:class:`ReactiveStepper`'s ticks ``j0 .. j0 + m - 1``, compiled: per tick the
    operator's tick, then the robot's (:func:`~bimanual.tick.step.run_ticks`, one tick).

    One call from Python a chunk, not two a tick: called from Python, each of the ~20 000
    ticks of a 20 s run paid ~0.6 ms unboxing the stage and the loop's handle (measured:
    2.5 s of wall time for a 4 s run, against 0.13 s for a scripted operator).
    """
    for i in range(m):
        for r in range(3):
            pair[0, r] = pair[1, r]
        reactive_tick(stage, trace, j0 + i, rec[i, _F0:_F1], rec[i, _H0:_H1], pair[1])
        if run_ticks(loop, pair, rec[i : i + 2], 1) == 0:
            return i
    return m
