r"""What carries over from the analytic model to contact physics: two plants' rankings compared.

``bimanual compare --backend both`` runs the same variants on the same operators on each
plant (:mod:`bimanual.experiments.variants`); :func:`carry_over` reads the two results and
asks whether the analytic model's ranking of the variants survives on MuJoCo.

**Ranking on one plant.** On each operator :math:`o` the variants are ranked by the metric
(1 = lowest; ties share their mean rank); a run that did not complete ranks below every
completed one (its lost ball is worse than any error), tied with the other such runs. A
variant's score is its mean rank over the operators (Friedman's),

.. math:: \bar R_v = \frac{1}{N} \sum_{o=1}^{N} R_{v,o},

and the plant's ranking orders the variants by :math:`\bar R_v`. Mean ranks do not let one
operator's large error outweigh the others, and take the lost balls in.

**Rank correlation.** Spearman's :math:`\rho` and Kendall's :math:`\tau_b` between the two
plants' :math:`\bar R` (scipy.stats; Kendall's p-value under no association, exact when
scipy can), each with a percentile bootstrap interval over operators: the operators are
drawn with replacement (the same draw on both plants, which keeps them paired), both
rankings and the correlation recomputed.

**Pairs.** For variants :math:`a, b`, the order on a plant is the sign of
:math:`\bar R_a - \bar R_b` (negative: :math:`a` ahead), with its bootstrap interval from the
same draws; a pair *flips* when the two plants' signs are opposite, and the flip is *clear*
when both intervals exclude 0. The paired difference of the metric itself over the
operators where both completed (mean and 95% t interval,
:func:`~bimanual.report.stats.paired_difference`) is shown beside it for its size.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import stats as sps

from bimanual.experiments import comparison as cmp
from bimanual.report.document import markdown_cell
from bimanual.report.numbers import number
from bimanual.report.stats import paired_difference

#: The ranked metric: the steady window's mean |distance error| [m], the cross-check's.
METRIC = "steady_mean_abs_distance_error_m"
#: Bootstrap draws of the intervals, and the draws' seed.
N_BOOTSTRAP = 2000
SEED = 0
#: Level of every interval.
LEVEL = 0.95
#: The two plants, in the order compared (their results' ``backend``).
PLANTS = ("analytic", "mujoco")


def operator_ranks(
    rows: Sequence[Mapping[str, Any]],
    variants: Sequence[str],
    operators: Sequence[str],
    metric: str = METRIC,
) -> NDArray[np.float64]:
    """(operators, variants): each variant's rank on each operator, 1 = the lowest ``metric``.

    A run that did not complete, or whose ``metric`` is None, ranks below every completed
    run (tied with the others such); ties share their mean rank.
    """
    by = {(r["operator"], r["variant"]): r for r in rows}
    scores = np.full((len(operators), len(variants)), np.inf)
    for i, o in enumerate(operators):
        for j, v in enumerate(variants):
            r = by[(o, v)]
            if r["outcome"] == "completed" and r.get(metric) is not None:
                scores[i, j] = abs(float(r[metric]))
    return np.asarray(sps.rankdata(scores, axis=1), dtype=float)


def _correlations(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[float, float]:
    """Spearman's rho and Kendall's tau_b of two score vectors (NaN when one is constant)."""
    if np.all(x == x[0]) or np.all(y == y[0]):
        return math.nan, math.nan
    rho = float(sps.spearmanr(x, y).statistic)
    tau = float(sps.kendalltau(x, y).statistic)
    return rho, tau


def _interval(draws: NDArray[np.float64]) -> dict[str, float]:
    """The percentile interval at :data:`LEVEL` of the finite draws (NaN if none)."""
    finite = draws[np.isfinite(draws)]
    if finite.size == 0:
        return {"ci_low": math.nan, "ci_high": math.nan}
    tail = 50.0 * (1.0 - LEVEL)
    low, high = np.percentile(finite, [tail, 100.0 - tail])
    return {"ci_low": float(low), "ci_high": float(high)}


def _metric_difference(
    rows: Sequence[Mapping[str, Any]], a: str, b: str, operators: Sequence[str], metric: str
) -> dict[str, Any]:
    """``metric`` of ``a`` minus ``b`` over the operators both completed (paired t)."""
    by = {(r["operator"], r["variant"]): r for r in rows}
    pairs = [
        (abs(float(by[(o, a)][metric])), abs(float(by[(o, b)][metric])))
        for o in operators
        if all(
            by[(o, v)]["outcome"] == "completed" and by[(o, v)].get(metric) is not None
            for v in (a, b)
        )
    ]
    if not pairs:
        return {"mean": math.nan, "ci_low": math.nan, "ci_high": math.nan, "n": 0}
    return paired_difference([p[0] for p in pairs], [p[1] for p in pairs], LEVEL)


def _completed(rows: Sequence[Mapping[str, Any]], variant: str) -> int:
    return sum(r["variant"] == variant and r["outcome"] == "completed" for r in rows)


def _common(results: Mapping[str, Mapping[str, Any]]) -> tuple[list[str], list[str]]:
    """The variants and the operators both plants ran (in the analytic result's order)."""
    a, m = (results[p] for p in PLANTS)
    variants = [v for v in a["variants"] if v in m["variants"]]
    operators = [o for o in a["operators"] if o in m["operators"]]
    if len(variants) < 2 or len(operators) < 2:
        raise ValueError("carry_over needs two or more variants and operators on both plants")
    return variants, operators


def carry_over(
    results: Mapping[str, Mapping[str, Any]],
    metric: str = METRIC,
    n_bootstrap: int = N_BOOTSTRAP,
    seed: int = SEED,
) -> dict[str, Any]:
    """The two plants' rankings of the same variants over the same operators, compared.

    Parameters
    ----------
    results : mapping
        ``{"analytic": result, "mujoco": result}``: two results of
        :func:`bimanual.experiments.variants.compare` (or their ``summary.json``).
    metric : str
        The ranked ``runs.csv`` column (compared by magnitude).
    n_bootstrap, seed : int
        The bootstrap's draws over operators and their seed.

    Returns
    -------
    dict
        ``ranking`` (per variant, per plant: mean rank, place, completed runs, mean
        metric over its completed runs), ``correlation`` (Spearman, Kendall with its
        p-value, each with its interval), ``pairs`` (every pair's mean-rank difference and
        metric difference on each plant, ``flips`` and ``clear``), ``flipped`` and
        ``kept`` (the pairs whose order flips, and those whose order is clear on both
        plants and the same).
    """
    variants, operators = _common(results)
    ranks = {p: operator_ranks(results[p]["rows"], variants, operators, metric) for p in PLANTS}
    mean = {p: r.mean(axis=0) for p, r in ranks.items()}
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(operators), size=(n_bootstrap, len(operators)))
    boot = {p: r[draws].mean(axis=1) for p, r in ranks.items()}  # (draws, variants)
    corr = np.array(
        [_correlations(a, m) for a, m in zip(boot["analytic"], boot["mujoco"], strict=True)]
    )
    rho, tau = _correlations(mean["analytic"], mean["mujoco"])
    tau_p = (
        math.nan
        if math.isnan(tau)
        else float(sps.kendalltau(mean["analytic"], mean["mujoco"]).pvalue)
    )
    ranking: dict[str, dict[str, Any]] = {}
    for j, v in enumerate(variants):
        ranking[v] = {}
        for p in PLANTS:
            rows = results[p]["rows"]
            done = [
                abs(float(r[metric]))
                for r in rows
                if r["variant"] == v and r["outcome"] == "completed" and r.get(metric) is not None
            ]
            ranking[v][p] = {
                "mean_rank": float(mean[p][j]),
                "place": int(1 + np.sum(mean[p] < mean[p][j])),
                "completed": _completed(rows, v),
                "runs": len(operators),
                "mean_metric": float(np.mean(done)) if done else None,
            }
    pairs = []
    for (i, a), (j, b) in itertools.combinations(enumerate(variants), 2):
        entry: dict[str, Any] = {"a": a, "b": b}
        for p in PLANTS:
            d = float(mean[p][i] - mean[p][j])
            entry[p] = {
                "rank_difference": d,
                **_interval(boot[p][:, i] - boot[p][:, j]),
                "metric_difference": _metric_difference(
                    results[p]["rows"], a, b, operators, metric
                ),
            }
        da, dm = entry["analytic"], entry["mujoco"]
        entry["flips"] = da["rank_difference"] * dm["rank_difference"] < 0.0
        entry["clear"] = _excludes_zero(da) and _excludes_zero(dm)
        pairs.append(entry)
    return {
        "metric": metric,
        "operators": operators,
        "variants": variants,
        "n_bootstrap": n_bootstrap,
        "seed": seed,
        "level": LEVEL,
        "ranking": ranking,
        "correlation": {
            "spearman": {"value": rho, **_interval(corr[:, 0])},
            "kendall": {"value": tau, "p_value": tau_p, **_interval(corr[:, 1])},
        },
        "pairs": pairs,
        "flipped": [[e["a"], e["b"]] for e in pairs if e["flips"]],
        "kept": [[e["a"], e["b"]] for e in pairs if e["clear"] and not e["flips"]],
    }


