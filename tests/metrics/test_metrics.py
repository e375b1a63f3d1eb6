"""bimanual.metrics.offline against values worked by hand on small recordings, and a real run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bimanual.metrics import offline as metrics
from bimanual.metrics.offline import METRIC_NAMES, WINDOWS, Initial, run_metrics
from bimanual.tick.step import N_COLUMNS, signal_slices

ROOT = Path(__file__).resolve().parents[2]
DT = 1e-3
SL = signal_slices()


def _recording(n: int, dt: float = DT) -> np.ndarray:
    """``n`` rows of zeros with ``t = k dt``."""
    data = np.zeros((n, N_COLUMNS))
    data[:, SL["t"]] = (np.arange(n) * dt)[:, None]
    return data


def _t(data: np.ndarray) -> np.ndarray:
    return data[:, SL["t"]][:, 0]


def _set(data: np.ndarray, name: str, value: np.ndarray | float) -> None:
    """Fill signal ``name``: a scalar, one row for every instant, or one value per instant."""
    block = data[:, SL[name]]
    v = np.asarray(value, dtype=float)
    data[:, SL[name]] = v[:, None] if v.ndim == 1 and v.size == len(data) else v
    assert block.shape == data[:, SL[name]].shape


# ------------------------------------------------------------------------- names, windows


def test_names_are_stable_flat_and_carry_windows() -> None:
    m = run_metrics(_recording(3000), DT)
    assert tuple(m) == METRIC_NAMES
    assert all(isinstance(v, float) for v in m.values())
    assert len(set(METRIC_NAMES)) == len(METRIC_NAMES)
    for window in WINDOWS:
        for name in (
            "mean_distance_error_m",
            "var_distance_error_m2",
            "mean_abs_distance_error_m",
            "var_abs_distance_error_m2",
            "distance_error_drift_m",
            "mean_hand_to_hand_error_m",
            "rms_force_error_n",
            "joint_rms_error_rad",
            "joint6_rms_error_rad",
            "torque_rms_nm",
            "torque_rate_rms_nm_per_s",
        ):
            assert f"{window}.{name}" in m
    assert METRIC_NAMES[:2] == ("fig7.mean_error_m", "fig7.variance_m2")


def test_window_boundary_splits_the_rows_at_startup_s() -> None:
    """3000 rows at 1 kHz: start-up rows 0..999 (t < 1 s), steady 1000..2999."""
    m = run_metrics(_recording(3000), DT)
    assert (m["all.n_samples"], m["startup.n_samples"], m["steady.n_samples"]) == (3000, 1000, 2000)
    assert m["startup.duration_s"] == pytest.approx(0.999, abs=1e-12)
    assert m["steady.duration_s"] == pytest.approx(1.999, abs=1e-12)
    m = run_metrics(_recording(3000), DT, startup_s=2.5)
    assert (m["startup.n_samples"], m["steady.n_samples"]) == (2500, 500)


def test_run_that_ended_in_the_startup_window_gives_nan_for_steady() -> None:
    data = _recording(400)
    _set(data, "distance_error", 1e-3)
    m = run_metrics(data, DT)
    assert m["steady.n_samples"] == 0.0
    steady = [k for k in m if k.startswith("steady.") and k != "steady.n_samples"]
    assert steady and all(math.isnan(m[k]) for k in steady)
    assert m["startup.mean_distance_error_m"] == pytest.approx(1e-3, abs=1e-18)
    assert m["all.mean_distance_error_m"] == m["startup.mean_distance_error_m"]


def test_empty_recording_gives_nan_everywhere_but_the_counts() -> None:
    m = run_metrics(_recording(0), DT)
    assert all(math.isnan(v) for k, v in m.items() if not k.endswith("n_samples"))


def test_non_finite_sample_makes_its_metrics_nan_only() -> None:
    """A diverged run's last row is inf in d: d's metrics over windows holding it are NaN."""
    data = _recording(2000)
    _set(data, "distance_error", 1e-3)
    data[-1, SL["distance_error"]] = np.inf
    m = run_metrics(data, DT)
    for name in ("mean_distance_error_m", "var_abs_distance_error_m2", "distance_error_drift_m"):
        assert math.isnan(m[f"steady.{name}"]) and math.isnan(m[f"all.{name}"])
        assert not math.isnan(m[f"startup.{name}"])
    assert math.isnan(m["fig7.mean_error_m"])
    assert m["steady.rms_force_error_n"] == 0.0  # other signals unaffected


def test_bad_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="dt"):
        run_metrics(_recording(10), 0.0)
    with pytest.raises(ValueError, match="startup_s"):
        run_metrics(_recording(10), DT, startup_s=math.nan)
    with pytest.raises(ValueError, match="recording"):
        run_metrics(np.zeros((10, 5)), DT)


# ------------------------------------------------------------------------- distance error


def test_linear_ramp_drift_mean_and_variance_by_hand() -> None:
    """d = a + b t on t = 0 .. 2.999 s (1 kHz), a = 0.01 m, b = 0.002 m/s.

    Steady window t = 1 .. 2.999 s, 2000 instants: mean t = 1.9995 s, so mean d = a +
    b 1.9995 = 0.013999 m; var t = dt^2 (n^2 - 1) / 12 with n = 2000, var d = b^2 var t;
    drift = b (t_last - t_first) = 0.002 * 1.999 = 0.003998 m (the fit is exact on a line);
    drift ratio = 0.003998 / 0.013999 (d > 0, so |d| = d).
    """
    a, b = 0.01, 0.002
    data = _recording(3000)
    _set(data, "distance_error", a + b * _t(data))
    m = run_metrics(data, DT)
    var_t = DT**2 * (2000**2 - 1) / 12
    assert m["steady.mean_distance_error_m"] == pytest.approx(0.013999, rel=1e-12)
    assert m["steady.var_distance_error_m2"] == pytest.approx(b**2 * var_t, rel=1e-9)
    assert m["steady.distance_error_drift_m"] == pytest.approx(0.003998, rel=1e-9)
    assert m["steady.distance_error_drift_ratio"] == pytest.approx(0.003998 / 0.013999, rel=1e-9)
    # whole run: t = 0 .. 2.999, drift = b 2.999
    assert m["all.distance_error_drift_m"] == pytest.approx(b * 2.999, rel=1e-9)
    # a constant has no drift, and no variance
    _set(data, "distance_error", 0.02)
    m = run_metrics(data, DT)
    assert m["steady.distance_error_drift_m"] == 0.0
    assert m["steady.var_distance_error_m2"] == pytest.approx(0.0, abs=1e-30)


def test_sine_rms_and_mean_by_hand() -> None:
    """d = A sin(2 pi t / P), A = 2 mm, P = 0.25 s, over 1 s = 4 whole periods (1000 rows).

    On N = 250 equally spaced samples a period, mean sin = 0 and mean sin^2 = 1/2 exactly
    (sums of roots of unity): mean d = 0, rms d = A / sqrt 2, var d = A^2 / 2.
    mean |d| = A (2 / N) cot(pi / N) (-> 2A / pi); max |d| = A cos(pi / N) (the peak falls
    half a sample between grid points). The least-squares slope of sin over M whole periods
    of length L is, by integration by parts, -(P / 2 pi) (12 / L^2) A; times the window's
    length (L - dt, first to last instant) drift = -(6 A / (pi M)) (L - dt) / L, up to the
    grid's O(dt / L): an oscillation in sine phase has a drift even over whole periods
    (-0.477 A here). In cosine phase the continuous slope is 0; on the grid, with
    sum_k k z^k = n / (z - 1) for a root of unity z (real part -n / 2), the slope is
    -6 A / (dt (n^2 - 1)) and the drift exactly -6 A / (n + 1), n = 1000 samples.
    """
    amp, period = 2e-3, 0.25
    data = _recording(1000)
    _set(data, "distance_error", amp * np.sin(2 * np.pi * _t(data) / period))
    m = run_metrics(data, DT, startup_s=0.0)  # all rows in the steady window
    assert m["startup.n_samples"] == 0.0
    assert m["all.mean_distance_error_m"] == pytest.approx(0.0, abs=1e-17)
    assert m["all.rms_distance_error_m"] == pytest.approx(amp / math.sqrt(2), rel=1e-13)
    assert m["all.var_distance_error_m2"] == pytest.approx(amp**2 / 2, rel=1e-12)
    # sum over a period of |sin(2 pi k / N)|, N = 250 even: 2 sum_{k < N/2} sin = 2 cot(pi / N)
    mean_abs = amp * (2 / 250) / math.tan(math.pi / 250)
    assert mean_abs == pytest.approx(2 * amp / math.pi, rel=1e-4)  # -> 2A/pi as dt -> 0
    assert m["all.mean_abs_distance_error_m"] == pytest.approx(mean_abs, rel=1e-12)
    # the grid misses the peak (P / 4 = 62.5 samples) by half a sample
    assert m["all.max_abs_distance_error_m"] == pytest.approx(
        amp * math.cos(math.pi / 250), rel=1e-12
    )
    assert m["all.distance_error_drift_m"] == pytest.approx(
        -6 * amp / (math.pi * 4) * 0.999, rel=1e-4
    )
    _set(data, "distance_error", amp * np.cos(2 * np.pi * _t(data) / period))
    drift = run_metrics(data, DT)["all.distance_error_drift_m"]
    assert drift == pytest.approx(-6 * amp / 1001, rel=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mean_variance_pairs_match_numpy(seed: int) -> None:
    """Both pairs (signed d and |d|), every window, against numpy's own mean/var."""
    data = _recording(2500)
    d = np.random.default_rng(seed).normal(1e-4, 3e-4, 2500)
    _set(data, "distance_error", d)
    m = run_metrics(data, DT, startup_s=0.7)
    for window, rows in (
        ("all", slice(None)),
        ("startup", slice(0, 700)),
        ("steady", slice(700, None)),
    ):
        x = d[rows]
        assert m[f"{window}.mean_distance_error_m"] == pytest.approx(np.mean(x), rel=1e-14)
        assert m[f"{window}.var_distance_error_m2"] == pytest.approx(np.var(x), rel=1e-14)
        assert m[f"{window}.mean_abs_distance_error_m"] == pytest.approx(
            np.mean(np.abs(x)), rel=1e-14
        )
        assert m[f"{window}.var_abs_distance_error_m2"] == pytest.approx(
            np.var(np.abs(x)), rel=1e-14
        )
        assert m[f"{window}.var_distance_error_m2"] == pytest.approx(
            np.mean(x**2) - np.mean(x) ** 2, rel=1e-9
        )
    assert m["fig7.mean_error_m"] == m["all.mean_abs_distance_error_m"]
    assert m["fig7.variance_m2"] == m["all.var_distance_error_m2"]


