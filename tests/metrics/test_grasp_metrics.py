"""The grasp's palm-tilt metric: its kernel and its running form against numpy on a recording."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bimanual.tick.step import N_COLUMNS, signal_slices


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
