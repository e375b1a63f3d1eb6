"""The reactive operator against closed forms: the hand, the channel, the passivity port.

The operator's tick (:func:`bimanual.operator.reactive.reactive_tick`) is driven here by
an environment written in the test (none, a constant force, a delayed virtual spring), so
each case has an independent reference: the plan itself, the step response of a damped
oscillator, the arrival times of the packets, the work of the force over the handle's path.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bimanual.errors import InputError
from bimanual.operator import HumanOperator, parse_operator_spec
from bimanual.operator.reactive import (
    Arm,
    ArmRanges,
    ReactiveHuman,
    Stage,
    channel_schedule,
    handle_matrices,
    reactive_tick,
    sample_arm,
    start_trace,
    trace_slices,
)

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"
T = trace_slices()
DT = 1e-3
ARM = Arm(stiffness=400.0, damping=12.0, mass=1.2)  # zeta = 12 / (2 sqrt(400 * 1.2)) = 0.27


def stage(
    n: int, arm: Arm = ARM, delay_s: float = 0.0, passivity: bool = False, **kw: Any
) -> Stage:
    """A stage with the identity device map, the Falcon's workspace and limit, no channel."""
    phi, gamma = handle_matrices(arm, DT)
    rng = np.random.default_rng(7)
    return Stage(
        phi=phi,
        gamma=gamma,
        down=channel_schedule(n, DT, delay_s, 0.0, 0.0, rng),
        up=channel_schedule(n, DT, delay_s, 0.0, 0.0, rng),
        half=np.full(3, 0.05),
        rotation=np.eye(3),
        scale=1.0,
        origin=np.zeros(3),
        gain=kw.get("gain", 1.0),
        limit=kw.get("limit", 9.0),
        passivity=passivity,
        min_speed2=kw.get("min_speed2", 0.0),
        max_damping=kw.get("max_damping", 200.0),
        dt=DT,
        reference=np.zeros(3),
        correction=kw.get("correction", False),
        seen_ticks=kw.get("seen_ticks", 0),
        correction_gain=kw.get("correction_gain", 0.0),
    )


def run(st: Stage, plan: np.ndarray, environment: Any, seen: Any = None) -> np.ndarray:
    """The operator's ticks over ``plan`` with ``force = environment(target)`` each tick and
    the leader's hand ``seen(target)`` (default: at its target)."""
    trace = start_trace(np.ascontiguousarray(plan))
    target = plan[0].copy()
    for j in range(plan.shape[0] - 1):
        force = np.ascontiguousarray(environment(target), dtype=np.float64)
        hand = np.ascontiguousarray(target if seen is None else seen(target), dtype=np.float64)
        out = np.zeros(3)
        reactive_tick(st, trace, j, force, hand, out)
        target = out
    return trace


def human_plan(seconds: float, seed: int = 4) -> np.ndarray:
    return HumanOperator(seed=seed, duration=seconds).positions(
        np.arange(round(seconds / DT) + 1) * DT
    )


def test_with_no_rendered_force_the_handle_is_the_plan() -> None:
    """Tolerance 1e-12 m: e = de = 0 is the exact step's fixed point under F = 0."""
    plan = human_plan(3.0)
    trace = run(stage(len(plan) - 1), plan, lambda x: np.zeros(3))
    assert np.max(np.abs(trace[:, T["handle"]] - plan)) < 1e-12
    assert np.max(np.abs(trace[:, T["energy"]])) < 1e-12


def test_a_constant_force_settles_at_the_plan_plus_force_over_stiffness() -> None:
    """The rendered force -g f (gain 1) is F; the hand's deviation is the damped oscillator's
    step response, e(t) = F/k (1 - exp(-zeta w t)(cos w_d t + zeta / sqrt(1 - zeta^2)
    sin w_d t)), to 1e-9 m at every tick, and F/k to 1e-9 m after 3 s (time constant 0.2 s)."""
    plan = human_plan(3.0)
    f_ball = np.array([1.0, -2.0, 0.5])
    trace = run(stage(len(plan) - 1), plan, lambda x: f_ball)
    force = -f_ball
    k, b, m = ARM
    w = math.sqrt(k / m)
    zeta = b / (2.0 * math.sqrt(k * m))
    wd = w * math.sqrt(1.0 - zeta**2)
    t = np.arange(len(plan) - 1) * DT  # the force acts from tick 0: row j + 1 is t = (j + 1) dt
    t = np.append(t, t[-1] + DT)
    step = 1.0 - np.exp(-zeta * w * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )
    expected = plan + step[:, None] * force / k
    assert np.max(np.abs(trace[:, T["handle"]] - expected)) < 1e-9
    assert np.max(np.abs(trace[-1, T["deviation"]] - force / k)) < 1e-9


