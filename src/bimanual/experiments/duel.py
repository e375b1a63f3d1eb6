"""A duel of controllers: each tuned with the same budget, judged on held-out operators.

Every controller is tuned (:mod:`bimanual.experiments.tuning`) with the same number of
trials, the same sampler seed, objective and training operators; then each one's best
parameters run on held-out operators whose seeds are disjoint from the training ones, and
the controllers are compared as ``bimanual compare`` does: paired over the operators on which
both completed (mean difference with a 95% t interval, wins), on the tuned metric and on the
effort. The verdict is one sentence read off those intervals: a difference is claimed only
when its interval excludes zero.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from bimanual.report.document import markdown_cell
from bimanual.report.numbers import number
from bimanual.report.stats import comparison_table, outcome_table


def paired(
    held_out: Mapping[str, Sequence[Mapping[str, Any]]], metric: str
) -> dict[str, Any] | None:
    """:func:`~bimanual.report.stats.comparison_table` of ``metric`` over the held-out runs
    that completed for every controller (the first one the reference); None if < 2 pairs."""
    values = {
        c: {r["operator"]: r[metric] for r in rows if r["outcome"] == "completed"}
        for c, rows in held_out.items()
    }
    shared = set.intersection(*(set(v) for v in values.values()))
    if len(shared) < 2:
        return None
    return comparison_table({c: {o: v[o] for o in shared} for c, v in values.items()}, metric)


def outcome_statistics(held_out: Mapping[str, Sequence[Mapping[str, Any]]]) -> dict[str, Any]:
    """The held-out outcomes per controller (:func:`~bimanual.report.stats.outcome_table`):
    completions with their 95% Wilson interval, lost balls by cause, each controller against
    the first by the exact McNemar test, and every operator's outcome."""
    return outcome_table(
        {c: {r["operator"]: r["outcome"] for r in rows} for c, rows in held_out.items()},
        {c: {r["operator"]: r.get("cause") for r in rows} for c, rows in held_out.items()},
    )


