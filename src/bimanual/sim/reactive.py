"""A reactive operator's run: its stage built from the scenario, and what the human did.

:func:`reactive_stepper` turns a scenario (``[human_arm]``, ``[channel]``, ``[device]`` with
``[device.passivity]``) and a :class:`~bimanual.operator.reactive.ReactiveHuman` into the
:class:`~bimanual.tick.reactive.ReactiveStepper` that :class:`bimanual.sim.run.ScenarioRuns`
and the streamed run step their loop with. :func:`human_effort` is the human's side of a
run: the force and work at the handle, the deviation from the plan, the port's energy
(:data:`bimanual.metrics.descriptors.HUMAN_EFFORT`).
"""

from __future__ import annotations

import numpy as np

from bimanual.errors import InputError
from bimanual.metrics.descriptors import HUMAN_EFFORT
from bimanual.operator.reactive import (
    Arm,
    ArmRanges,
    ReactiveHuman,
    Stage,
    channel_schedule,
    handle_matrices,
    sample_arm,
    start_trace,
)
from bimanual.scenario.loading import Scenario
from bimanual.tick.reactive import ReactiveStepper


def arm_of(scenario: Scenario, seed: int) -> Arm:
    """Human ``seed``'s arm, drawn from the scenario's ``[human_arm]`` ranges."""
    table = scenario.config.human_arm
    if table is None:
        raise InputError(f"{scenario.config.name}: a reactive operator needs a [human_arm] table")
    ranges = ArmRanges(
        (table.stiffness_min_n_per_m, table.stiffness_max_n_per_m),
        (table.damping_min_n_s_per_m, table.damping_max_n_s_per_m),
        (table.mass_min_kg, table.mass_max_kg),
    )
    return sample_arm(seed, ranges)


def reactive_stepper(
    scenario: Scenario, source: ReactiveHuman, arm: Arm | None = None
) -> ReactiveStepper:
    """The stepper of ``source``'s run of ``scenario`` (``arm``: instead of the seeded one).

    The plan is the source's positions at :math:`t = k \\Delta t` (no device noise: the
    hand's motion is the model's); with ``translation_m = "leader-start"`` the device origin
    maps so that the plan's start is the leader's starting hand, as for every operator.
    """
    config = scenario.config
    channel = config.channel
    if channel is None:
        raise InputError(f"{scenario.config.name}: a reactive operator needs a [channel] table")
    passivity = config.device.passivity
    if passivity is None:
        raise InputError(
            f"{scenario.config.name}: a reactive operator needs a [device.passivity] table"
        )
    table = config.human_arm
    if table is None:
        raise InputError(f"{scenario.config.name}: a reactive operator needs a [human_arm] table")
    n, dt = scenario.n_ticks, scenario.dt
    arm = arm_of(scenario, source.seed) if arm is None else arm
    phi, gamma = handle_matrices(arm, dt)
    plan = source.positions(np.arange(n + 1) * dt)
    device = scenario.device
    rotation = np.asarray(device.rotation, dtype=np.float64)
    half = np.asarray(device.workspace_half_m, dtype=np.float64)
    plan = np.clip(plan, -half, half)
    origin = np.array(device.translation, dtype=np.float64)
    if scenario.device_anchored:
        origin = origin - device.scale * rotation @ plan[0]
    rng = np.random.default_rng([channel.seed, 0xC4A])
    args = (n, dt, channel.delay_s, channel.jitter_s, channel.loss_probability, rng,
            channel.jitter_buffer)  # fmt: skip
    down = channel_schedule(*args)
    up = channel_schedule(*args)
    stage = Stage(
        phi=phi,
        gamma=gamma,
        down=down,
        up=up,
        half=half,
        rotation=np.ascontiguousarray(rotation),
        scale=float(device.scale),
        origin=origin,
        gain=float(config.device.force_feedback_gain),
        limit=float(config.device.force_limit_n),
        passivity=bool(passivity.enabled),
        min_speed2=float(passivity.min_speed_m_per_s) ** 2,
        max_damping=float(passivity.max_damping_n_s_per_m),
        dt=dt,
        reference=np.zeros(3),
        correction=bool(table.correction),
        seen_ticks=seen_ticks(table.reaction_delay_s + channel.delay_s, dt),
        correction_gain=float(table.correction_gain_per_s),
    )
    error = config.device.force_feedback_rendered == "force-error"
    return ReactiveStepper(stage, start_trace(np.ascontiguousarray(plan)), arm, error)


def seen_ticks(delay_s: float, dt: float) -> int:
    r"""The corrective loop's delay in ticks, :math:`D = \lceil \tau / \Delta t \rceil`
    (as a packet's lag, :func:`~bimanual.operator.reactive.channel_schedule`)."""
    return int(np.ceil(delay_s / dt - 1e-9))


def human_effort(trace: np.ndarray, dt: float) -> dict[str, float]:
    """The human's side of a run from its trace (rows up to the last tick run), over the
    whole run: the metrics of :data:`bimanual.metrics.descriptors.HUMAN_EFFORT` by name."""
    rows = np.ones(trace.shape[0], dtype=bool)
    out = {}
    for metric in HUMAN_EFFORT:
        assert not isinstance(metric.kernel, str)
        out[metric.name] = float(metric.kernel(trace, rows, dt))
    return out


def effort_event(stepper: ReactiveStepper, dt: float) -> dict[str, object]:
    """The run's event that records the human: its arm and :func:`human_effort` (written
    with the run's other events to ``summary.json``)."""
    trace = stepper.trace[: stepper.done + 1]
    arm = stepper.arm
    return {
        "t": stepper.done * dt,
        "event": "reactive_operator",
        "stiffness_n_per_m": arm.stiffness,
        "damping_n_s_per_m": arm.damping,
        "mass_kg": arm.mass,
        **human_effort(trace, dt),
    }
