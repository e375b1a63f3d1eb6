"""A loop paced to wall-clock time at the control rate, with its lateness measured.

Tick ``k`` is due at ``t_0 + k T``. The loop sleeps until shortly before the deadline and then
spins the last ``spin_s`` (``time.sleep`` on Linux wakes 50-100 us late; spinning trades CPU for
punctuality). The lateness of a tick is ``t_start - t_due``. When the loop falls a whole period
or more behind, it runs the missed periods in one call (``n_ticks > 1``), so simulated time
stays locked to wall-clock time instead of drifting.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

#: Most samples a :class:`SampleBuffer` keeps: ~17 min at 1 kHz (8 MB). Beyond it the newest
#: replace the oldest, so an hour-long session's statistics do not grow its memory.
MAX_SAMPLES = 1 << 20


class SampleBuffer:
    """A float64 buffer of samples (e.g. lateness [s]) with robust summaries: it grows up to
    ``max_samples``, then keeps the latest ``max_samples`` (a ring; ``total`` counts all)."""

    def __init__(self, capacity: int = 4096, max_samples: int = MAX_SAMPLES) -> None:
        self._data = np.empty(min(capacity, max_samples))
        self._n = 0
        self._max = max_samples
        self.total = 0
        self._lock = threading.Lock()

    def append(self, value: float) -> None:
        """Add one sample (amortised O(1))."""
        with self._lock:
            if self._n == self._data.size and self._n < self._max:
                grown = min(2 * self._data.size, self._max)
                self._data = np.concatenate([self._data, np.empty(grown - self._data.size)])
            if self._n < self._data.size:
                self._data[self._n] = value
                self._n += 1
            else:  # full: overwrite the oldest
                self._data[self.total % self._max] = value
            self.total += 1

    def __len__(self) -> int:
        return self._n

    def values(self, last: int | None = None) -> np.ndarray:
        """A copy of the samples, or of the newest ``last`` of them, oldest first."""
        with self._lock:
            n, total = self._n, self.total
            k = n if last is None else min(last, n)
            if n < self._data.size or total <= n:  # not wrapped: in order
                return self._data[n - k : n].copy()
            # Wrapped: the newest sample is just before index total % n. Copy only the k
            # asked for (a roll of the whole ring is 8 MB of temporaries a call, which the
            # C allocator then keeps: the soak saw the server's memory step up by as much).
            first = (total - k) % n
            if first + k <= n:
                return self._data[first : first + k].copy()
            return np.concatenate([self._data[first:n], self._data[: first + k - n]])

    def clear(self) -> None:
        """Forget all samples."""
        with self._lock:
            self._n = 0
            self.total = 0

    def summary(self, scale: float = 1.0, last: int | None = None) -> dict[str, float | int | None]:
        """Median, 99th percentile and max of the samples (the newest ``last`` if given) times
        ``scale``, and their count."""
        v = self.values(last) * scale
        if v.size == 0:
            return {"count": 0, "median": None, "p99": None, "max": None}
        return {
            "count": int(v.size),
            "median": float(np.median(v)),
            "p99": float(np.percentile(v, 99)),
            "max": float(v.max()),
        }


class PacedLoop:
    """Call ``tick(n_ticks)`` once per period, paced to ``time.perf_counter_ns``.

    Parameters
    ----------
    period_s : float
        Control period [s].
    tick : callable
        Called with the number of periods to advance (1 unless the loop fell behind).
    spin_s : float
        Time [s] before each deadline spent spinning instead of sleeping.
    """

    def __init__(self, period_s: float, tick: Callable[[int], None], spin_s: float = 0.0):
        self.period_ns = round(period_s * 1e9)
        self.tick = tick
        self.spin_ns = round(spin_s * 1e9)
        self.lateness = SampleBuffer(capacity=65536)
        self.batched_periods = 0
        self.iterations = 0

    def run(self, stop: threading.Event, duration_s: float | None = None) -> None:
        """Run until ``stop`` is set or ``duration_s`` [s] of wall time has passed."""
        start = time.perf_counter_ns()
        end = None if duration_s is None else start + round(duration_s * 1e9)
        due = start + self.period_ns
        while not stop.is_set() and (end is None or due <= end):
            self._wait_until(due)
            now = time.perf_counter_ns()
            late = now - due
            n = 1 + late // self.period_ns
            if end is not None:  # never run periods due after the end
                n = min(n, 1 + (end - due) // self.period_ns)
            self.lateness.append(late * 1e-9)
            self.iterations += 1
            self.batched_periods += n - 1
            self.tick(n)
            due += n * self.period_ns

    def _wait_until(self, due_ns: int) -> None:
        remaining = due_ns - time.perf_counter_ns() - self.spin_ns
        if remaining > 0:
            time.sleep(remaining * 1e-9)
        while time.perf_counter_ns() < due_ns:
            pass

    def stats(self, last: int | None = None) -> dict[str, float | int | None]:
        """Lateness summary in milliseconds (of the newest ``last`` ticks if given) plus the
        catch-up count."""
        return pacing_stats(self.lateness, self.batched_periods, last)


def pacing_stats(
    lateness: SampleBuffer, batched_periods: int, last: int | None = None
) -> dict[str, float | int | None]:
    """The loop's figures: tick count and lateness median / p99 / max [ms], catch-ups."""
    out = {
        f"lateness_{k}_ms" if k != "count" else "ticks": v
        for k, v in lateness.summary(1e3, last).items()
    }
    out["batched_periods"] = batched_periods
    return out
