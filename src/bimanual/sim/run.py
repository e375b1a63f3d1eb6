"""Run a scenario: build the compiled loop's inputs, run it, collect the results.

:func:`simulate` is the offline entry point (``bimanual simulate``); :func:`tick_inputs` builds
the parameters and the initial state that the live session (:mod:`bimanual.sim.live`) uses
too, so both run the same physics.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from bimanual.ball import ball_state, contact_force
from bimanual.control import get_controller
from bimanual.control.registry import STRUCTURES
from bimanual.errors import InputError
from bimanual.operator import BackAndForth, Source, lowpass_alpha
from bimanual.operator.reactive import ReactiveHuman
from bimanual.resources import check_memory
from bimanual.robot.drive import Friction, joint_friction, reflected_inertia
from bimanual.robot.model import ArmModel, arm_data, plant_model, with_armature
from bimanual.scenario.loading import PALM_NORMAL_SIGN, Scenario
from bimanual.sim.reactive import effort_event, reactive_stepper
from bimanual.sim.results import OUTCOME_OF_STATUS, Results, outcome_event
from bimanual.tick import hardware
from bimanual.tick.loop import loop_params, make_loop
from bimanual.tick.sensors import link_torque, read_encoders, rotor_counts
from bimanual.tick.step import (
    IK_CLIK,
    IK_PAPER,
    LOSS_FRICTION_CONE,
    LOSS_PALM_TILT,
    N_COLUMNS,
    REFERENCE_CLIK,
    REFERENCE_CLOSED_EULER,
    REFERENCE_PAPER_EULER,
    REFERENCE_PAPER_RK4,
    RUNNING,
    SERVO_DIGITAL,
    SERVO_IMPLICIT,
    TickParams,
    TickState,
    record_start,
    run_ticks,
)

#: ``step(done, m)``: run ``m`` ticks from tick ``done``, return how many ran.
StepFn = Callable[[int, int], int]
#: Tick codes of the scenario's ``ball.loss_criterion``.
LOSS_CRITERIA = {"friction-cone": LOSS_FRICTION_CONE, "palm-tilt": LOSS_PALM_TILT}
#: Tick codes of the scenario's ``follower.reference`` forms.
REFERENCE_CODES = {
    "paper-euler": REFERENCE_PAPER_EULER,
    "paper-rk4": REFERENCE_PAPER_RK4,
    "clik": REFERENCE_CLIK,
    "closed-euler": REFERENCE_CLOSED_EULER,
}


@dataclass
class TickInputs:
    """A scenario turned into the compiled loop's arguments."""

    params: TickParams
    state: TickState
    law: Any


def tick_inputs(scenario: Scenario) -> TickInputs:
    """Parameters, initial state and law of ``scenario``'s run."""
    config = scenario.config
    follower = config.follower
    spec = get_controller(config.controller.name)
    dt = scenario.dt
    plan = hardware.schedule(follower.timing, config.time.control_rate_hz)
    sensing = hardware.sensing(follower.sensing, follower.motors, dt)
    controller_dt = plan.every * dt
    params = TickParams(
        leader=scenario.leader.model,
        follower=follower_model(scenario),
        plant=true_follower(scenario),
        ball=scenario.ball,
        dt=dt,
        plant_substeps=config.time.plant_substeps,
        controller_every=plan.every,
        controller_dt=controller_dt,
        latency_ticks=plan.latency,
        view_exact=not sensing.enabled and plan.latency == 0,
        friction=joint_friction(follower.friction, follower.motors),
        compensation=_compensation(scenario),
        sensing=sensing,
        torque_loop=hardware.torque_loop(follower.torque_loop, sensing.ft_period_ticks * dt),
        servo=SERVO_IMPLICIT if follower.servo == "implicit" else SERVO_DIGITAL,
        ik=IK_CLIK if config.leader.ik == "clik" else IK_PAPER,
        clik=scenario.clik,
        reference=REFERENCE_CODES[follower.reference],
        reference_gain=follower.reference_gain_per_s,
        reference_damping_max=follower.reference_damping_max_m,
        reference_sigma_threshold=follower.reference_sigma_threshold_m,
        reference_clik=scenario.reference_clik,
        reference_offset=reference_offset(scenario),
        accel_alpha=lowpass_alpha(follower.accel_filter_hz, controller_dt),
        max_joint_speed=follower.max_joint_speed_rad_per_s,
        distance0=scenario.distance0,
        max_palm_tilt=float(np.deg2rad(config.ball.max_palm_tilt_deg)),
        drop_on_palm_tilt=config.ball.drop_on_palm_tilt,
        loss_criterion=LOSS_CRITERIA[config.ball.loss_criterion],
        palm_friction_coefficient=config.ball.palm_friction_coefficient,
        mass=config.ball.mass_kg,
        palm_sign_l=PALM_NORMAL_SIGN[scenario.leader.side],
        palm_sign_f=PALM_NORMAL_SIGN[scenario.follower.side],
        torque_limit=np.ascontiguousarray(follower.torque_limit_nm, dtype=np.float64),
        **law_fields(scenario),
    )
    return TickInputs(params, initial_state(scenario), spec.compiled_law())