def test_the_rendered_force_is_clipped_at_the_device_limit() -> None:
    plan = np.zeros((5001, 3))  # 5 s: 25 time constants
    trace = run(stage(5000, limit=2.0), plan, lambda x: np.array([0.0, 30.0, 0.0]))
    assert np.allclose(trace[-1, T["deviation"]], [0.0, -2.0 / ARM.stiffness, 0.0], atol=1e-9)


def test_the_handle_stays_inside_the_workspace() -> None:
    """Inside it the step's peak is the closed form's F/k (1 + exp(-pi zeta / sqrt(1 -
    zeta^2))), 3.17 cm; past it the hand is held at the 5 cm stop."""
    plan = np.zeros((5001, 3))
    trace = run(stage(5000), plan, lambda x: np.array([-9.0, 0.0, 0.0]))  # 9 / 400 = 2.25 cm
    k, b, m = ARM
    zeta = b / (2.0 * math.sqrt(k * m))
    peak = 9.0 / k * (1.0 + math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2)))
    assert np.max(trace[:, T["handle"]][:, 0]) == pytest.approx(peak, abs=1e-5)
    assert trace[-1, T["handle"]][0] == pytest.approx(9.0 / k, abs=1e-9)
    far = run(stage(5000, arm=Arm(100.0, 10.0, 1.0)), plan, lambda x: np.array([-9.0, 0.0, 0.0]))
    assert np.max(np.abs(far[:, T["handle"]])) == 0.05  # 9 / 100 = 9 cm, held at the 5 cm stop


def test_a_delayed_channel_holds_the_packet_sent_delay_ticks_before() -> None:
    rng = np.random.default_rng(0)
    latest = channel_schedule(100, DT, 0.0125, 0.0, 0.0, rng)  # ceil(12.5) = 13 ticks
    assert list(latest[:13]) == [-1] * 13
    assert np.array_equal(latest[13:], np.arange(0, 88))


def test_jitter_and_loss_repeat_for_a_seed_and_keep_the_newest_packet() -> None:
    def schedule(seed: int) -> np.ndarray:
        return channel_schedule(20_000, DT, 0.01, 0.02, 0.3, np.random.default_rng(seed))

    a, b, c = schedule(5), schedule(5), schedule(6)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.all(np.diff(a) >= 0)  # never an older packet after a newer one
    ticks = np.arange(a.size)
    age = ticks - a
    assert np.all(age[a >= 0] >= 10)  # no packet faster than the delay
    # brute force on the same draws (jitter, then loss, each n + 1 uniforms): at tick j the
    # newest kept packet that has arrived
    n = 600
    rng = np.random.default_rng(9)
    jitter, keep = rng.uniform(size=n + 1), rng.uniform(size=n + 1) >= 0.3
    arrival = np.arange(n + 1) + np.ceil((0.01 + 0.02 * jitter) / DT - 1e-9)
    expected = [
        max([i for i in range(n + 1) if keep[i] and arrival[i] <= j], default=-1)
        for j in range(n + 1)
    ]
    got = channel_schedule(n, DT, 0.01, 0.02, 0.3, np.random.default_rng(9))
    assert np.array_equal(got, expected)
    assert 0.63 < keep.mean() < 0.77


def test_the_jitter_buffer_plays_the_newest_kept_packet_d_p_ticks_old() -> None:
    """With the jitter buffer, on the same draws: at tick j the newest packet not lost sent
    by j - D_p, D_p = ceil((10 + 20) ms / 1 ms) = 30 (brute force), so it never moves more
    than one packet a tick unless packets were lost; without jitter, the newest rule."""
    n = 600
    rng = np.random.default_rng(9)
    _, keep = rng.uniform(size=n + 1), rng.uniform(size=n + 1) >= 0.3
    expected = [
        max([i for i in range(n + 1) if keep[i] and i <= j - 30], default=-1) for j in range(n + 1)
    ]
    got = channel_schedule(n, DT, 0.01, 0.02, 0.3, np.random.default_rng(9), jitter_buffer=True)
    assert np.array_equal(got, expected)
    plain = [channel_schedule(n, DT, 0.0125, 0.0, 0.1, np.random.default_rng(3), b) for b in (0, 1)]
    assert np.array_equal(plain[0], plain[1])


def test_bad_channel_values_are_refused_naming_the_key() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match=r"channel\.delay_s"):
        channel_schedule(10, DT, -0.001, 0.0, 0.0, rng)
    with pytest.raises(InputError, match=r"channel\.loss_probability"):
        channel_schedule(10, DT, 0.0, 0.0, 1.5, rng)


