"""The baselines' table from ``bimanual compare`` runs' ``summary.json`` files: printed, and
written as a results file that docs/baselines.md renders (``scripts/render_docs.py``).

usage: python scripts/baselines_table.py [--out FILE.json] LABEL=DIR [LABEL=DIR ...]

Each DIR is the ``--out`` of one ``bimanual compare`` with the baselines as variants
(docs/baselines.md gives the commands); the first variant is the reference. Per scenario and
controller: the outcomes (completed, dropped by cause, damaged, diverged) with the Wilson 95%
interval of the completion rate and the exact McNemar test of the completions against the
reference's; the steady window's mean distance error |d| over the controller's own completed
runs and its paired difference from the reference (reference minus it: mean, 95% interval,
the pairs, the operators the reference was lower on), over the operators both completed only;
the squeeze-force error (RMS) and the effort, the RMS torque and torque rate each beside its
feedback part alone (the command less its structure's feed-forward: gravity and the model
terms, which dominate the total), with the feedback torque's paired difference likewise.

The results file (``--out``) keeps ``source`` (this command, and per scenario its run's id,
folder, scenario name and the ball and payload values it ran with, read from the summary) and
``rows``, one per scenario and controller, each keyed ``"LABEL: CONTROLLER"``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

DISTANCE = "steady_mean_abs_distance_error_m"
FEEDBACK = "steady_feedback_torque_rms_nm"
#: (summary metric, row field, table header, scale of the field from the metric's SI unit)
COLUMNS = (
    ("steady_rms_force_error_n", "force_error_mn", "force err. [mN]", 1e3),
    ("steady_torque_rms_nm", "torque_rms_nm", "torque [N m]", 1.0),
    (FEEDBACK, "feedback_torque_rms_nm", "feedback torque [N m]", 1.0),
    ("steady_torque_rate_rms_nm_per_s", "torque_rate_rms_nm_per_s", "torque rate [N m/s]", 1.0),
    (
        "steady_feedback_torque_rate_rms_nm_per_s",
        "feedback_torque_rate_rms_nm_per_s",
        "feedback rate [N m/s]",
        1.0,
    ),
)


def _mean(stats: dict[str, Any], metric: str, label: str, scale: float) -> float | None:
    """The metric's mean over the variant's completed runs, scaled (None: none completed)."""
    pv = stats[metric]["per_variant"][label]
    return scale * pv["mean"] if pv["n"] else None


def _paired(
    stats: dict[str, Any], metric: str, label: str, scale: float, reference: bool
) -> dict[str, Any]:
    """The reference minus ``label`` over the operators both completed: ``pairs``, ``mean``
    and ``ci`` ([low, high], scaled; None below two pairs), ``wins`` (reference lower) and
    ``losses``; every value None for the reference itself."""
    if reference:
        return dict.fromkeys(("pairs", "mean", "ci", "wins", "losses"))
    vs = stats[metric]["versus"][label]
    d = vs["difference"]
    return {
        "pairs": len(vs["operators"]),
        "mean": None if d is None else scale * d["mean"],
        "ci": None if d is None else [scale * d["ci_low"], scale * d["ci_high"]],
        "wins": vs["wins"],
        "losses": vs["losses"],
    }


def _outcomes(summary: dict[str, Any], label: str) -> dict[str, Any]:
    """The variant's outcome counts, its completion's Wilson interval, the operators it
    completed and, but for the reference, the exact McNemar test of its completions against
    the reference's."""
    table = summary["outcome_statistics"]
    own = table["per_controller"][label]
    out = {
        "runs": own["runs"],
        "completed": own["completed"],
        "completed_of": f"{own['completed']} / {own['runs']}",
        "completion_ci": [own["completion"]["ci_low"], own["completion"]["ci_high"]],
        "ball_dropped": own["ball_dropped"],
        "dropped_by_cause": own["dropped_by_cause"],
        "ball_damaged": own["ball_damaged"],
        "diverged": own["diverged"],
    }
    vs = table["versus"].get(label)
    out["versus_reference"] = (
        None
        if vs is None
        else {
            "only_reference_completed": vs["only_a"],
            "only_this_completed": vs["only_b"],
            "mcnemar_p": vs["p_value"],
        }
    )
    out["mcnemar_p"] = None if vs is None else vs["p_value"]
    by_operator = table["by_operator"]
    out["completed_operators"] = [o for o, by in by_operator.items() if by[label] == "completed"]
    return out