def law_fields(scenario: Scenario) -> dict[str, Any]:
    """The :class:`TickParams` fields of ``scenario``'s controller: its parameters, structure
    and the memory slot of its recorded estimate (-1: none)."""
    spec = get_controller(scenario.config.controller.name)
    return {
        "law_params": scenario.law_params,
        "structure": STRUCTURES[spec.structure],
        "estimate_slot": -1 if spec.estimate_slot is None else spec.estimate_slot,
    }


def follower_model(scenario: Scenario) -> ArmModel:
    """The follower as its controller models it: with its drives' inertia if ``in_model``."""
    motors = scenario.config.follower.motors
    model = scenario.follower.model
    if motors is not None and motors.in_model:
        return with_armature(model, reflected_inertia(motors))
    return model


def true_follower(scenario: Scenario) -> ArmModel:
    """The follower as it is: the model's errors of ``[follower.plant]``, its drives' inertia."""
    follower = scenario.config.follower
    plant = follower.plant
    model = plant_model(
        scenario.follower.model,
        plant.mass_scale,
        plant.payload_kg,
        np.array(plant.link_mass_scale, dtype=float),
        np.array(plant.com_offset_m, dtype=float),
    )
    return with_armature(model, reflected_inertia(follower.motors))


def _compensation(scenario: Scenario) -> Friction:
    """The boards' friction compensation: the friction's terms, scaled as estimated."""
    follower = scenario.config.follower
    fr = follower.friction
    if fr is None or not fr.compensation:
        return joint_friction(None, None)
    comp = joint_friction(
        fr, follower.motors, fr.compensation_viscous_scale, fr.compensation_coulomb_scale
    )
    return comp._replace(enabled=True)


def reference_offset(scenario: Scenario) -> np.ndarray:
    """:math:`p\\,n = X^f(0) - X^l(0)` [m]: the follower's target is :math:`X^l(t) + p\\,n`.

    :math:`n` is the unit vector from the leader's to the follower's hand at :math:`t = 0`
    and :math:`p` their distance (the scenario's ``distance0``), so the reference starts at
    the follower's hand.
    """
    hand_l = scenario.leader.fk(scenario.q0_leader)[:3, 3]
    hand_f = scenario.follower.fk(scenario.q0_follower)[:3, 3]
    return np.ascontiguousarray(hand_f - hand_l, dtype=np.float64)


