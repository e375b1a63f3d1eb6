r"""The closed loop in MuJoCo: the analytic tick's controller on the engine's measured state.

:func:`simulate_engine` runs a scenario with the physics engine as the plant of both arms and
the ball. The loop runs compiled around MuJoCo's C step
(:mod:`~bimanual.backends.mujoco.compiled_loop`, no Python call per tick);
:mod:`~bimanual.backends.mujoco.python_loop` is the same loop stepped in Python, its
reference (the two record the same numbers to the bit). One control tick (period
:math:`\Delta t`, the scenario's) does, as the analytic tick (:mod:`bimanual.tick.step`)
does, in order:

1. **Measure**: the ball's contacts on each palm (force, penetration) as the last engine
   step solved them (the constraint forces that acted over that step), then the position
   and velocity stages of a forward pass at the current state: both arms' joints and
   velocities, the hands' DH frames.
2. **Controller**: the analytic tick's own compiled code on what was measured
   (:class:`~bimanual.backends.mujoco.controllers.EngineController`,
   :func:`bimanual.tick.step.controller_step`): the operator's next target drives the
   leader's IK command (Eqs. 6-9, or CLIK); the follower's reference, Eqs. (16)-(17), follows
   the measured leader hand; the registered law and its torque structure (Eq. 15, the
   feed-forward of the follower's model with the measured force of the ball on the
   follower's palm, for the paper's) give the follower's torque, saturated.
3. **Leader servo**: a joint servo
   (:class:`~bimanual.backends.mujoco.controllers.LeaderServo`) computes the leader's torque
   toward its command.
4. **Plant**: both torques held over the tick, ``substeps`` engine steps.
5. **Outcome**: the state diverged (a value not finite, a joint faster than
   ``follower.max_joint_speed_rad_per_s``, or MuJoCo's bad-state warning, on which it resets
   its data); the ball is damaged (the two palms' penetrations add up
   to more than ``ball.damage_compression_m``); or it is dropped (it touched fewer than two
   palms for ``contact_loss_s``: the hands parted, or it slipped or rolled out). The palm
   tilt is recorded but decides nothing here: the engine's friction does.

The recording has the analytic backend's columns (:data:`bimanual.tick.step.SIGNALS`), filled
from the engine: ``hand_l``, ``hand_f`` are the engine's DH hand frames, ``compression`` the
1-D model's :math:`2r - \lVert X^f - X^l \rVert` of those hands (so ``distance_error`` and
Fig. 7 mean the same in both), ``contact_force`` the normal force on the follower's palm and
``force`` the ball's whole force on it. The sensed columns are the controller's: row
:math:`k`'s ``q_meas``, ``force_meas`` and ``tau_est`` are what its sensors read of row
:math:`k`'s state (read at tick :math:`k`'s start, as the analytic tick reads them at tick
:math:`k - 1`'s end), ``q_seen`` the joints its controller saw during the tick that ends at
row :math:`k`; the last row, which no tick reads, repeats the sensed columns of the one
before (:data:`SENSED`). What only the engine has (the ball's position, each
palm's penetration, normal and friction force) is in :data:`ENGINE_SIGNALS`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from bimanual.backends.mujoco.results import EngineResults, engine_columns
from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.backends.mujoco.world import World
from bimanual.errors import InputError
from bimanual.operator import Source
from bimanual.scenario.loading import Scenario
from bimanual.sim.results import OUTCOME_OF_STATUS
from bimanual.sim.run import chunk_ticks, operator_period, operator_targets, run_in_chunks
from bimanual.tick.step import BALL_DAMAGED, BALL_DROPPED, RUNNING, signal_slices

_COLS = signal_slices()
_EXTRA = engine_columns()
#: The columns that a tick's sensors fill in the row of the state they read.
SENSED = ("q_meas", "force_meas", "tau_est")


def repeat_last_sensed(rows: np.ndarray) -> np.ndarray:
    """``rows`` with the last row's :data:`SENSED` columns those of the row before (the last
    state is read by no tick's sensors), in place; returned."""
    if len(rows) > 1:
        for name in SENSED:
            rows[-1, _COLS[name]] = rows[-2, _COLS[name]]
    return rows


