"""A reactive operator's run: its stage built from the scenario, and what the human did.

:func:`reactive_stepper` turns a scenario (``[human_arm]``, ``[channel]``, ``[device]`` with
``[device.passivity]``) and a :class:`~bimanual.operator.reactive.ReactiveHuman` into the
:class:`~bimanual.tick.reactive.ReactiveStepper` that :class:`bimanual.sim.run.ScenarioRuns`
and the streamed run step their loop with. :func:`human_effort` is the human's side of a
run: the force and work at the handle, the deviation from the plan, the port's energy.
"""

from __future__ import annotations

import numpy as np

from bimanual.errors import InputError
from bimanual.operator.reactive import (
    Arm,
    ArmRanges,
    ReactiveHuman,
    Stage,
    channel_schedule,
    handle_matrices,
    sample_arm,
    start_trace,
    trace_slices,
)
from bimanual.scenario.loading import Scenario
from bimanual.tick.reactive import ReactiveStepper

_T = trace_slices()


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
    args = (n, dt, channel.delay_s, channel.jitter_s, channel.loss_probability, rng)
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
    )
    return ReactiveStepper(stage, start_trace(np.ascontiguousarray(plan)))


def human_effort(trace: np.ndarray, dt: float) -> dict[str, float]:
    r"""The human's side of a run from its trace (rows up to the last tick run).

    .. math:: F_{rms} = \sqrt{\overline{\lVert F \rVert^2}},\quad
              W^+ = \sum_j \max(0, -F_j \cdot \Delta x_j),\quad
              e_{rms} = \sqrt{\overline{\lVert x - p \rVert^2}}

    ``W+`` is the positive work the hand did on the device (its effort against the
    rendered force); ``energy_min_j`` the passivity observer's least energy (negative:
    the port generated energy).
    """
    f = trace[:-1, _T["force_handle"]]
    dx = np.diff(trace[:, _T["handle"]], axis=0)
    work = -(f * dx).sum(axis=1)
    dev = np.linalg.norm(trace[:, _T["deviation"]], axis=1)
    energy = trace[:, _T["energy"]][:, 0]
    return {
        "handle_force_rms_n": float(np.sqrt(np.mean((f**2).sum(axis=1)))) if len(f) else 0.0,
        "handle_force_max_n": float(np.max(np.linalg.norm(f, axis=1))) if len(f) else 0.0,
        "handle_work_positive_j": float(np.maximum(work, 0.0).sum()),
        "plan_deviation_rms_m": float(np.sqrt(np.mean(dev**2))),
        "plan_deviation_max_m": float(np.max(dev)),
        "port_energy_min_j": float(np.min(energy)),
        "port_energy_final_j": float(energy[-1]),
        "duration_s": float((len(trace) - 1) * dt),
    }