def initial_state(scenario: Scenario) -> TickState:
    """Both arms at rest at their initial poses; the reference starts at the follower's pose."""
    q_l = scenario.q0_leader.copy()
    q_f = scenario.q0_follower.copy()
    config = scenario.config
    plan = hardware.schedule(config.follower.timing, config.time.control_rate_hz)
    hand_l = np.ascontiguousarray(scenario.leader.fk(q_l)[:3, 3])
    hand_f = np.ascontiguousarray(scenario.follower.fk(q_f)[:3, 3])
    sensed = initial_sensing(scenario, hand_l, hand_f)
    return TickState(
        q_l=q_l,
        q_f=q_f,
        dq_f=np.zeros(7),
        q_d=q_f.copy(),
        dq_d=np.zeros(7),
        ddq_d=np.zeros(7),
        hand_l=hand_l.copy(),
        hand_f=hand_f.copy(),
        v_l=np.zeros(3),
        memory=get_controller(config.controller.name).memory(config.controller),
        status=np.zeros(2, dtype=np.int64),
        tau_cmd=np.zeros(7),
        tau_fb=np.zeros(7),
        ball_motion=np.vstack([0.5 * (hand_l + hand_f), np.zeros(3), 0.5 * (hand_l + hand_f)]),
        torque_integral=np.zeros(7),
        tau_est=sensed.tau_est,
        q_meas=sensed.q_meas,
        dq_meas=np.zeros(7),
        force_meas=sensed.force_meas,
        rotors=sensed.rotors,
        est_dq=np.zeros(7),
        est_ddq=np.zeros(7),
        seen_f=np.ascontiguousarray(
            np.tile(
                np.concatenate([sensed.q_meas, np.zeros(7), sensed.force_meas]),
                (plan.latency + 1, 1),
            )
        ),
        seen_l=np.ascontiguousarray(np.tile(hand_l, (plan.latency + plan.every + 1, 1))),
        rng=np.array([np.uint64(scenario.config.seed)], dtype=np.uint64),
    )


class Sensed(NamedTuple):
    """What the sensors read at the start of a run, the arms at rest (the rings' history)."""

    q_meas: np.ndarray  # (7,) [rad]
    force_meas: np.ndarray  # (3,) [N]
    rotors: np.ndarray  # (W + 1, 7) the rotor-angle ring, every row the initial reading [rad]
    tau_est: np.ndarray  # (7,) the boards' torque estimate [N m]


def initial_sensing(scenario: Scenario, hand_l: np.ndarray, hand_f: np.ndarray) -> Sensed:
    """The sensors at rest at the initial pose, read by the tick's own kernels.

    Every past sample of the rings is this one: the sensed velocity starts at 0 and the F/T
    filter at the initial force plus its bias (its first noisy sample is a period later).
    """
    follower = scenario.config.follower
    se = hardware.sensing(follower.sensing, follower.motors, scenario.dt)
    q = scenario.q0_follower
    force = np.zeros(3)
    contact_force(scenario.ball, hand_l, hand_f, 0.0, force)
    theta, scratch = np.zeros(7), np.zeros(7)
    rotor_counts(se, q, theta)
    rotors = np.ascontiguousarray(np.tile(theta, (se.velocity_window_ticks + 1, 1)))
    q_meas, dq_meas = q.copy(), np.zeros(7)
    if se.enabled:
        read_encoders(se, q, rotors, 0, scenario.dt, theta, scratch, q_meas, dq_meas)
        force += se.ft_bias
    tau_est = np.zeros(7)
    if follower.torque_loop is not None and follower.torque_loop.enabled:
        zero = np.zeros(7)
        link_torque(follower_model(scenario), arm_data(), q_meas, zero, zero, force, tau_est)
    return Sensed(q_meas=q_meas, force_meas=force, rotors=rotors, tau_est=tau_est)


def operator_targets(scenario: Scenario, source: Source, n_ticks: int) -> tuple[np.ndarray, int]:
    """Root-frame leader targets at ``t = k dt``, ``k = 0..n_ticks``, and the clipped count.

    The source is sampled as the device would send it (the scenario's noise and
    quantisation), then mapped by the device map. With ``translation_m = "leader-start"`` the
    targets are shifted so that the first one is the leader's starting hand, the paper's
    :math:`X_d(0) = fkine(q(0))` (Eq. 8), wherever the device starts.
    """
    open_loop(source)
    t = np.arange(n_ticks + 1) * scenario.dt
    rng = np.random.default_rng(scenario.config.seed)
    device = scenario.sampler.corrupt(source.positions(t), rng)
    targets, n_clipped = scenario.device.to_root(device)
    if scenario.device_anchored:
        targets += scenario.device.translation - targets[0]
    return np.ascontiguousarray(targets), n_clipped