def check_supported(scenario: Scenario) -> None:
    """InputError if ``scenario`` asks for what this backend does not model."""
    if scenario.config.follower.servo != "digital":
        raise InputError(
            'follower.servo: the MuJoCo backend runs the follower as a digital servo ("digital")'
        )


class EngineRun(Protocol):
    """A closed loop that :func:`run_engine` steps: the compiled one or the Python one."""

    @property
    def world(self) -> World:
        """The run's world."""

    @property
    def rows(self) -> np.ndarray:
        """(n + 1, N_COLUMNS): the analytic columns, row 0 the initial state."""

    @property
    def extra(self) -> np.ndarray:
        """(n + 1, ...): the engine's own columns (ENGINE_SIGNALS)."""

    @property
    def status(self) -> int:
        """The run's status code."""

    def running(self) -> bool:
        """True while no terminal event ended the run."""

    def step(self, done: int, n: int) -> int:
        """Run ``n`` ticks from tick ``done`` (fewer if the run ends); return how many ran."""


def run_end_event(
    status: int, t: float, row: np.ndarray, extra: np.ndarray, ball0: np.ndarray
) -> dict[str, Any]:
    """The timed event of the run's end, from its last recorded row."""
    event: dict[str, Any] = {"t": t, "event": OUTCOME_OF_STATUS[status]}
    if status == BALL_DROPPED:
        apart = row[_COLS["compression"]][0] <= 0.0
        event["cause"] = "hands_apart" if apart else "slipped"
        event["ball_displacement_m"] = float(np.linalg.norm(extra[_EXTRA["ball"]] - ball0))
    if status == BALL_DAMAGED:
        event["squeeze_m"] = float(extra[_EXTRA["squeeze"]][0])
    return event


def run_engine(
    scenario: Scenario,
    config: MujocoTable,
    make_run: Callable[[Scenario, MujocoTable, np.ndarray], EngineRun],
    source: Source | None = None,
    stop: Callable[[], bool] | None = None,
) -> EngineResults:
    """:func:`simulate_engine` with the loop that ``make_run`` builds."""
    check_supported(scenario)
    source = scenario.operator if source is None else source
    n = scenario.n_ticks
    targets, n_clipped = operator_targets(scenario, source, n)
    run = make_run(scenario, config, targets)
    start = time.perf_counter()
    done, interrupted = run_in_chunks(n, chunk_ticks(scenario), run.step, stop, run.running)
    wall = time.perf_counter() - start
    t_end = done * scenario.dt
    outcome = "interrupted" if interrupted else OUTCOME_OF_STATUS[run.status]
    if interrupted:
        events = [{"t": t_end, "event": "interrupted", "planned_ticks": n}]
    elif run.status == RUNNING:
        events = [{"t": t_end, "event": "completed"}]
    else:
        ball0 = run.extra[0, _EXTRA["ball"]]
        events = [run_end_event(run.status, t_end, run.rows[done], run.extra[done], ball0)]
    if n_clipped:
        events.append({"t": 0.0, "event": "operator_clipped", "samples": n_clipped})
    rows = repeat_last_sensed(run.rows[: done + 1].copy())
    return EngineResults(
        scenario,
        rows,
        outcome,
        events,
        wall,
        operator_period(source),
        engine=config,
        extra=run.extra[: done + 1].copy(),
        contact_inverse_inertia=run.world.inverse_inertia,
    )


def simulate_engine(
    scenario: Scenario,
    config: MujocoTable,
    source: Source | None = None,
    stop: Callable[[], bool] | None = None,
) -> EngineResults:
    """Run ``scenario`` in MuJoCo (``source`` instead of its operator, if given).

    The ticks run in chunks of :data:`bimanual.sim.run.CHUNK_S` of simulated time; between
    chunks ``stop()`` (if given) is polled, and when it returns true the run ends with outcome
    ``interrupted`` and the ticks run so far.

    Deterministic: the engine, the controllers and the operator's seeded noise have no other
    source of randomness, so the same inputs give the same recording bit for bit (in one
    chunk or many).
    """
    from bimanual.backends.mujoco.compiled_loop import CompiledRun

    return run_engine(scenario, config, CompiledRun, source, stop)