def test_bad_arm_values_are_refused_naming_the_key() -> None:
    with pytest.raises(InputError, match=r"human_arm\.stiffness_n_per_m"):
        handle_matrices(Arm(0.0, 1.0, 1.0), DT)
    with pytest.raises(InputError, match=r"human_arm\.mass_kg"):
        handle_matrices(Arm(100.0, 1.0, -1.0), DT)


def test_each_seed_is_one_arm_inside_the_ranges() -> None:
    ranges = ArmRanges((200.0, 1000.0), (5.0, 30.0), (0.5, 2.0))
    arms = [sample_arm(s, ranges) for s in range(50)]
    assert sample_arm(3, ranges) == arms[3] and arms[3] != arms[4]
    for arm in arms:
        for value, (lo, hi) in zip(arm, ranges, strict=True):
            assert lo <= value <= hi


def test_the_spec_names_a_reactive_operator_whose_positions_are_the_plan() -> None:
    source = parse_operator_spec("reactive-human:seed=3,duration_s=2")
    assert isinstance(source, ReactiveHuman)
    t = np.linspace(0.0, 2.0, 301)
    assert np.array_equal(source.positions(t), HumanOperator(seed=3, duration=2.0).positions(t))


def spring_wall(stiffness: float) -> Any:
    """A virtual spring on the follower's side: the ball's force on the follower's hand as
    if the leader's target pushed into a spring at the origin, f = k_w x (rendered -g f)."""
    return lambda x: stiffness * x


def test_the_observer_energy_is_the_integral_of_the_port_power() -> None:
    """A seeded human plan against a delayed spring: E_j equals -sum F_i . (x_i+1 - x_i)
    (the held force's work, computed here from the trace) to 1e-12 J, and the trapezoid
    of the power -F . v with v by central differences to 2% of its range."""
    plan = human_plan(4.0, seed=11)
    trace = run(stage(len(plan) - 1, delay_s=0.03), plan, spring_wall(300.0))
    f = trace[:-1, T["force_handle"]]
    x = trace[:, T["handle"]]
    reference = np.concatenate([[0.0], np.cumsum(-(f * np.diff(x, axis=0)).sum(axis=1))])
    energy = trace[:, T["energy"]][:, 0]
    assert np.max(np.abs(energy - reference)) < 1e-12
    from scipy.integrate import cumulative_trapezoid

    v = np.gradient(x, DT, axis=0)
    held = np.vstack([f, f[-1:]])
    trapezoid = cumulative_trapezoid(-(held * v).sum(axis=1), dx=DT, initial=0.0)
    span = np.ptp(energy)
    assert span > 1e-3
    assert np.max(np.abs(energy - trapezoid)) < 0.02 * span


def test_the_passivity_controller_keeps_the_energy_non_negative_where_plain_feedback_does_not() -> (
    None
):
    """A 10 ms delayed spring (300 N/m) generates energy at the port: plain, the observer's
    energy goes below -0.01 J (-19 mJ). With the controller it stays above -1e-5 J when its
    damping may reach 2000 N s/m (its one-step-ahead prediction's residual: 0.4% of the ticks
    at that cap), and above -1e-3 J at the scenario's 200 N s/m (4% of ticks at the cap)."""
    plan = human_plan(6.0, seed=2)
    n = len(plan) - 1
    wall = spring_wall(300.0)
    plain = run(stage(n, delay_s=0.01, limit=50.0), plan, wall)
    free = run(stage(n, delay_s=0.01, passivity=True, limit=50.0, max_damping=2000.0), plan, wall)
    capped = run(stage(n, delay_s=0.01, passivity=True, limit=50.0, max_damping=200.0), plan, wall)
    assert np.min(plain[:, T["energy"]]) < -0.01
    assert np.min(free[:, T["energy"]]) > -1e-5
    assert np.min(capped[:, T["energy"]]) > -1e-3
    assert np.max(capped[:, T["pc_damping"]]) == 200.0


def test_bad_arm_and_channel_values_in_the_scenario_are_one_line_and_exit_2(
    tmp_path: Path, cli: Any
) -> None:
    for key, value in (
        ("human_arm.stiffness_min_n_per_m", "0"),
        ("human_arm.mass_max_kg", "-1"),
        ("channel.delay_s", "-0.01"),
        ("channel.loss_probability", "1.5"),
        ("device.passivity.max_damping_n_s_per_m", "0"),
    ):
        proc = cli(
            "simulate", "--scenario", str(PAPER), "--operator", "reactive-human:seed=1",
            "--set", f"{key}={value}", "--out", str(tmp_path / "run"),
        )  # fmt: skip
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and key in proc.stderr, proc.stderr


