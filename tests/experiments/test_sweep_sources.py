"""One operator instance per worker (``sweep.shared_source``) and its kept positions."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bimanual.experiments import sweep as sw
from bimanual.operator import HumanOperator

ROOT = Path(__file__).resolve().parents[2]
T = np.arange(2001) * 1e-3


def test_positions_at_the_same_times_are_the_first_evaluation_copied() -> None:
    op = HumanOperator(seed=4, duration=2.0)
    first = op.positions(T)
    again = op.positions(T)
    assert np.array_equal(again, first) and again is not first
    again[:] = 0.0  # a caller's edit reaches no later call
    assert np.array_equal(op.positions(T), HumanOperator(seed=4, duration=2.0).positions(T))


def test_positions_at_other_times_are_evaluated() -> None:
    op = HumanOperator(seed=4, duration=2.0)
    op.positions(T)
    later = T[::7] + 0.3
    assert np.array_equal(op.positions(later), HumanOperator(seed=4, duration=2.0).positions(later))
    assert op.positions(later[:5]).shape == (5, 3)


def test_equal_sources_are_one_instance_and_others_their_own() -> None:
    a, b = HumanOperator(seed=9, duration=2.0), HumanOperator(seed=9, duration=2.0)
    assert sw.shared_source(a) is sw.shared_source(b)
    c = HumanOperator(seed=9, duration=3.0)
    assert sw.shared_source(c) is c

    class Unhashable:
        __hash__ = None  # type: ignore[assignment]
        duration_s = 1.0

        def positions(self, t: np.ndarray) -> np.ndarray:
            return np.zeros((len(t), 3))

    u = Unhashable()
    assert sw.shared_source(u) is u  # type: ignore[arg-type]


def test_a_run_with_the_kept_positions_is_the_run_without() -> None:
    """The same job twice in one process (the second on the kept positions): equal rows."""
    work = sw.load_sweep(ROOT / "configs" / "sweeps" / "benchmark.toml")
    job = work.jobs()[12]
    scenario = sw._point_scenario(work.base, job)
    assert not isinstance(scenario, str)
    sw._shared.cache_clear()
    first, _, _ = sw.run_job(scenario, job)
    second, _, _ = sw.run_job(scenario, job)
    assert first == second and first["outcome"] == "completed"
