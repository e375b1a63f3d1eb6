"""Statistics of the controller comparison: per run, across operators, paired differences.

The paper compares one fuzzy and one fixed-gain run on one operator motion (Sec. III-C). With
seeded operators the comparison becomes a paired experiment: the same operator input and the
same initial state for every controller, so the per-operator difference removes the
operator's own difficulty, and a t interval over operators says whether a difference is more
than chance.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats as sps

#: The paper's reported Fig. 7 statistics (Sec. III-C; units not printed) and IK precision.
PAPER: dict[str, Any] = {
    "fixed": {"mean": 0.117, "var": 0.0125},
    "fuzzy": {"mean": 0.0409, "var": 0.0017},
    "ik_max_error": 1.02e-3,
    "ik_mean_error_at_most": 1.1e-3,
}


def mean_sd(values: Sequence[float]) -> dict[str, float]:
    """Mean and sample standard deviation (ddof = 1; 0 for a single value)."""
    x = np.asarray(values, dtype=float)
    return {"mean": float(x.mean()), "sd": float(x.std(ddof=1)) if x.size > 1 else 0.0}


def paired_difference(
    a: Sequence[float], b: Sequence[float], level: float = 0.95
) -> dict[str, Any]:
    """Mean of ``a - b`` over paired samples with its two-sided t confidence interval.

    .. math:: \\bar d \\pm t_{n-1, (1+\\gamma)/2}\\, s_d / \\sqrt n

    Returns ``mean``, ``ci_low``, ``ci_high``, ``n`` and the paired t test's ``p_value``
    (NaN interval and p for fewer than two pairs).
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    n = d.size
    out: dict[str, Any] = {"mean": float(d.mean()), "n": int(n), "level": level}
    if n < 2 or np.all(d == d[0]):
        out.update(ci_low=float("nan"), ci_high=float("nan"), p_value=float("nan"))
        return out
    half = sps.t.ppf(0.5 + level / 2, n - 1) * d.std(ddof=1) / np.sqrt(n)
    out.update(
        ci_low=float(d.mean() - half),
        ci_high=float(d.mean() + half),
        p_value=float(sps.ttest_rel(a, b).pvalue),
    )
    return out


def wins(a: Sequence[float], b: Sequence[float]) -> int:
    """How many pairs ``a`` is strictly lower (better) than ``b``."""
    return int(np.sum(np.asarray(a) < np.asarray(b)))


def comparison_table(values: Mapping[str, Mapping[str, float]], metric: str) -> dict[str, Any]:
    """Across operators: mean +- sd of ``metric`` per controller, and each vs the first.

    Parameters
    ----------
    values : mapping
        ``values[controller][operator]``, the metric of each run; the first controller is the
        reference. Only the operators every controller ran are used, in sorted order, so that
        the samples are paired.
    metric : str
        The metric's name, recorded in the table.

    Returns
    -------
    dict
        ``metric``, ``operators``, ``per_controller`` (mean and sd of each) and ``versus``
        (each other controller: the reference minus it, :func:`paired_difference`, and the
        reference's ``wins`` and ``losses``).
    """
    controllers = list(values)
    operators = sorted(set.intersection(*(set(values[c]) for c in controllers)))
    paired = {c: [values[c][o] for o in operators] for c in controllers}
    ref = controllers[0]
    return {
        "metric": metric,
        "operators": operators,
        "per_controller": {c: mean_sd(paired[c]) for c in controllers},
        "versus": {
            c: {
                "difference": paired_difference(paired[ref], paired[c]),
                "wins": wins(paired[ref], paired[c]),
                "losses": wins(paired[c], paired[ref]),
            }
            for c in controllers[1:]
        },
    }