def open_loop(source: Source) -> None:
    """Refuse to make targets before the run of a reactive operator (its hand depends on
    the run: :func:`bimanual.sim.reactive.reactive_stepper`), so that no driver plays its
    plan open-loop unnoticed."""
    if isinstance(source, ReactiveHuman):
        raise InputError(
            "reactive-human: this run makes its operator's targets before it starts; a "
            "reactive operator runs in the analytic backend's simulate (and compare, reproduce)"
        )


class TargetStream:
    """:func:`operator_targets` tick range by tick range, for a run that never holds them all.

    The device samples are drawn from the same seeded generator in the same order and
    mapped row by row, so the rows equal :func:`operator_targets`' (tested).
    """

    def __init__(self, scenario: Scenario, source: Source) -> None:
        self.scenario = scenario
        self.source = source
        self.rng = np.random.default_rng(scenario.config.seed)
        self.n_clipped = 0
        self._shift: np.ndarray | None = None
        self._last: np.ndarray | None = None  # the last row handed out, tick ``_next - 1``
        self._next = 0

    def rows(self, m: int) -> np.ndarray:
        """The targets of the next ``m`` ticks with the one before them: ``(m + 1, 3)``."""
        open_loop(self.source)
        first = self._next
        new = m + 1 if self._last is None else m
        t = np.arange(first, first + new) * self.scenario.dt
        device = self.scenario.sampler.corrupt(self.source.positions(t), self.rng)
        targets, n_clipped = self.scenario.device.to_root(device)
        self.n_clipped += n_clipped
        if self._shift is None:
            anchored = self.scenario.device_anchored
            shift = self.scenario.device.translation - targets[0] if anchored else None
            self._shift = np.zeros(3) if shift is None else shift
        if self.scenario.device_anchored:
            targets += self._shift
        if self._last is not None:
            targets = np.vstack([self._last, targets])
        self._last = targets[-1].copy()
        self._next = first + new
        return np.ascontiguousarray(targets)


#: Simulated time per call of the compiled loop [s]: between calls a run checks whether it
#: was asked to stop, so an interrupt is acted on within ~15 ms of wall time (1 s runs in
#: ~1/60 s on the paper scenario).
CHUNK_S = 1.0
#: float64 columns held per tick: the recording, the leader's targets, the operator's times,
#: its device samples before and after the device map, and the metrics' temporaries.
_COLUMNS_PER_TICK = N_COLUMNS + 16
#: Rows a streamed run holds beside its chunk: the parquet writer's queue and row group
#: (:data:`bimanual.sim.results._ROW_GROUP` twice, rounded up).
_STREAM_ROWS = 25_000
#: Rows per row group of the streamed parquet, and what the writer holds per group written
#: until it closes the file: the group's metadata, and as much again while the footer is
#: serialised [bytes] (measured: ~110 kB a group of 131 columns, held, see RecordingWriter).
_GROUP_ROWS = 10_000
_GROUP_METADATA = 250e3


def chunk_ticks(scenario: Scenario) -> int:
    """Ticks per call of the compiled loop (:data:`CHUNK_S` of simulated time, at least 1)."""
    return max(1, round(CHUNK_S / scenario.dt))