def test_in_a_run_with_no_force_feedback_the_leader_follows_the_plan() -> None:
    """force_feedback_gain = 0: the reactive human's targets are the scripted human's of the
    same seed to 1e-12 m (the same plan through the same map); with the paper's gain the
    hand is pushed off it by the ball's squeeze (3 N / k, a few millimetres)."""
    from bimanual.scenario import load_scenario
    from bimanual.sim.reactive import human_effort
    from bimanual.sim.run import ScenarioRuns

    base = load_scenario(PAPER).with_overrides({"time.duration_s": 1.0})
    off = ScenarioRuns(base.with_overrides({"device.force_feedback_gain": 0.0}))
    reactive, trace = off.simulate_traced(parse_operator_spec("reactive-human:seed=5,duration_s=1"))
    scripted = off.simulate(parse_operator_spec("human:seed=5,duration_s=1"))
    assert trace is not None and reactive.outcome == scripted.outcome == "completed"
    assert np.max(np.abs(reactive["x_cmd"] - scripted["x_cmd"])) < 1e-12
    pushed, trace = ScenarioRuns(base).simulate_traced(
        parse_operator_spec("reactive-human:seed=5,duration_s=1")
    )
    assert trace is not None and pushed.outcome == "completed"
    effort = human_effort(trace, base.dt)
    recorded = [e for e in pushed.events if e["event"] == "reactive_operator"]
    assert (
        len(recorded) == 1 and recorded[0]["plan_deviation_max_m"] == effort["plan_deviation_max_m"]
    )
    assert 1e-3 < effort["plan_deviation_max_m"] < 0.02
    assert effort["handle_force_max_n"] <= 9.0 + 1e-12


def test_the_human_effort_metrics_of_a_constant_force() -> None:
    """Under a constant 2 N on a resting plan: the force's RMS and peak are 2 N, the
    deviation's largest is the step response's peak F/k (1 + exp(-pi zeta / sqrt(1 -
    zeta^2))) (to 1e-6 m), and the hand's positive work is its work while it moves back
    against the force on each rebound (> 0, < F x the path)."""
    from bimanual.sim.reactive import human_effort

    plan = np.zeros((4001, 3))
    trace = run(stage(4000), plan, lambda x: np.array([0.0, 0.0, -2.0]))
    effort = human_effort(trace, DT)
    k, b, m = ARM
    zeta = b / (2.0 * math.sqrt(k * m))
    peak = 2.0 / k * (1.0 + math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2)))
    assert effort["handle_force_rms_n"] == pytest.approx(2.0, abs=1e-12)
    assert effort["handle_force_max_n"] == pytest.approx(2.0, abs=1e-12)
    assert effort["plan_deviation_max_m"] == pytest.approx(peak, abs=1e-6)
    path = np.abs(np.diff(trace[:, T["handle"]][:, 2])).sum()
    assert 0.0 < effort["handle_work_positive_j"] < 2.0 * path


def test_reactive_operators_are_named_as_the_seeded_humans_are() -> None:
    from bimanual.experiments.comparison import operator_source
    from bimanual.experiments.space import expand_operators
    from bimanual.scenario import load_scenario

    names = expand_operators(["paper,reactive-human-1..2,human-3"])
    assert names == ["paper", "reactive-human-1", "reactive-human-2", "human-3"]
    base = load_scenario(PAPER)
    source = operator_source(base, "reactive-human-2")
    assert isinstance(source, ReactiveHuman) and source.seed == 2
    t = np.linspace(0.0, 5.0, 101)
    assert np.array_equal(source.positions(t), operator_source(base, "human-2").positions(t))
    with pytest.raises(InputError, match="reactive-human"):
        expand_operators(["reactive-robot-1"])


