"""The metric descriptors: the registry is what run_metrics writes, and one added descriptor
reaches summary.json, RunSummary, the paired statistics and the reports."""

from __future__ import annotations

import importlib
import json
import math
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bimanual.metrics import descriptors
from bimanual.metrics.offline import run_metrics
from bimanual.metrics.running import RunningMetrics
from bimanual.tick.step import N_COLUMNS, signal_slices

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"
DT = 1e-3
#: The unit each name's ending stands for (the names' convention, docs/architecture.md).
UNIT_OF_SUFFIX = {
    "_m": "m", "_m2": "m^2", "_n": "N", "_rad": "rad", "_nm": "N m", "_nm_per_s": "N m/s",
    "_s": "s", "_ratio": "-", "n_samples": "-",
}  # fmt: skip


def _recording(n: int, finite: bool = True) -> np.ndarray:
    rng = np.random.default_rng(3)
    data = rng.normal(size=(n, N_COLUMNS))
    data[:, 0] = DT * np.arange(n)
    if not finite:
        data[-1, signal_slices()["tau"]] = np.nan  # the per-statistic (numpy) path
    return data


@pytest.mark.parametrize("finite", [True, False])
@pytest.mark.parametrize("period_s", [None, 0.5])
def test_the_registry_lists_exactly_the_keys_run_metrics_writes(
    finite: bool, period_s: float | None
) -> None:
    """Both evaluations (compiled, and per statistic for a non-finite run) write the
    registry's keys in its order: the descriptors and the kernels agree."""
    got = run_metrics(_recording(1500, finite), DT, period_s=period_s)
    assert tuple(got) == descriptors.flat_names(period_s is not None)
    # per window: 16 pooled built-ins, 5 per-joint ones (pooled + 7 joints), the ramp's 2,
    # then the added palm tilt and ball slip (bimanual.metrics.grasp), last
    assert len(got) == 2 + 3 * (16 + 5 * 8 + (2 if period_s else 0) + 2)
    assert list(got)[-2:] == ["steady.rms_follower_palm_tilt_rad", "steady.max_ball_slip_m"]


def test_every_registered_descriptor_is_complete() -> None:
    """Each unit matches its name's ending; each built-in kernel names a function of the
    metrics, each added one is a function with its running form (streamed runs write it);
    each headline window is one of its windows. The added ones by default are the grasp's."""
    for m in descriptors.metrics():
        suffix = next(s for s in sorted(UNIT_OF_SUFFIX, key=len, reverse=True)
                      if m.name.endswith(s))  # fmt: skip
        assert m.unit == UNIT_OF_SUFFIX[suffix], m.name
        if isinstance(m.kernel, str):
            module, _, function = m.kernel.rpartition(".")
            assert callable(getattr(importlib.import_module(module), function)), m.kernel
        else:
            assert callable(m.kernel) and m.running is not None, m.name
        assert set(m.headline) <= set(m.windows) and m.formula and m.caption
    assert [m.name for m in descriptors.added()] == [
        "rms_follower_palm_tilt_rad",
        "max_ball_slip_m",
    ]


def test_the_consumers_constants_are_the_descriptors() -> None:
    from bimanual.experiments import comparison as cmp
    from bimanual.experiments import reproduction

    assert "steady.mean_abs_distance_error_m" in cmp.HEADLINE_METRICS
    assert cmp.HEADLINE_METRICS[-1] == "startup.max_abs_distance_error_m"
    added = ["steady.rms_follower_palm_tilt_rad", "steady.max_ball_slip_m"]
    assert list(cmp.HEADLINE_METRICS[-3:-1]) == added  # the added, last
    assert len(cmp.HEADLINE_METRICS) == 13
    assert list(reproduction.STATISTICS)[-1] == "mean_abs_m"
    assert set(cmp.HEADLINE_FIELDS) - set(reproduction.STATISTICS) == {
        "steady_distance_error_drift_m",
        "steady_torque_rms_nm",
        "steady_max_ball_slip_m",  # MuJoCo's only: not the reproduction's (analytic)
    }
    assert reproduction.STATISTICS["steady_rms_force_error_n"] == (
        "squeeze-force error F - F0, RMS, steady window [N]"
    )
    assert reproduction.STATISTICS["steady_rms_follower_palm_tilt_rad"] == (
        "follower palm's tilt off facing the ball, RMS, steady window [rad]"
    )


# ------------------------------------------------------------- an added metric, end to end

_HAND = signal_slices()["hand_f"]
NAME = "follower_peak_speed_m_per_s"
FIELD = "steady_" + NAME


def _speeds(hand: np.ndarray, dt: float) -> np.ndarray:
    """The hand's speed over each tick, row k's from rows k - 1 and k [m/s]."""
    return np.asarray(np.linalg.norm(np.diff(hand, axis=0), axis=1) / dt)


def peak_speed(data: np.ndarray, rows: np.ndarray, dt: float) -> float:
    r""":math:`\max_k \lVert X^f_k - X^f_{k-1} \rVert / \Delta t` over the window's rows k >= 1."""
    x = _speeds(data[:, _HAND], dt)[rows[1:]]
    return float(np.max(x)) if x.size and np.all(np.isfinite(x)) else math.nan


class PeakSpeed:
    """:func:`peak_speed`, chunk by chunk."""

    def __init__(self, dt: float) -> None:
        self.dt, self.last, self.peak, self.ok, self.n = dt, None, -math.inf, True, 0

    def add(self, block: np.ndarray, keep: np.ndarray) -> None:
        hand = block[:, _HAND]
        rows = keep if self.last is not None else keep[1:]
        x = _speeds(hand if self.last is None else np.vstack([self.last, hand]), self.dt)[rows]
        self.last = hand[-1:].copy()
        self.ok &= bool(np.all(np.isfinite(x)))
        self.n += x.size
        self.peak = max(self.peak, float(np.max(x))) if x.size else self.peak

    def value(self) -> float:
        return self.peak if self.n and self.ok else math.nan