# ------------------------------------------------------------------ hand-to-hand, force


def test_hand_to_hand_error_against_initial_relative_position() -> None:
    """Leader fixed; follower starts 12 cm away in y and moves by (3, 4, 0) mm at t >= 1 s.

    Relative position minus its initial value: 0 in start-up, the 3-4-5 triangle (5 mm) in
    the steady window. Moving both hands together gives no error.
    """
    data = _recording(2000)
    _set(data, "hand_l", np.array([-0.3, -0.06, 0.12]))
    follower = np.tile([-0.3, 0.06, 0.12], (2000, 1))
    follower[1000:] += [0.003, 0.004, 0.0]
    _set(data, "hand_f", follower)
    m = run_metrics(data, DT)
    assert m["startup.max_hand_to_hand_error_m"] == 0.0
    assert m["steady.mean_hand_to_hand_error_m"] == pytest.approx(0.005, rel=1e-12)
    assert m["steady.rms_hand_to_hand_error_m"] == pytest.approx(0.005, rel=1e-12)
    assert m["all.mean_hand_to_hand_error_m"] == pytest.approx(0.0025, rel=1e-12)
    assert m["all.rms_hand_to_hand_error_m"] == pytest.approx(0.005 / math.sqrt(2), rel=1e-12)
    # the same motion on both hands
    _set(data, "hand_l", follower - [0.0, 0.12, 0.0])
    assert run_metrics(data, DT)["all.max_hand_to_hand_error_m"] == pytest.approx(0.0, abs=1e-17)


def test_constant_force_offset_by_hand() -> None:
    """F = 3 N at start, 3.5 N from t = 1 s: error 0 then +0.5 N; an explicit F0 shifts it."""
    data = _recording(2000)
    force = np.full(2000, 3.0)
    force[1000:] = 3.5
    _set(data, "contact_force", force)
    m = run_metrics(data, DT)
    assert m["startup.rms_force_error_n"] == 0.0
    assert m["steady.mean_force_error_n"] == pytest.approx(0.5, rel=1e-15)
    assert m["steady.rms_force_error_n"] == pytest.approx(0.5, rel=1e-15)
    assert m["all.mean_force_error_n"] == pytest.approx(0.25, rel=1e-15)
    assert m["all.rms_force_error_n"] == pytest.approx(0.5 / math.sqrt(2), rel=1e-15)
    m = run_metrics(data, DT, initial=Initial(np.zeros(3), 4.0))
    assert m["startup.mean_force_error_n"] == pytest.approx(-1.0, rel=1e-15)
    assert m["all.max_abs_force_error_n"] == pytest.approx(1.0, rel=1e-15)


# ------------------------------------------------------------------------ joints, torque


def test_joint_rms_error_per_joint_and_pooled() -> None:
    """e_i = (i + 1) mm-rad constant: rms_i = (i + 1) 1e-3; pooled sqrt(mean (i+1)^2) 1e-3."""
    data = _recording(1500)
    e = 1e-3 * np.arange(1, 8)
    _set(data, "e", np.tile(e, (1500, 1)))
    m = run_metrics(data, DT)
    for i in range(7):
        assert m[f"steady.joint{i}_rms_error_rad"] == pytest.approx(e[i], rel=1e-15)
    assert m["all.joint_rms_error_rad"] == pytest.approx(1e-3 * math.sqrt(140 / 7), rel=1e-14)