def test_the_corrective_loop_corrects_a_seen_offset_with_its_delay_and_gain() -> None:
    """No force; the plan at rest. A leader's hand seen stuck 4 mm off the plan: the plan's
    shift is 0 up to the delay D, then the ramp c_j = K dt (j - D) (4 mm), the hand on the
    shifted plan to 1e-15 m (its arm feels no force). A leader that follows its target 4 mm
    off: the same ramp until the first correction is seen (j <= 2D + 1), then c -> -4 mm
    (the loop's K tau = 0.4 < pi / 2: stable)."""
    n, delay, gain = 3000, 200, 2.0
    offset = np.array([0.0, 0.004, 0.0])
    st = stage(n, correction=True, seen_ticks=delay, correction_gain=gain, gain=0.0)
    plan = np.zeros((n + 1, 3))
    stuck = run(st, plan, lambda x: np.zeros(3), seen=lambda x: offset)
    j = np.arange(n + 1)
    ramp = gain * DT * np.maximum(j - delay, 0)[:, None] * -offset
    assert np.max(np.abs(stuck[:, T["correction"]] - ramp)) < 1e-15
    assert np.max(np.abs(stuck[:, T["handle"]] - ramp)) < 1e-15
    follows = run(st, plan, lambda x: np.zeros(3), seen=lambda x: x + offset)
    c = follows[:, T["correction"]]
    first = j <= 2 * delay + 1
    assert np.max(np.abs(c[first] - ramp[first])) < 1e-15
    assert np.max(np.abs(c[-1] + offset)) < 1e-4 * 0.004
    off = run(stage(n, gain=0.0), plan, lambda x: np.zeros(3), seen=lambda x: offset)
    assert not np.any(off[:, T["correction"]]) and not np.any(off[:, T["handle"]])


def test_compare_takes_reactive_operators_with_the_same_columns_plus_the_effort(
    tmp_path: Path, cli: Any
) -> None:
    """``compare --reactive``: the seeded humans are reactive-human-N, runs.csv has every
    column of a scripted comparison (``RunSummary.columns``, its header) and then the human's
    effort (empty on the paper's scripted operator), and the effort is compared."""
    import csv
    import json

    from bimanual.experiments.comparison import EFFORT_FIELDS, RunSummary

    args = ["compare", "--variant", "fuzzy-pd-ff", "--variant", "pd-ff", "--humans", "2",
            "--processes", "1", "--set", "time.duration_s=0.3",
            "--set", "operator.duration_s=0.3"]  # fmt: skip
    assert cli(*args, "--reactive", "--out", str(tmp_path / "reactive")).returncode == 0
    with open(tmp_path / "reactive" / "runs.csv") as f:
        reactive = list(csv.DictReader(f))
    assert list(reactive[0]) == [*RunSummary.columns(), *EFFORT_FIELDS]
    humans = [r for r in reactive if r["operator"].startswith("reactive-human-")]
    assert sorted({r["operator"] for r in humans}) == ["reactive-human-1", "reactive-human-2"]
    assert all(r[EFFORT_FIELDS[0]] == "" for r in reactive if r not in humans)
    assert all(float(r["handle_force_rms_n"]) > 2.0 for r in humans)  # the ~3 N squeeze felt
    summary = json.loads((tmp_path / "reactive" / "summary.json").read_text())
    assert set(EFFORT_FIELDS) <= set(summary["statistics"])
    assert "handle_force_rms_n" in (tmp_path / "reactive" / "report.md").read_text()
    mujoco = cli(*args, "--reactive", "--backend", "mujoco", "--out", str(tmp_path / "m"))
    assert mujoco.returncode == 2 and "--reactive" in mujoco.stderr


def test_the_reproduction_s_comparison_takes_reactive_operators() -> None:
    """``reproduce --reactive`` (ReproduceConfig.reactive): every controller on the paper's
    operator and reactive-human-1, -2; the paired statistics add the human's effort."""
    import argparse

    from bimanual.commands.reproduce import register
    from bimanual.experiments import comparison as cmp
    from bimanual.experiments.reproduction import ReproduceConfig, _statistics, stat_table
    from bimanual.scenario import load_scenario

    base = load_scenario(PAPER).with_overrides({"time.duration_s": 0.3, "operator.duration_s": 0.3})
    gains = base.config.controller  # the fixed-at-mean control at the fuzzy floor's Kp0, Kd0
    controls = cmp.FuzzyControls(
        cmp.fuzzy_range(base), tuple(gains.kp0_nm_per_rad), tuple(gains.kd0_nm_s_per_rad)
    )
    paired = cmp.run_comparison(base, 2, controls, processes=1, reactive=True)
    operators = {r.operator for r in paired.summaries}
    assert operators == {cmp.PAPER_OPERATOR, "reactive-human-1", "reactive-human-2"}
    stats = _statistics(paired.summaries)
    assert set(cmp.EFFORT_FIELDS) <= set(stats)
    table = stat_table(stats["handle_force_rms_n"], cmp.caption("handle_force_rms_n"))
    assert "force on the hand" in table.caption and len(table.rows) == len(cmp.CONTROLLERS)
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    assert parser.parse_args(["reproduce", "--reactive"]).reactive
    assert not parser.parse_args(["reproduce"]).reactive
    assert not ReproduceConfig(PAPER, Path("x")).reactive
