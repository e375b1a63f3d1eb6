"""run_metrics (vectorised over joints and windows) against a plain reference of each metric.

The reference below is written from the formulas of :mod:`bimanual.metrics.offline`, one metric,
one window and one joint at a time, with no shared intermediates: what the module computed
before it was vectorised. Every value must agree to 1e-12 relative (NaN where the reference
is NaN) on real runs, on runs that ended early and on recordings holding non-finite samples.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bimanual.metrics.offline import STARTUP_S, run_metrics
from bimanual.tick.step import N_COLUMNS, signal_slices

ROOT = Path(__file__).resolve().parents[2]
SL = signal_slices()
RTOL = 1e-12
NAN = float("nan")


def _col(data: np.ndarray, name: str) -> np.ndarray:
    block = data[:, SL[name]]
    return block[:, 0] if block.shape[1] == 1 else block


def _usable(x: np.ndarray) -> bool:
    return x.size > 0 and bool(np.all(np.isfinite(x)))


def ref_mean(x: np.ndarray) -> float:
    return float(np.sum(x) / x.size) if _usable(x) else NAN


def ref_var(x: np.ndarray) -> float:
    if not _usable(x):
        return NAN
    m = np.sum(x) / x.size
    return float(np.sum((x - m) ** 2) / x.size)


def ref_rms(x: np.ndarray) -> float:
    return math.sqrt(float(np.sum(x**2) / x.size)) if _usable(x) else NAN


def ref_max_abs(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if _usable(x) else NAN


def ref_drift(t: np.ndarray, d: np.ndarray) -> float:
    if not (_usable(t) and _usable(d)):
        return NAN
    tc = t - t.mean()
    sxx = float(np.sum(tc * tc))
    if sxx == 0.0:
        return NAN
    return float(np.sum(tc * (d - d.mean()))) / sxx * float(t[-1] - t[0])


def ref_ramp(t: np.ndarray, d: np.ndarray, period: float, harmonics: int = 2) -> float:
    if not (_usable(t) and _usable(d)) or float(t[-1] - t[0]) < period:
        return NAN
    if t.size < 2 + 2 * harmonics + 1:
        return NAN
    w = 2 * math.pi / period
    cols = [np.ones_like(t), t - t[0]]
    for h in range(1, harmonics + 1):
        cols += [np.cos(h * w * t), np.sin(h * w * t)]
    coef = np.linalg.lstsq(np.column_stack(cols), d, rcond=None)[0]
    return float(coef[1]) * float(t[-1] - t[0])


def ref_ratio(value: float, mean_abs: float) -> float:
    return value / mean_abs if mean_abs > 0.0 else NAN


def ref_window(
    data: np.ndarray, dt: float, rows: np.ndarray, period: float | None
) -> dict[str, float]:
    """Every per-window metric, each on its own, joint by joint."""
    t, d = _col(data, "t")[rows], _col(data, "distance_error")[rows]
    rel0 = data[0, SL["hand_f"]] - data[0, SL["hand_l"]]
    rel = _col(data, "hand_f")[rows] - _col(data, "hand_l")[rows] - rel0
    eps = np.sqrt(np.sum(rel**2, axis=1))
    phi = _col(data, "contact_force")[rows] - data[0, SL["contact_force"]][0]
    idx = np.arange(len(data))
    tau = _col(data, "tau")[rows & (idx >= 1)]
    rate_rows = [k for k in range(2, len(data)) if rows[k]]
    tau_all = _col(data, "tau")
    rate = np.array([(tau_all[k] - tau_all[k - 1]) / dt for k in rate_rows]).reshape(-1, 7)
    fb = _col(data, "tau_fb")[rows & (idx >= 1)]
    fb_all = _col(data, "tau_fb")
    fb_rate = np.array([(fb_all[k] - fb_all[k - 1]) / dt for k in rate_rows]).reshape(-1, 7)
    e = _col(data, "e")[rows]
    out = {
        "n_samples": float(rows.sum()),
        "duration_s": float(t[-1] - t[0]) if t.size else NAN,
        "mean_distance_error_m": ref_mean(d),
        "var_distance_error_m2": ref_var(d),
        "mean_abs_distance_error_m": ref_mean(np.abs(d)),
        "var_abs_distance_error_m2": ref_var(np.abs(d)),
        "rms_distance_error_m": ref_rms(d),
        "max_abs_distance_error_m": ref_max_abs(d),
        "distance_error_drift_m": ref_drift(t, d),
        "distance_error_drift_ratio": ref_ratio(ref_drift(t, d), ref_mean(np.abs(d))),
        "mean_hand_to_hand_error_m": ref_mean(eps),
        "rms_hand_to_hand_error_m": ref_rms(eps),
        "max_hand_to_hand_error_m": ref_max_abs(eps),
        "mean_force_error_n": ref_mean(phi),
        "rms_force_error_n": ref_rms(phi),
        "max_abs_force_error_n": ref_max_abs(phi),
    }
    for pooled, name, x in (
        ("joint_rms_error_rad", "rms_error_rad", e),
        ("torque_rms_nm", "torque_rms_nm", tau),
        ("torque_rate_rms_nm_per_s", "torque_rate_rms_nm_per_s", rate),
        ("feedback_torque_rms_nm", "feedback_torque_rms_nm", fb),
        ("feedback_torque_rate_rms_nm_per_s", "feedback_torque_rate_rms_nm_per_s", fb_rate),
    ):
        out[pooled] = ref_rms(x)
        for i in range(7):
            out[f"joint{i}_{name}"] = ref_rms(x[:, i])
    if period is not None:
        ramp = ref_ramp(t, d, period)
        out["distance_error_ramp_m"] = ramp
        out["distance_error_ramp_ratio"] = ref_ratio(ramp, ref_mean(np.abs(d)))
    # the added metric registered by default (bimanual.metrics.grasp), after the built-ins
    out["rms_follower_palm_tilt_rad"] = ref_rms(_col(data, "palm_tilt_f")[rows])
    out["max_ball_slip_m"] = math.nan  # MuJoCo's: a recording alone has no ball of its own
    return out


def reference(
    data: np.ndarray, dt: float, startup_s: float = STARTUP_S, period: float | None = None
) -> dict[str, float]:
    d = _col(data, "distance_error")
    out = {"fig7.mean_error_m": ref_mean(np.abs(d)), "fig7.variance_m2": ref_var(d)}
    early = _col(data, "t") < startup_s - 0.5 * dt
    for window, rows in (("all", np.ones_like(early)), ("startup", early), ("steady", ~early)):
        out.update({f"{window}.{k}": v for k, v in ref_window(data, dt, rows, period).items()})
    return out


def assert_agree(got: dict[str, float], want: dict[str, float]) -> None:
    assert list(got) == list(want)
    for name, w in want.items():
        g = got[name]
        if math.isnan(w):
            assert math.isnan(g), f"{name}: {g} where the reference is NaN"
        else:
            assert g == pytest.approx(w, rel=RTOL, abs=0.0), name


@pytest.fixture(scope="module")
def runs() -> list[tuple[np.ndarray, float, float | None]]:
    """2 s of the paper scenario (its periodic operator) and of a human-like operator."""
    from bimanual.experiments.comparison import human_operator
    from bimanual.scenario.loading import load_scenario
    from bimanual.sim.run import simulate

    scenario = load_scenario(ROOT / "configs" / "paper.toml").with_overrides(
        {"time.duration_s": 2.0, "controller.name": "pd-ff"}
    )
    paper = simulate(scenario)
    human = simulate(scenario, human_operator(scenario, 3))
    return [(paper.data, scenario.dt, paper.operator_period_s), (human.data, scenario.dt, None)]


def test_real_runs_agree_with_the_reference(runs: list) -> None:
    for data, dt, period in runs:
        assert_agree(run_metrics(data, dt, period_s=period), reference(data, dt, period=period))


@pytest.mark.parametrize("startup_s", [0.0, 0.4, 1.0, 1.9995, 5.0])
def test_any_window_boundary_agrees(runs: list, startup_s: float) -> None:
    data, dt, period = runs[0]
    got = run_metrics(data, dt, startup_s=startup_s, period_s=period)
    assert_agree(got, reference(data, dt, startup_s, period))


@pytest.mark.parametrize("rows", [1, 2, 3, 700, 1001])
def test_runs_that_ended_early_agree(runs: list, rows: int) -> None:
    """(No rows at all: tests/metrics/test_metrics.py; the reference needs row 0.)"""
    data, dt, _ = runs[1]
    part = data[:rows].copy()
    assert_agree(run_metrics(part, dt, period_s=4.0), reference(part, dt, period=4.0))


@pytest.mark.parametrize(
    ("signal", "row", "value"),
    [
        ("distance_error", 1500, np.nan),
        ("distance_error", 10, np.inf),
        ("hand_f", 1999, np.nan),
        ("contact_force", 300, -np.inf),
        ("e", 1200, np.nan),
        ("tau", 1, np.inf),
        ("tau", 1000, 1e308),  # finite, but its rates overflow to inf
        ("tau_fb", 1200, np.nan),
        ("t", 2000, np.nan),
        ("palm_tilt_f", 1500, np.nan),
    ],
)
def test_non_finite_samples_agree(runs: list, signal: str, row: int, value: float) -> None:
    """A non-finite value of one signal (or joint) makes NaN only what the reference does."""
    data = runs[1][0].copy()
    sl = SL[signal]
    data[row, sl.start + (sl.stop - sl.start) // 2] = value
    with np.errstate(over="ignore", invalid="ignore"):
        got = run_metrics(data, 1e-3)
        want = reference(data, 1e-3)
    assert_agree(got, want)
    assert any(math.isnan(v) for v in got.values())


def test_random_recordings_agree() -> None:
    rng = np.random.default_rng(7)
    for n in (5, 999, 1000, 1001, 2500):
        data = rng.normal(size=(n, N_COLUMNS))
        data[:, SL["t"]] = (np.arange(n) * 1e-3)[:, None]
        assert_agree(run_metrics(data, 1e-3, period_s=0.5), reference(data, 1e-3, period=0.5))