def _excludes_zero(side: Mapping[str, Any]) -> bool:
    """Whether a pair's bootstrap interval of its mean-rank difference excludes 0."""
    low, high = side["ci_low"], side["ci_high"]
    return bool(np.isfinite(low) and np.isfinite(high) and (low > 0.0 or high < 0.0))


def _ci(side: Mapping[str, Any], factor: float = 1.0) -> str:
    """``+x [low, high]`` of a difference (``n/a`` without an interval)."""
    low, high = side["ci_low"], side["ci_high"]
    if not (np.isfinite(low) and np.isfinite(high)):
        return f"{number(side['mean'] / factor, signed=True)} (no interval)"
    mean, lo, hi = (number(side[k] / factor, signed=True) for k in ("mean", "ci_low", "ci_high"))
    return f"{mean} [{lo}, {hi}]"


def _rank_cell(side: Mapping[str, Any]) -> str:
    return _ci({**side, "mean": side["rank_difference"]})


def markdown(carry: Mapping[str, Any]) -> str:
    """The section "What carries over": both rankings, the correlations, the flipped pairs."""
    metric, n = carry["metric"], len(carry["operators"])
    pct = f"{100 * carry['level']:.0f}%"
    lines = [
        "## What carries over: the analytic model's ranking on contact physics (MuJoCo)",
        "",
        f"The variants ranked on each plant over the same {n} operators by `{metric}` "
        f"({cmp.caption(metric)}): per operator, rank 1 is the lowest and a run that did not "
        "complete ranks below every completed one; a variant's score is its mean rank over "
        "the operators (ties share ranks).",
        "",
        "| variant | analytic place | mean rank | completed | mean [mm] "
        "| MuJoCo place | mean rank | completed | mean [mm] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    order = sorted(carry["variants"], key=lambda v: carry["ranking"][v]["analytic"]["mean_rank"])
    for v in order:
        cells = [markdown_cell(v)]
        for p in PLANTS:
            r = carry["ranking"][v][p]
            m = r["mean_metric"]
            cells += [
                str(r["place"]),
                number(r["mean_rank"], 3),
                f"{r['completed']} / {r['runs']}",
                number(None if m is None else 1e3 * m),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    c = carry["correlation"]
    s, k = c["spearman"], c["kendall"]
    lines += [
        "",
        f"Rank correlation of the two plants' mean ranks ({len(carry['variants'])} variants; "
        f"{pct} percentile bootstrap over operators, {carry['n_bootstrap']} draws, seed "
        f"{carry['seed']}): Spearman rho = {number(s['value'], 3)} "
        f"[{number(s['ci_low'], 3)}, {number(s['ci_high'], 3)}], Kendall tau_b = "
        f"{number(k['value'], 3)} [{number(k['ci_low'], 3)}, {number(k['ci_high'], 3)}] "
        f"(p = {number(k['p_value'], 3)} under no association).",
        "",
    ]
    lines += _pairs_markdown(carry, pct)
    return "\n".join(lines) + "\n"


def _pairs_markdown(carry: Mapping[str, Any], pct: str) -> list[str]:
    flipped = [e for e in carry["pairs"] if e["flips"]]
    kept = [e for e in carry["pairs"] if e["clear"] and not e["flips"]]
    n_pairs = len(carry["pairs"])
    lines = [
        f"**Pairs whose order flips** ({len(flipped)} of {n_pairs}; clear: both {pct} "
        "intervals of the mean-rank difference exclude 0). Mean rank of a minus b "
        "(negative: a ahead) and the metric's paired difference a - b [mm] over the "
        "operators both completed (t interval):",
        "",
    ]
    lines += _pair_table(flipped) if flipped else ["(none)"]
    lines += [
        "",
        f"**Pairs whose order survives, clear on both plants** ({len(kept)} of {n_pairs}):",
        "",
    ]
    lines += _pair_table(kept) if kept else ["(none)"]
    return lines


def _pair_table(entries: Sequence[Mapping[str, Any]]) -> list[str]:
    lines = [
        "| a | b | analytic: rank a - b | MuJoCo: rank a - b | analytic: a - b [mm] "
        "| MuJoCo: a - b [mm] | clear |",
        "|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        a, m = e["analytic"], e["mujoco"]
        cells = [
            markdown_cell(e["a"]),
            markdown_cell(e["b"]),
            _rank_cell(a),
            _rank_cell(m),
            _ci(a["metric_difference"], 1e-3),
            _ci(m["metric_difference"], 1e-3),
            "yes" if e["clear"] else "no",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines
