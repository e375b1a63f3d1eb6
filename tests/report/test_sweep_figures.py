"""The sweep and duel figures draw whatever the runs gave, a run set with no completion too."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bimanual.report.sweep_figures import front_indices, pareto


def test_a_duel_with_no_completed_trial_still_draws_its_pareto_figure(tmp_path: Path) -> None:
    """Every error NaN (every trial dropped the ball): before, the log axis raised ValueError
    and the duel lost its summary."""
    nan = [float("nan")] * 3
    path = pareto({"a": (nan, nan), "b": (nan, [1.0, 2.0, 3.0])}, {}, {}, ("e", "f"),
                  tmp_path / "pareto.png")  # fmt: skip
    assert path.stat().st_size > 0
    csv = path.with_suffix(".csv").read_text().splitlines()
    assert csv[0].split(",") == ["a:error", "a:effort", "b:error", "b:effort"]
    assert len(csv) == 4  # the header and the three trials


def test_the_front_is_the_non_dominated_trials_by_effort() -> None:
    error = np.array([3.0, 1.0, 2.0, np.nan, 0.5])
    effort = np.array([1.0, 2.0, 3.0, 0.1, 4.0])  # (2, 3) is dominated by (1, 2); NaN is left out
    assert list(front_indices(error, effort)) == [0, 1, 4]
