"""The grasp's palm-tilt metric: its kernel and its running form against numpy on a recording."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bimanual.tick.step import N_COLUMNS, signal_slices

ROOT = Path(__file__).resolve().parents[2]


def test_palm_tilt_rms_is_numpys_chunk_by_chunk_too() -> None:
    from bimanual.metrics import descriptors, grasp

    rng = np.random.default_rng(3)
    data = rng.normal(size=(1001, N_COLUMNS))
    tilt = data[:, signal_slices()["palm_tilt_f"]][:, 0]
    rows = rng.random(1001) < 0.6
    want = float(np.sqrt(np.mean(tilt[rows] ** 2)))
    assert grasp.rms_follower_palm_tilt(data, rows, 1e-3) == want
    running = grasp.RmsFollowerPalmTilt(1e-3)
    for start in range(0, 1001, 97):
        running.add(data[start : start + 97], rows[start : start + 97])
    assert abs(running.value() - want) < 1e-12 * want
    assert grasp.NAME in {m.name for m in descriptors.added()}  # registered by default


def test_a_constructed_tilt_gives_the_hand_computed_rms_in_every_window() -> None:
    """2000 rows at 1 ms: the palm turned 0.3 rad off the line for t < 1 s (the start-up
    window), 0.4 rad after it. By hand: startup 0.3, steady 0.4, the whole run
    sqrt((0.09 + 0.16) / 2) = sqrt(0.125) = 0.35355339... rad; a NaN tilt spoils its windows."""
    from bimanual.metrics.offline import run_metrics
    from bimanual.metrics.running import RunningMetrics

    n, dt = 2000, 1e-3
    data = np.zeros((n, N_COLUMNS))
    data[:, 0] = dt * np.arange(n)
    col = signal_slices()["palm_tilt_f"].start
    data[:, col] = np.where(data[:, 0] < 1.0 - 0.5 * dt, 0.3, 0.4)
    got = run_metrics(data, dt)
    assert got["startup.rms_follower_palm_tilt_rad"] == pytest.approx(0.3, rel=1e-14)
    assert got["steady.rms_follower_palm_tilt_rad"] == pytest.approx(0.4, rel=1e-14)
    assert got["all.rms_follower_palm_tilt_rad"] == pytest.approx(0.3535533905932738, rel=1e-14)
    streamed = RunningMetrics(dt)
    for start in range(0, n, 301):
        streamed.add(data[start : start + 301])
    flat = streamed.flat()
    assert flat["all.rms_follower_palm_tilt_rad"] == pytest.approx(0.3535533905932738, rel=1e-14)
    data[1500, col] = np.nan
    got = run_metrics(data, dt)
    assert math.isnan(got["steady.rms_follower_palm_tilt_rad"])
    assert got["startup.rms_follower_palm_tilt_rad"] == pytest.approx(0.3, rel=1e-14)


def _slip_case() -> tuple[np.ndarray, np.ndarray, float]:
    """2000 rows at 1 ms; the hands 0.2 m apart along x, both carried 0.05 m along x from row
    1200 on (the ball with them: no slip). The ball sits at the hands' midpoint but for
    rows 500..999, 1 mm off along x, and rows 1500 on, (0, 3, 4) mm off. By hand: the
    slip's largest is 1 mm in the start-up window (t < 1 s), sqrt(9 + 16) = 5 mm in the
    steady one and over the whole run."""
    n, dt = 2000, 1e-3
    data = np.zeros((n, N_COLUMNS))
    cols = signal_slices()
    data[:, 0] = dt * np.arange(n)
    carry = np.where(np.arange(n)[:, None] >= 1200, [0.05, 0.0, 0.0], 0.0)
    data[:, cols["hand_l"]] = carry
    data[:, cols["hand_f"]] = carry + np.array([0.2, 0.0, 0.0])
    ball = carry + np.array([0.1, 0.0, 0.0])
    ball[500:1000] += [1e-3, 0.0, 0.0]
    ball[1500:] += [0.0, 3e-3, 4e-3]
    return data, ball, dt


def test_the_ball_slip_of_a_constructed_run_is_the_hand_worked_one() -> None:
    from bimanual.backends.mujoco.results import EngineResults, engine_columns
    from bimanual.experiments.comparison import RunSummary
    from bimanual.metrics import descriptors, grasp
    from bimanual.metrics.offline import run_metrics
    from bimanual.scenario.loading import load_scenario

    data, ball, dt = _slip_case()
    # The analytic recording alone has no ball of its own: NaN in every window.
    alone = run_metrics(data, dt)
    assert all(math.isnan(alone[f"{w}.max_ball_slip_m"]) for w in ("all", "startup", "steady"))
    scenario = load_scenario(ROOT / "configs" / "paper.toml")
    assert scenario.dt == dt
    extra = np.zeros((len(data), max(s.stop for s in engine_columns().values())))
    extra[:, engine_columns()["ball"]] = ball
    run = EngineResults(scenario, data, "completed", extra=extra)
    flat = run.flat_metrics()
    assert flat["startup.max_ball_slip_m"] == pytest.approx(1e-3, rel=1e-12)
    assert flat["steady.max_ball_slip_m"] == pytest.approx(5e-3, rel=1e-12)
    assert flat["all.max_ball_slip_m"] == pytest.approx(5e-3, rel=1e-12)
    assert np.max(run.ball_slip()[1200:1500]) < 1e-15  # carried together: no slip
    # compare's summaries carry the steady window's (the headline); the reproduction does not.
    assert (
        RunSummary.of("human-1", "x", run).steady_max_ball_slip_m == flat["steady.max_ball_slip_m"]
    )
    assert "steady_max_ball_slip_m" not in descriptors.reported()
    assert grasp.SLIP in {m.name for m in descriptors.added()}
    # A non-finite ball spoils the windows it lies in.
    extra[1700, engine_columns()["ball"].start] = np.nan
    spoiled = EngineResults(scenario, data, "completed", extra=extra).flat_metrics()
    assert spoiled["steady.max_ball_slip_m"] is None
    assert spoiled["startup.max_ball_slip_m"] == pytest.approx(1e-3, rel=1e-12)