def test_torque_rms_and_rate_by_hand() -> None:
    """Joint 0: tau = T sin(w t) from row 1 (row 0 holds no applied torque, left at 99).

    Rows 1..2000 at 1 kHz over 2 s = 8 periods of 0.25 s: rms T / sqrt 2. The rate's
    difference quotient of a sine: (T/dt) 2 sin(w dt / 2) cos(w (t - dt/2)), rms
    (T/dt) sqrt 2 sin(w dt / 2). Joint 1: tau alternates +-c every tick (chatter): rms c,
    rate 2c/dt. Row 0's 99 must appear in neither.
    """
    amp, w, c = 2.0, 2 * np.pi / 0.25, 0.1
    data = _recording(2001)
    t = _t(data)
    tau = np.zeros((2001, 7))
    tau[:, 0] = amp * np.sin(w * t)
    tau[:, 1] = c * (-1.0) ** np.arange(2001)
    tau[0] = 99.0
    _set(data, "tau", tau)
    m = run_metrics(data, DT, startup_s=0.0)
    assert m["all.joint0_torque_rms_nm"] == pytest.approx(amp / math.sqrt(2), rel=1e-12)
    rate_rms = amp / DT * math.sqrt(2) * math.sin(w * DT / 2)
    # rows 2..2000: 1999 rates over not quite whole periods; the sampled rms is within 1e-3
    assert m["all.joint0_torque_rate_rms_nm_per_s"] == pytest.approx(rate_rms, rel=1e-3)
    assert m["all.joint1_torque_rms_nm"] == pytest.approx(c, rel=1e-15)
    assert m["all.joint1_torque_rate_rms_nm_per_s"] == pytest.approx(2 * c / DT, rel=1e-12)
    assert m["all.joint2_torque_rate_rms_nm_per_s"] == 0.0
    pooled = math.sqrt((m["all.joint0_torque_rms_nm"] ** 2 + c**2) / 7)
    assert m["all.torque_rms_nm"] == pytest.approx(pooled, rel=1e-12)


def test_torque_rate_is_counted_in_the_window_of_its_later_row() -> None:
    """A torque step at row 1000 (t = 1 s): its one rate belongs to the steady window."""
    data = _recording(2000)
    tau = np.zeros((2000, 7))
    tau[1000:, 3] = 0.5
    _set(data, "tau", tau)
    m = run_metrics(data, DT)
    assert m["startup.joint3_torque_rate_rms_nm_per_s"] == 0.0
    assert m["steady.joint3_torque_rate_rms_nm_per_s"] == pytest.approx(
        math.sqrt((0.5 / DT) ** 2 / 1000), rel=1e-12
    )


def test_the_formula_functions_directly() -> None:
    """The small functions work on plain arrays too (their own units, no recording)."""
    d = np.array([-1.0, 1.0, 3.0])
    assert metrics.mean_distance_error(d) == 1.0
    assert metrics.var_distance_error(d) == pytest.approx(8 / 3, rel=1e-15)
    assert metrics.mean_abs_distance_error(d) == pytest.approx(5 / 3, rel=1e-15)
    assert metrics.distance_error_drift(np.array([0.0, 1.0, 2.0]), d) == pytest.approx(4.0)
    assert math.isnan(metrics.distance_error_drift(np.array([1.0]), np.array([1.0])))
    assert math.isnan(metrics.mean_distance_error(np.array([])))
    rate = metrics.torque_rate(np.array([[0.0], [1.0], [3.0]]), 0.5)
    assert rate[:, 0].tolist() == [2.0, 4.0]