@pytest.fixture
def follower_peak_speed() -> Iterator[descriptors.Metric]:
    """The follower hand's peak speed, registered for the test and removed after it."""
    metric = descriptors.register(
        descriptors.Metric(
            NAME, "m/s", r"\max_k \lVert X^f_k - X^f_{k-1} \rVert / \Delta t",
            "follower hand's peak speed", kernel=peak_speed, running=PeakSpeed,
            headline=("steady",),
        )
    )  # fmt: skip
    try:
        yield metric
    finally:
        descriptors.unregister(NAME)


def test_an_added_metric_reaches_every_consumer(
    follower_peak_speed: descriptors.Metric, tmp_path: Path
) -> None:
    from bimanual.experiments import comparison as cmp
    from bimanual.experiments import reproduction
    from bimanual.experiments.variants import CompareConfig, compare, parse_variant, write
    from bimanual.scenario.loading import load_scenario
    from bimanual.sim.run import simulate

    base = load_scenario(PAPER).with_overrides({"time.duration_s": 1.5, "operator.duration_s": 1.5})
    results = simulate(base)
    # summary.json: every window's value, the independent definition's on the recording
    run = results.save(tmp_path / "run")
    written = json.loads((run / "summary.json").read_text())["metrics"]
    hand, t = results["hand_f"], results["t"]
    speed = np.linalg.norm(hand[1:] - hand[:-1], axis=1) / base.dt
    steady = speed[t[1:] >= 1.0 - 0.5 * base.dt]
    assert steady.size == 501  # rows 1000..1500
    assert written[f"steady.{NAME}"] == pytest.approx(float(steady.max()), rel=1e-12)
    assert written[f"all.{NAME}"] == pytest.approx(float(speed.max()), rel=1e-12)
    assert list(written)[-1] == f"steady.{NAME}"  # after the built-in metrics
    # the palm tilt registered by default (bimanual.metrics.grasp): the RMS of the recorded
    # tilt over the steady rows, numpy's
    tilt = results["palm_tilt_f"][t >= 1.0 - 0.5 * base.dt]
    assert tilt.size == 501 and np.any(tilt != 0.0)
    want_tilt = float(np.sqrt(np.mean(tilt**2)))
    assert written["steady.rms_follower_palm_tilt_rad"] == pytest.approx(want_tilt, rel=1e-12)
    # streamed in chunks, the running form gives the same
    running = RunningMetrics(base.dt)
    for start in range(0, len(results.data), 333):
        running.add(results.data[start : start + 333])
    assert running.flat()[f"startup.{NAME}"] == written[f"startup.{NAME}"]
    # RunSummary, the headline metrics, the reproduction's statistics
    summary = cmp.RunSummary.of("paper", "fuzzy", results)
    assert getattr(summary, FIELD) == written[f"steady.{NAME}"]
    assert summary.row()[FIELD] == written[f"steady.{NAME}"]
    tilt_field = "steady_rms_follower_palm_tilt_rad"
    assert getattr(summary, tilt_field) == written["steady.rms_follower_palm_tilt_rad"]
    assert cmp.HEADLINE_METRICS[-2] == f"steady.{NAME}"  # the steady ones, then the start-up's
    caption = "follower hand's peak speed, steady window [m/s]"
    assert reproduction.STATISTICS[FIELD] == caption
    # a short compare: its rows, paired statistics and report
    variants = (parse_variant("fuzzy-pd-ff"), parse_variant("pd-ff"))
    result = compare(CompareConfig(base, variants, n_humans=2, processes=1))
    values = {(r["operator"], r["variant"]): r[FIELD] for r in result["rows"]}
    assert all(v is not None and v > 0.0 for v in values.values())
    ops = result["operators"]
    d = [values[(o, "fuzzy-pd-ff")] - values[(o, "pd-ff")] for o in ops]
    versus = result["statistics"][FIELD]["versus"]["pd-ff"]
    assert versus["difference"]["mean"] == pytest.approx(np.mean(d), rel=1e-12)
    write(result, tmp_path / "compare")
    assert f"**{FIELD}** ({caption})" in (tmp_path / "compare" / "report.md").read_text()
    saved = json.loads((tmp_path / "compare" / "summary.json").read_text())
    assert FIELD in saved["statistics"] and FIELD in saved["rows"][0]
    assert tilt_field in saved["statistics"] and tilt_field in saved["rows"][0]


def test_an_unregistered_metric_is_gone(follower_peak_speed: descriptors.Metric) -> None:
    from bimanual.experiments import comparison as cmp

    assert f"steady.{NAME}" in cmp.HEADLINE_METRICS
    with pytest.raises(ValueError, match="already registered"):
        descriptors.register(follower_peak_speed)
    descriptors.unregister(NAME)
    try:
        assert f"steady.{NAME}" not in cmp.HEADLINE_METRICS
        assert f"all.{NAME}" not in run_metrics(_recording(10), DT)
    finally:
        descriptors.register(follower_peak_speed)  # for the fixture to remove
    with pytest.raises(ValueError, match="not an added metric"):
        descriptors.unregister("rms_force_error_n")
    with pytest.raises(ValueError, match="windows"):
        descriptors.register(replace(follower_peak_speed, name="x_m", windows=("fig7",)))
    with pytest.raises(ValueError, match="one value"):
        descriptors.register(replace(follower_peak_speed, name="x_m", per_joint="x_m"))
