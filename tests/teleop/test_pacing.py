"""The paced loop keeps simulated time locked to wall time, whatever the lateness."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from bimanual.teleop.pacing import PacedLoop, SampleBuffer


def test_sample_buffer_summary_matches_numpy() -> None:
    rng = np.random.default_rng(5)
    values = rng.exponential(1e-4, 10_000)
    buf = SampleBuffer(capacity=16)  # grows many times
    for v in values:
        buf.append(float(v))
    s = buf.summary(1e3)
    assert s["count"] == 10_000
    assert s["median"] == pytest.approx(np.median(values) * 1e3, rel=1e-12)
    assert s["p99"] == pytest.approx(np.percentile(values, 99) * 1e3, rel=1e-12)
    assert s["max"] == pytest.approx(values.max() * 1e3, rel=1e-12)
    assert SampleBuffer().summary()["median"] is None


@pytest.mark.parametrize("stall_s", [0.0, 0.012])
def test_periods_are_caught_up_after_a_stall(stall_s: float) -> None:
    ticks: list[int] = []

    def tick(n: int) -> None:
        ticks.append(n)
        if len(ticks) == 50 and stall_s:
            time.sleep(stall_s)  # a slow tick: the next call must cover the missed periods

    loop = PacedLoop(1e-3, tick)
    t0 = time.perf_counter()
    loop.run(threading.Event(), duration_s=0.3)
    wall = time.perf_counter() - t0
    # Every period due within the 0.3 s is run exactly once, batched or not.
    assert sum(ticks) == 300
    assert wall == pytest.approx(0.3, abs=0.05)
    if stall_s:
        assert max(ticks) >= 10 and loop.batched_periods >= 10
    assert loop.stats()["ticks"] == len(ticks)


def test_a_sample_buffer_keeps_the_latest_samples_within_its_bound() -> None:
    from bimanual.teleop.pacing import SampleBuffer

    buf = SampleBuffer(capacity=4, max_samples=8)
    for k in range(20):
        buf.append(float(k))
    assert len(buf) == 8 and buf.total == 20
    assert sorted(buf.values()) == [float(k) for k in range(12, 20)]
    assert buf.summary()["max"] == 19.0 and buf.summary()["count"] == 8


def test_a_full_buffer_gives_its_newest_samples_oldest_first() -> None:
    buf = SampleBuffer(capacity=2, max_samples=8)
    for v in range(13):  # grows 2 -> 4 -> 8, then overwrites the oldest
        buf.append(float(v))
    assert buf.values().tolist() == [5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0]
    assert buf.values(3).tolist() == [10.0, 11.0, 12.0]
    assert buf.summary(last=3) == {"count": 3, "median": 11.0, "p99": 11.98, "max": 12.0}
    short = SampleBuffer(capacity=2, max_samples=8)
    for v in range(3):
        short.append(float(v))
    assert short.values(2).tolist() == [1.0, 2.0] and short.values(9).tolist() == [0.0, 1.0, 2.0]