def outcomes(rows: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """How many runs ended in each outcome."""
    out: dict[str, int] = {}
    for r in rows:
        out[r["outcome"]] = out.get(r["outcome"], 0) + 1
    return out


def _claim(d: Mapping[str, Any]) -> str:
    """``lower``, ``higher`` or ``no different`` from a difference's interval (ref - other)."""
    if d["ci_low"] != d["ci_low"]:  # NaN: every difference equal
        return "lower" if d["mean"] < 0 else "higher" if d["mean"] > 0 else "no different"
    if d["ci_high"] < 0:
        return "lower"
    if d["ci_low"] > 0:
        return "higher"
    return "no different"


def verdict(error: Mapping[str, Any] | None, effort: Mapping[str, Any] | None, n_test: int) -> str:
    """One sentence from the paired intervals: the reference against each other controller."""
    if error is None:
        return (
            "No verdict: fewer than two held-out operators on which every tuned controller "
            "completed."
        )
    ref = next(iter(error["per_controller"]))
    parts = []
    for other, vs in error["versus"].items():
        d = vs["difference"]
        claim = _claim(d)
        text = (
            f"tuned {ref}'s {error['metric']} is {claim} than tuned {other}'s"
            if claim != "no different"
            else f"tuned {ref} and tuned {other} do not differ in {error['metric']}"
        )
        text += f" ({_signed_interval(d)}, lower on {vs['wins']} of {len(error['operators'])})"
        if effort is not None and other in effort["versus"]:
            e = effort["versus"][other]["difference"]
            text += f", and {ref}'s effort is {_claim(e)} ({effort['metric']} "
            text += f"{_signed_interval(e)})"
        parts.append(text)
    return (
        f"On {len(error['operators'])} of {n_test} held-out operators (95% paired t intervals "
        f"of {ref} minus the other): " + "; ".join(parts) + "."
    )


def _signed_interval(d: Mapping[str, Any]) -> str:
    """A paired difference as ``+mean [+low, +high]`` (:func:`~bimanual.report.numbers.number`)."""
    return (
        f"{number(d['mean'], signed=True)} "
        f"[{number(d['ci_low'], signed=True)}, {number(d['ci_high'], signed=True)}]"
    )


def markdown(result: Mapping[str, Any]) -> str:
    """The duel's report: the set-up, each controller's best, the paired tables, the verdict."""
    objective = result["objective"]
    penalty = (
        f" + {objective['effort_weight']:g} x mean `{objective['effort_metric']}`"
        if objective["effort_weight"]
        else ""
    )
    lines = [
        "# Duel: every controller tuned with the same budget, judged on held-out operators",
        "",
        f"- scenario: `{result['scenario']}`; overrides: `{result['set'] or 'none'}`; "
        f"plant: {result.get('backend', 'analytic')}",
        f"- budget: {result['trials']} finished trials each, sampler seed {result['seed']}, "
        f"objective: mean `{objective['metric']}` over the training operators{penalty} "
        f"(a failed trial: {objective['failure_value']:g} x (1 + share of time not run))",
        f"- training operators: {', '.join(result['train_operators'])}",
        "- held-out operators (seeds disjoint from training): "
        + ", ".join(result["test_operators"]),
        "",
        "| controller | best trial | training value | held-out outcomes | parameters |",
        "|---|---|---|---|---|",
    ]
    for c, best in result["best"].items():
        if best is None:
            lines.append(f"| {c} | - | - | - | no trial completed every training run |")
            continue
        shown = ", ".join(f"{k} = {number(v, 4, trim=True)}" for k, v in best["params"].items())
        counts = ", ".join(f"{k} {n}" for k, n in sorted(best["outcomes"].items()))
        cells = [c, best["trial"], number(best["value"], 4), counts, shown]
        lines.append("| " + " | ".join(markdown_cell(str(x)) for x in cells) + " |")
    if result.get("outcome_statistics"):
        lines += ["", *_outcome_lines(result["outcome_statistics"])]
    for table in (result["error"], result["effort"]):
        if table is not None:
            lines += ["", *_paired_table(table)]
    lines += ["", f"**Verdict.** {result['verdict']}", "", "![Pareto](pareto.png)", ""]
    return "\n".join(lines)


def _paired_table(table: Mapping[str, Any]) -> list[str]:
    ref = next(iter(table["per_controller"]))
    n = len(table["operators"])
    lines = [
        f"**{table['metric']}** on the {n} held-out operators all completed "
        f"(mean +- sd; {ref} minus the other, 95% t interval):",
        "",
        f"| controller | mean | sd | {ref} - this | 95% CI | {ref} lower on |",
        "|---|---|---|---|---|---|",
    ]
    for c, stats in table["per_controller"].items():
        row = f"| {c} | {number(stats['mean'], 4)} | {number(stats['sd'])} |"
        if c == ref:
            lines.append(row + " - | - | - |")
            continue
        vs = table["versus"][c]
        d = vs["difference"]
        mean, ci = _signed_interval(d).split(" ", 1)
        lines.append(row + f" {mean} | {ci} | {vs['wins']} / {n} |")
    return lines


def _outcome_lines(stats: Mapping[str, Any]) -> list[str]:
    """Held-out completions per controller (95% Wilson), the McNemar test against the first."""
    ref = next(iter(stats["per_controller"]))
    lines = [
        "**Held-out outcomes** (every operator; tracking statistics below only over those all "
        "completed):",
        "",
        f"| controller | completed | 95% Wilson | lost balls by cause | only {ref} / only this "
        "completed | exact McNemar p |",
        "|---|---|---|---|---|---|",
    ]
    for c, o in stats["per_controller"].items():
        w = o["completion"]
        causes = ", ".join(f"{k} {n}" for k, n in o["dropped_by_cause"].items()) or "-"
        vs = stats["versus"].get(c)
        test = (
            "- | -" if vs is None else f"{vs['only_a']} / {vs['only_b']} | {number(vs['p_value'])}"
        )
        lines.append(
            f"| {c} | {o['completed']} / {o['runs']} | [{number(w['ci_low'], 2)}, "
            f"{number(w['ci_high'], 2)}] "
            f"| {causes} | {test} |"
        )
    return lines