def memory_need(scenario: Scenario, streamed: bool = False, record_every: int = 1) -> float:
    """The memory a run of ``scenario`` takes, estimated from its length [bytes].

    A run held in memory (:func:`simulate`) keeps every tick; a streamed one
    (:func:`bimanual.sim.stream.simulate_streamed`) one chunk and the writer's queue, and
    the metadata of each row group it wrote (every ``record_every``-th tick is written):
    ~25 MB for 1000 s at 1 kHz, 25 GB for 10^6 s undecimated.
    """
    rows = scenario.n_ticks + 1
    if not streamed:
        return rows * _COLUMNS_PER_TICK * 8.0
    held = min(rows, chunk_ticks(scenario) + 1 + _STREAM_ROWS) * _COLUMNS_PER_TICK * 8.0
    groups = math.ceil((scenario.n_ticks // record_every + 2) / _GROUP_ROWS)
    return held + groups * _GROUP_METADATA


def check_run_size(scenario: Scenario, streamed: bool = False, record_every: int = 1) -> None:
    """Refuse a run whose memory estimate exceeds the limit (:mod:`bimanual.resources`)."""
    time_ = scenario.config.time
    check_memory(
        memory_need(scenario, streamed, record_every),
        f"simulate: {time_.duration_s:g} s at {time_.control_rate_hz:g} Hz "
        f"({scenario.n_ticks + 1} rows of {N_COLUMNS} columns)",
        "shorten time.duration_s, or decimate the recording (bimanual simulate --record-every N)"
        if streamed
        else "shorten time.duration_s, or stream it to disk (bimanual simulate)",
    )


def run_in_chunks(
    n: int,
    chunk: int,
    step: StepFn,
    stop: Callable[[], bool] | None,
    running: Callable[[], bool],
) -> tuple[int, bool]:
    """Call ``step(done, m)`` (it runs ``m`` <= ``chunk`` ticks from tick ``done``, returns
    how many ran) until ``n`` ticks ran, ``running()`` is false or ``stop()`` returned true.

    Returns the ticks run and whether ``stop()`` ended it. The compiled loop counts time in
    its ``status[1]``, so a run in chunks is the run in one call
    (tests/sim/test_simulate_interrupts.py compares them bit for bit).
    """
    done = 0
    while done < n and running():
        if stop is not None and stop():
            return done, True
        done += step(done, min(chunk, n - done))
    return done, False


def end_events(
    scenario: Scenario, last: np.ndarray, status: int, interrupted: bool, n_clipped: int
) -> tuple[str, list[dict[str, Any]]]:
    """The outcome and timed events of a run whose last recorded row is ``last``."""
    if interrupted:
        outcome = "interrupted"
        events = [{"t": float(last[0]), "event": "interrupted", "planned_ticks": scenario.n_ticks}]
    elif status == RUNNING:
        outcome, events = "completed", [{"t": float(last[0]), "event": "completed"}]
    else:
        outcome = OUTCOME_OF_STATUS[status]
        events = [outcome_event(status, last, lambda delta: ball_state(scenario.ball, delta))]
    if n_clipped:
        events.append({"t": 0.0, "event": "operator_clipped", "samples": n_clipped})
    return outcome, events


def simulate(
    scenario: Scenario,
    source: Source | None = None,
    stop: Callable[[], bool] | None = None,
) -> Results:
    """Run ``scenario`` (with ``source`` instead of its operator, if given) to its outcome.

    The run always ends with a recorded outcome: ``completed``, ``ball_dropped``,
    ``ball_damaged``, ``diverged``, or ``interrupted`` when ``stop()`` (polled every
    :data:`CHUNK_S` of simulated time) returned true, with the data up to that instant.
    The whole recording is held in memory; ``bimanual simulate`` streams it to disk instead
    (:func:`bimanual.sim.stream.simulate_streamed`). Several runs of one scenario (other
    operators) share their set-up through :class:`ScenarioRuns`.

    Raises
    ------
    InputError
        If the run would need more memory than the limit (:func:`check_run_size`).
    """
    return ScenarioRuns(scenario).simulate(source, stop)


class ScenarioRuns:
    """Runs of one scenario, each with its own operator: what they share is built once.

    The loop's parameters (and their record, :func:`~bimanual.tick.loop.loop_params`), the
    initial state and the law depend on the scenario only, and no run writes the parameters:
    a sweep runs every point with each of its operators, and here those runs take them from
    the first instead of building them again (``tick_inputs`` and packing the parameters were
    ~0.3 ms of a 2 s run's ~4 ms outside its ticks). Each run starts from its own copy of
    the initial state; its results are those of :func:`simulate` to the bit (tested).

    Raises
    ------
    InputError
        If a run would need more memory than the limit (:func:`check_run_size`).
    """

    def __init__(self, scenario: Scenario) -> None:
        check_run_size(scenario)
        prep = tick_inputs(scenario)
        self.scenario = scenario
        self._params = loop_params(prep.params)
        self._state = prep.state  # never run: each run copies it (fresh_state)
        self._law = prep.law

    def simulate(
        self,
        source: Source | None = None,
        stop: Callable[[], bool] | None = None,
        out: np.ndarray | None = None,
    ) -> Results:
        """One run with ``source`` (default: the scenario's operator), as :func:`simulate`.

        ``out``: a float64 ``(n_ticks + 1, N_COLUMNS)`` C-contiguous buffer to record into,
        whatever it holds (every row the run reaches is written whole, and a run that ends
        early keeps only those rows): the results' data is then a view of it, valid until
        the caller writes it again (a sweep's batch records every run into one, a fresh
        ~2 MB array a run being a page fault per 4 kB under Dask's malloc settings,
        :mod:`bimanual.experiments.cluster`). Default: a new array.
        """
        return self.simulate_traced(source, stop, out)[0]

    def simulate_traced(
        self,
        source: Source | None = None,
        stop: Callable[[], bool] | None = None,
        out: np.ndarray | None = None,
    ) -> tuple[Results, np.ndarray | None]:
        """:meth:`simulate`, with a reactive operator's trace (rows as the results'; None
        for any other operator: its targets are made before the run)."""
        scenario = self.scenario
        source = scenario.operator if source is None else source
        n = scenario.n_ticks
        state = fresh_state(self._state)
        loop = make_loop(self._params, self._law, state)
        rec = _recording(n, out)
        if isinstance(source, ReactiveHuman):  # the operator's tick between the robot's
            stepper = reactive_stepper(scenario, source)
            record_start(loop, stepper.first_target(), rec)
            n_clipped = 0
            stepper(loop, rec, 0)  # compile (or load from the cache) untimed

            def step(done: int, m: int) -> int:
                return stepper(loop, rec[done : done + m + 1], m)
        else:
            stepper = None
            targets, n_clipped = operator_targets(scenario, source, n)
            record_start(loop, targets[0], rec)
            run_ticks(loop, targets, rec, 0)  # compile (or load from the cache) untimed

            def step(done: int, m: int) -> int:
                return int(
                    run_ticks(loop, targets[done : done + m + 1], rec[done : done + m + 1], m)
                )

        start = time.perf_counter()
        status = state.status
        done, interrupted = run_in_chunks(
            n, chunk_ticks(scenario), step, stop, lambda: bool(status[0] == RUNNING)
        )
        wall = time.perf_counter() - start
        code = int(status[0])
        outcome, events = end_events(scenario, rec[done], code, interrupted, n_clipped)
        # A run that ended early keeps only its rows (a copy, so the full buffer can be freed).
        data = rec if done == n else rec[: done + 1].copy()
        trace = None if stepper is None else stepper.trace[: done + 1]
        if stepper is not None:
            events.append(effort_event(stepper, scenario.dt))
        return Results(scenario, data, outcome, events, wall, operator_period(source)), trace


def fresh_state(state: TickState) -> TickState:
    """A copy of ``state`` to run from: every array copied, so no run changes another's."""
    return TickState(*(np.copy(v) if isinstance(v, np.ndarray) else v for v in state))


def _recording(n: int, out: np.ndarray | None) -> np.ndarray:
    """The recording of an ``n``-tick run: ``out`` if given (as it is), else a new array.

    ``out`` is not cleared: the recorder writes every column of every row up to the last
    tick run (:func:`~bimanual.tick.step.record_start`, then a row a tick), and
    :meth:`ScenarioRuns.simulate` keeps no row past that one. Clearing it was a pass over its
    ~2 MB every run of a sweep (~0.26 ms of a 2 s run's ~1.7 ms outside its ticks).
    """
    if out is None:
        return np.zeros((n + 1, N_COLUMNS))
    if out.shape != (n + 1, N_COLUMNS) or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"recording buffer: need ({n + 1}, {N_COLUMNS}) float64, C order")
    return out


def operator_period(source: Source) -> float | None:
    """The operator's period [s] when its motion is periodic (the paper's back-and-forth)."""
    return source.period if isinstance(source, BackAndForth) else None
