"""A live simulation: the compiled loop of :func:`bimanual.sim.run.simulate`, fed tick by tick.

The teleoperation session (:class:`bimanual.teleop.session.TeleopSession`, through its
backend adapter :mod:`bimanual.teleop.simulation`) calls :meth:`LiveSimulation.step` with
each device position as it arrives; the simulation maps it through the scenario's device map,
runs the ticks, records them, and reports a JSON-ready :meth:`LiveSimulation.snapshot` for
the viewer. Any live simulation can be saved as a run directory and replayed offline.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from bimanual.ball import BALL_STATES, ball_state
from bimanual.control import controller_names, get_controller
from bimanual.errors import InputError
from bimanual.rundir import RunDir
from bimanual.scenario.loading import Scenario
from bimanual.sim.results import OUTCOME_OF_STATUS, Results, outcome_event
from bimanual.sim.run import initial_state, law_fields, tick_inputs
from bimanual.tick.loop import make_loop
from bimanual.tick.step import (
    N_COLUMNS,
    RUNNING,
    record_start,
    run_ticks,
    signal_slices,
)

#: Rows per recording block: 10 s at 1 kHz (10.5 MB); blocks are added as the simulation runs.
_BLOCK_ROWS = 10_000
#: Blocks kept while the session does not record: a ring of the last 10-20 s (21 MB), reused
#: in place, so a live session's memory stays flat however long it runs (the page needs only
#: the last row). While recording every block is kept, for the run directory.
_RING_BLOCKS = 2


def limit_force(force: np.ndarray, limit_n: float) -> np.ndarray:
    """The force a device is asked to render: ``force`` scaled down to ``limit_n`` [N].

    .. math:: f' = f \\min(1, f_{max} / \\lVert f \\rVert)

    The direction is kept (clipping each axis would turn it); a force that is not finite
    (a diverged run) renders as none. The norm is taken of ``f / max|f_i|`` (times it), so
    that a finite force as large as 1e306 N does not overflow to an infinite norm.
    """
    if not np.all(np.isfinite(force)):
        return np.zeros_like(force)
    largest = float(np.max(np.abs(force)))
    norm = largest * float(np.linalg.norm(force / largest)) if largest > 0.0 else 0.0
    return force * (limit_n / norm) if norm > limit_n else force


def switched_loop(scenario: Scenario, params: Any, state: Any) -> Any:
    """The tick loop of ``scenario``'s controller, switched to while the arms move: the
    law's fields of ``params`` and the controller's memory in ``state`` are the new
    controller's (its memory starts anew), the rest of both (the arms, the ball, the time)
    carries over."""
    state = state._replace(memory=initial_state(scenario).memory)
    params = params._replace(**law_fields(scenario))
    law = get_controller(scenario.config.controller.name).compiled_law()
    return make_loop(params, law, state)


class LiveSimulation:
    """A bimanual simulation driven live by a device.

    Parameters
    ----------
    scenario : Scenario
        The scenario; its operator is ignored (the device is the operator).
    controller : str, optional
        A registered controller; the scenario's by default.
    """

    def __init__(self, scenario: Scenario, controller: str | None = None) -> None:
        self.scenario = scenario if controller is None else scenario.with_controller(controller)
        self.controllers: tuple[str, ...] = controller_names()
        self.dt = self.scenario.dt
        self._cols = signal_slices()
        #: Keep every tick (True, set by a recording session) or only the ring.
        self.recording = False
        self.reset()

    @property
    def controller(self) -> str:
        """The controller now running."""
        return self.scenario.config.controller.name

    def reset(self) -> None:
        """Back to the initial state; the recording starts anew."""
        prep = tick_inputs(self.scenario)
        self._params, self._state = prep.params, prep.state
        self._loop = make_loop(self._params, prep.law, self._state)
        self._target = np.ascontiguousarray(self._state.hand_l.copy())
        self._anchor: np.ndarray | None = None
        self._chunk = np.zeros((1, 3))
        self._scratch = np.zeros((2, N_COLUMNS))
        # The ring's blocks are kept and zeroed, not allocated anew: a fresh 10 MB block a
        # reset fragments the heap (the soak's loop process grew 10.6 MB over 23 resets).
        self._spare: list[np.ndarray] = getattr(self, "_blocks", [])[:_RING_BLOCKS]
        self._blocks: list[np.ndarray] = [self._new_block()]
        self._rows = 1
        self._first = 0  # blocks dropped from the ring's start
        record_start(self._loop, self._target, self._blocks[0])
        self._events: list[dict[str, Any]] = []
        self._input_lost = False
        self._wall = 0.0

    def set_controller(self, name: str) -> None:
        """Switch the follower's controller; the arms' state carries over, its memory is new."""
        if name not in self.controllers:
            raise InputError(f"unknown controller {name!r} (known: {', '.join(self.controllers)})")
        if name == self.controller:
            return
        self.scenario = self.scenario.with_controller(name)  # checks [controller] only
        self._switch_loop()
        self._events.append({"t": self.t, "event": "controller", "name": name})

    def _switch_loop(self) -> None:
        """Run the scenario's (new) controller from the running state (:func:`switched_loop`)."""
        self._loop = switched_loop(self.scenario, self._params, self._state)
        self._params, self._state = self._loop.held.params, self._loop.held.state

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return float(self._state.status[1]) * self.dt

    @property
    def running(self) -> bool:
        """False once the ball has fallen or broken or the state has diverged."""
        return int(self._state.status[0]) == RUNNING

    def _mapped(self, device_position: np.ndarray) -> np.ndarray:
        p = np.asarray(device_position, dtype=np.float64).reshape(1, 3)
        if not np.all(np.isfinite(p)):
            raise InputError(f"device position must be finite, got {p.ravel().tolist()}")
        target, _ = self.scenario.device.to_root(p)
        return target[0]

    def anchor(self, device_position: np.ndarray) -> None:
        """Make ``device_position`` map onto the leader's starting hand (Eq. 8).

        With ``translation_m = "leader-start"`` the first device position the simulation
        receives is its anchor unless this is called before; a no-op for a fixed translation.
        """
        if self.scenario.device_anchored:
            self._anchor = self.scenario.device.translation - self._mapped(device_position)

    def _device_to_target(self, device_position: np.ndarray) -> np.ndarray:
        target = self._mapped(device_position)
        if self.scenario.device_anchored:
            if self._anchor is None:
                self.anchor(device_position)
            assert self._anchor is not None
            target = target + self._anchor
        return np.ascontiguousarray(target)

    def step(self, device_position: np.ndarray, n_ticks: int = 1) -> None:
        """Advance ``n_ticks`` with the device at ``device_position`` (3,) [m, device frame]."""
        target = self._device_to_target(device_position)
        if self._input_lost:  # the device is back
            self._input_lost = False
            self._events.append({"t": self.t, "event": "input_restored"})
        self._advance(target, n_ticks)

    def hold(self, n_ticks: int = 1) -> None:
        """Advance with the leader holding its last target (input lost)."""
        self._advance(self._target, n_ticks)

    def _advance(self, target: np.ndarray, n_ticks: int) -> None:
        if n_ticks < 1 or not self.running:
            return
        if self._chunk.shape[0] != n_ticks + 1:
            self._chunk = np.empty((n_ticks + 1, 3))
        # Tick j moves the leader from row j to row j + 1. Periods caught up after a stall
        # share the move evenly, as the device made it over them: in one step the leader was
        # asked for n times the operator's speed in a single tick, and sessions diverged
        # after stalls of ~18 ms (the soak's losses, tests/sim/test_live_catch_up.py).
        self._chunk[0] = self._target
        if n_ticks == 1:
            self._chunk[1] = target
        else:
            share = np.arange(1, n_ticks + 1)[:, None] / n_ticks
            self._chunk[1:] = self._target + share * (target - self._target)
            self._chunk[-1] = target  # exactly, whatever the rounding of the shares
        rec = self._rows_for(n_ticks)
        start = time.perf_counter()
        done = int(run_ticks(self._loop, self._chunk, rec, n_ticks))
        self._wall += time.perf_counter() - start
        self._commit(rec, done)
        self._target = target.copy()
        if not self.running:
            status = int(self._state.status[0])
            event = outcome_event(
                status, self._last_row(), lambda delta: ball_state(self.scenario.ball, delta)
            )
            self._events.append({**event, "t": self.t})

    def _rows_for(self, n: int) -> np.ndarray:
        """A scratch block whose rows 1..n receive the next ticks (row 0 is unused)."""
        if self._scratch.shape[0] < n + 1:
            self._scratch = np.zeros((n + 1, N_COLUMNS))
        return self._scratch[: n + 1]

    def _commit(self, rec: np.ndarray, done: int) -> None:
        rows = rec[1 : done + 1]
        while len(rows):
            block = self._blocks[-1]
            at = self._rows - (self._first + len(self._blocks) - 1) * _BLOCK_ROWS
            take = min(len(rows), _BLOCK_ROWS - at)
            block[at : at + take] = rows[:take]
            self._rows += take
            rows = rows[take:]
            if self._rows % _BLOCK_ROWS == 0:
                if not self.recording and len(self._blocks) >= _RING_BLOCKS:
                    self._blocks.append(self._blocks.pop(0))  # the oldest, reused
                    self._first += 1
                else:
                    self._blocks.append(self._new_block())

    def _new_block(self) -> np.ndarray:
        """A zeroed block of rows: a spare one from before the last reset, or a new one."""
        if self._spare:
            block = self._spare.pop()
            block.fill(0.0)
            return block
        return np.zeros((_BLOCK_ROWS, N_COLUMNS))

    def _last_row(self) -> np.ndarray:
        k = self._rows - 1
        return self._blocks[k // _BLOCK_ROWS - self._first][k % _BLOCK_ROWS]

    def flag_input_lost(self) -> None:
        """Record that the device's input was lost (the caller holds the leader meanwhile).

        A lost input is an episode, not the end: the next :meth:`step` records
        ``input_restored``. A simulation saved while its input is lost ends ``input_lost``.
        """
        if not self._input_lost:
            self._input_lost = True
            self._events.append({"t": self.t, "event": "input_lost"})

    @property
    def outcome(self) -> str | None:
        """None while the task goes on; the terminal outcome once the ball fell or broke."""
        status = int(self._state.status[0])
        return None if status == RUNNING else OUTCOME_OF_STATUS[status]

    def snapshot(self) -> dict[str, Any]:
        """The state for the viewer, JSON-ready (lists and floats)."""
        row = self._last_row()
        c = self._cols
        st = self._state
        force = row[c["force"]]
        # The ball pushes the leader's hand with -f; the device renders it in its own frame.
        rotation = self.scenario.device.rotation
        assert rotation is not None
        device = self.scenario.config.device
        rendered = limit_force(
            -device.force_feedback_gain * (rotation.T @ force), device.force_limit_n
        )
        delta = float(row[c["compression"]][0])
        hand_l, hand_f = row[c["hand_l"]], row[c["hand_f"]]
        return {
            "t": self.t,
            "controller": self.controller,
            "outcome": self.outcome,
            "ball_state": BALL_STATES[int(ball_state(self.scenario.ball, delta))],
            "frames_left": self.scenario.leader.frame_positions(st.q_l).tolist(),
            "frames_right": self.scenario.follower.frame_positions(st.q_f).tolist(),
            "q_left": st.q_l.tolist(),
            "q_right": st.q_f.tolist(),
            "robot_version": self.scenario.config.robot.version,
            "hand_left": hand_l.tolist(),
            "hand_right": hand_f.tolist(),
            "ball_center": (0.5 * (hand_l + hand_f)).tolist(),
            "ball_radius_m": self.scenario.ball.radius,
            "compression_m": delta,
            "contact_force_n": float(row[c["contact_force"]][0]),
            "force_n": force.tolist(),
            "ball_damage_compression_m": self.scenario.ball.damage_compression,
            "ball_max_palm_tilt_deg": self.scenario.config.ball.max_palm_tilt_deg,
            "end": self._events[-1] if self.outcome is not None else None,
            "distance_error_m": float(row[c["distance_error"]][0]),
            "rendered_force_device_n": rendered.tolist(),
            "kp": row[c["kp"]].tolist(),
            "kd": row[c["kd"]].tolist(),
        }

    def results(self) -> Results:
        """Everything recorded so far, as offline results (while not recording, the ring's
        last 10-20 s)."""
        data = np.concatenate(self._blocks)[: self._rows - self._first * _BLOCK_ROWS].copy()
        outcome = self.outcome or ("input_lost" if self._input_lost else "completed")
        events = [*self._events]
        if outcome == "completed":
            events.append({"t": self.t, "event": "completed"})
        return Results(self.scenario, data, outcome, events, self._wall)

    def save(self, out_dir: str | Path | RunDir) -> Path:
        """Write the simulation as a run directory like ``bimanual simulate``'s."""
        return self.results().save(out_dir)
