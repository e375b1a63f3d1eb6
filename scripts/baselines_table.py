"""The README's baseline table from ``bimanual compare`` runs' ``summary.json`` files.

usage: python scripts/baselines_table.py LABEL=DIR [LABEL=DIR ...]

Each DIR is the ``--out`` of one ``bimanual compare`` with the baselines as variants (the
README gives the commands). One Markdown table: per scenario and controller, the completed
runs, the steady window's mean distance error |d| (mean over the completed runs), its paired
difference from the reference variant (mean and 95% interval, over the operators both
completed), the squeeze-force error (RMS) and the effort: the RMS torque and torque rate,
each beside its feedback part alone (the command less its structure's feed-forward: gravity
and the model terms, which dominate the total, left out).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

DISTANCE = "steady_mean_abs_distance_error_m"
COLUMNS = (
    ("steady_rms_force_error_n", "force err. [mN]", 1e3),
    ("steady_torque_rms_nm", "torque [N m]", 1.0),
    ("steady_feedback_torque_rms_nm", "feedback torque [N m]", 1.0),
    ("steady_torque_rate_rms_nm_per_s", "torque rate [N m/s]", 1.0),
    ("steady_feedback_torque_rate_rms_nm_per_s", "feedback rate [N m/s]", 1.0),
)


def _mean(stats: dict[str, Any], metric: str, label: str, scale: float) -> str:
    pv = stats[metric]["per_variant"][label]
    return f"{scale * pv['mean']:.3g}" if pv["n"] else "-"


def _difference(stats: dict[str, Any], label: str) -> str:
    vs = stats[DISTANCE]["versus"].get(label)
    if vs is None:
        return "(reference)"
    d = vs["difference"]
    if d is None:
        return "-"
    return f"{1e6 * d['mean']:+.2f} [{1e6 * d['ci_low']:+.2f}, {1e6 * d['ci_high']:+.2f}]"


def rows(name: str, summary: dict[str, Any]) -> list[str]:
    """The table's rows of one comparison."""
    stats, out = summary["statistics"], []
    for label in summary["variants"]:
        counts = summary["outcomes"][label]
        done = counts.get("completed", 0)
        total = sum(counts.values())
        cells = [
            name,
            f"`{label}`",
            f"{done} / {total}",
            _mean(stats, DISTANCE, label, 1e6),
            _difference(stats, label),
            *(_mean(stats, m, label, s) for m, _h, s in COLUMNS),
        ]
        out.append("| " + " | ".join(cells) + " |")
    return out


def main(argv: list[str]) -> None:
    """Print the table of every ``LABEL=DIR``."""
    if not argv or any("=" not in a for a in argv):
        sys.exit(__doc__.split("\n\n")[1])
    head = ["scenario", "controller", "completed", "mean abs d [um]", "ref. - this [um] (95% CI)"]
    head += [h for _m, h, _s in COLUMNS]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for arg in argv:
        name, _, folder = arg.partition("=")
        summary = json.loads((Path(folder) / "summary.json").read_text())
        print("\n".join(rows(name, summary)))


if __name__ == "__main__":
    main(sys.argv[1:])