def rows(name: str, summary: dict[str, Any]) -> list[dict[str, Any]]:
    """The results rows of one comparison, one per variant."""
    stats, ref, out = summary["statistics"], next(iter(summary["variants"])), []
    for label in summary["variants"]:
        row: dict[str, Any] = {"key": f"{name}: {label}", "scenario": name, "controller": label}
        row |= _outcomes(summary, label)
        row["mean_abs_d_um"] = _mean(stats, DISTANCE, label, 1e6)
        row |= {field: _mean(stats, m, label, s) for m, field, _h, s in COLUMNS}
        row["reference"] = label == ref
        row["difference_um"] = _paired(stats, DISTANCE, label, 1e6, label == ref)
        row["feedback_torque_difference_nm"] = _paired(stats, FEEDBACK, label, 1.0, label == ref)
        out.append(row)
    return out


def source(name: str, folder: Path, summary: dict[str, Any]) -> dict[str, Any]:
    """What a comparison ran: its id and folder, the scenario and its ball and payload values
    (the command's ``--set`` applied), the variants, the operators and the software."""
    base = summary["base_scenario"]
    return {
        "label": name,
        "dir": str(folder),
        "run_id": summary["run_id"],
        "scenario": base["name"],
        "payload_kg": base["follower"]["plant"].get("payload_kg"),
        "ball": base["ball"],
        "variants": list(summary["variants"]),
        "operators": summary["operators"],
        "software": summary.get("software"),
    }


def _fmt(value: Any, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def markdown(table: list[dict[str, Any]]) -> list[str]:
    """The printed table (docs/baselines.md renders its own from the results file)."""
    head = ["scenario", "controller", "completed", "95% CI", "McNemar p"]
    head += ["mean abs d [um]", "ref. - this [um] (95% CI)", "pairs"]
    head += [h for _m, _f, h, _s in COLUMNS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in table:
        d = r["difference_um"]
        diff = "(reference)" if r["reference"] else _fmt(d["mean"], "+.2f")
        if d["ci"] is not None:
            diff += f" [{d['ci'][0]:+.2f}, {d['ci'][1]:+.2f}]"
        cells = [
            r["scenario"],
            f"`{r['controller']}`",
            r["completed_of"],
            f"{r['completion_ci'][0]:.2f}-{r['completion_ci'][1]:.2f}",
            _fmt(r["mcnemar_p"], ".3g"),
            _fmt(r["mean_abs_d_um"], ".3g"),
            diff,
            _fmt(d["pairs"], "d"),
            *(_fmt(r[f], ".3g") for _m, f, _h, _s in COLUMNS),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main(argv: list[str]) -> None:
    """Print the table of every ``LABEL=DIR`` and write the results file (``--out``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="the results file (JSON) to write")
    parser.add_argument("runs", nargs="+", metavar="LABEL=DIR")
    args = parser.parse_args(argv)
    if any("=" not in a for a in args.runs):
        sys.exit(__doc__.split("\n\n")[1])
    sources, table = [], []
    for arg in args.runs:
        name, _, folder = arg.partition("=")
        summary = json.loads((Path(folder) / "summary.json").read_text())
        sources.append(source(name, Path(folder), summary))
        table += rows(name, summary)
    if args.out:
        command = shlex.join(["python", "scripts/baselines_table.py", *argv])
        data = {"source": {"command": command, "runs": sources}, "rows": table}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(data, indent=1) + "\n")
    print("\n".join(markdown(table)))


if __name__ == "__main__":
    main(sys.argv[1:])