# ---------------------------------------------------------------------------- a real run


@pytest.fixture(scope="module")
def paper_run() -> object:
    from bimanual.scenario.loading import load_scenario
    from bimanual.sim.run import simulate

    scenario = load_scenario(ROOT / "configs" / "paper.toml").with_overrides(
        {"time.duration_s": 2.0}
    )
    return simulate(scenario)


def test_real_run_metrics_are_finite_and_keep_the_papers_names(paper_run: object) -> None:
    from bimanual.sim.results import Results

    assert isinstance(paper_run, Results)
    m = run_metrics(paper_run.data, paper_run.scenario.dt)
    assert paper_run.outcome == "completed"
    # every metric finite but the ball's slip, which a recording alone does not have (MuJoCo's)
    assert all(math.isfinite(v) for k, v in m.items() if not k.endswith(".max_ball_slip_m"))
    assert all(math.isnan(m[f"{w}.max_ball_slip_m"]) for w in ("all", "startup", "steady"))
    today = paper_run.metrics()["distance_error"]
    assert m["fig7.mean_error_m"] == pytest.approx(today["mean_abs_m"], abs=1e-15, rel=0)
    assert m["fig7.variance_m2"] == pytest.approx(today["var_m2"], abs=1e-15, rel=0)
    assert m["all.mean_distance_error_m"] == pytest.approx(today["mean_m"], abs=1e-15, rel=0)
    assert m["all.rms_distance_error_m"] == pytest.approx(today["rms_m"], abs=1e-15, rel=0)
    assert m["all.max_abs_distance_error_m"] == today["max_abs_m"]
    rms = paper_run.metrics()["joint_error"]["rms_rad"]
    for i in range(7):
        assert m[f"all.joint{i}_rms_error_rad"] == pytest.approx(rms[i], abs=1e-15, rel=0)
    # the start-up window holds the step start's transient: larger error and torque chatter
    assert m["startup.max_abs_distance_error_m"] > m["steady.max_abs_distance_error_m"]
    assert m["startup.torque_rate_rms_nm_per_s"] > m["steady.torque_rate_rms_nm_per_s"]
    assert m["all.n_samples"] == len(paper_run.data)


def test_summary_json_holds_every_metric_beside_the_papers_names(
    paper_run: object, tmp_path: Path
) -> None:
    """``summary.json``: the original keys as they were, and ``metrics`` with run_metrics."""
    import json

    from bimanual.sim.results import Results

    assert isinstance(paper_run, Results)
    summary = json.loads((paper_run.save(tmp_path) / "summary.json").read_text())
    for key in ("distance_error", "joint_error", "compression", "contact_force", "torque"):
        assert summary[key] == paper_run.metrics()[key]
    assert summary["distance_error"]["mean_abs_m"] == pytest.approx(
        float(np.mean(np.abs(paper_run["distance_error"]))), abs=0, rel=0
    )
    flat = summary["metrics"]
    # the paper's operator is periodic: the ramp's names come on top of METRIC_NAMES
    assert paper_run.operator_period_s == paper_run.scenario.config.operator.period_s
    assert set(METRIC_NAMES) < set(flat)
    assert {k for k in set(flat) - set(METRIC_NAMES)} == {
        f"{w}.distance_error_ramp{x}" for w in WINDOWS for x in ("_m", "_ratio")
    }
    period = paper_run.operator_period_s
    expected = run_metrics(paper_run.data, paper_run.scenario.dt, period_s=period)
    assert flat == {k: v if math.isfinite(v) else None for k, v in expected.items()}


def test_a_non_finite_metric_is_written_as_null(paper_run: object) -> None:
    """A run that ended inside its start-up window has no steady window: null, not NaN."""
    from dataclasses import replace

    from bimanual.sim.results import Results

    assert isinstance(paper_run, Results)
    early = replace(paper_run, data=paper_run.data[:500])
    flat = early.metrics()["metrics"]
    assert flat["steady.mean_abs_distance_error_m"] is None
    assert flat["startup.mean_abs_distance_error_m"] is not None
