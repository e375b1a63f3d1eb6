"""Extract the values the docs quote from a run's ``summary.json`` into a small results file.

::

    python scripts/extract_results.py RUN_DIR docs/results/NAME.json \\
        --command "bimanual compare ... --out RUN_DIR" --key statistics --key outcomes

The results file keeps the run's id, the command that produced the run, the commit it ran on
(``--commit``; by default this checkout's, and whether its tracked files had changes) and the
software versions of the summary, beside the chosen top-level keys of the summary (``--key``,
repeatable, dotted for a nested one such as ``realistic.outcomes``; default: all of them).
``scripts/render_docs.py`` then renders the docs' numbers from it.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _git(*args: str) -> str:
    done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True)
    return done.stdout.strip()


def provenance(summary: dict[str, Any], command: str, commit: str | None) -> dict[str, Any]:
    """Where the values come from: the run's id, its command, the commit it ran on (by
    default this checkout's, with whether its tracked files had changes) and its software."""
    parameters = summary.get("parameters") or {}
    return {
        "run_id": summary.get("run_id"),
        "command": command,
        "commit": _git("rev-parse", commit or "HEAD"),
        "tree_changed": None if commit else bool(_git("status", "--porcelain", "-uno")),
        "versions": summary.get("versions") or parameters.get("software"),
    }


def extract(run_dir: Path, command: str, keys: list[str], commit: str | None) -> dict[str, Any]:
    """The results file's content for the run in ``run_dir``."""
    summary = json.loads((run_dir / "summary.json").read_text())
    chosen: dict[str, Any] = {} if keys else dict(summary)
    for key in keys:
        _copy(summary, chosen, key, run_dir / "summary.json")
    return {"source": provenance(summary, command, commit), **chosen}


def _copy(summary: dict[str, Any], into: dict[str, Any], key: str, where: Path) -> None:
    """Copy ``summary``'s value at the dotted ``key`` (``realistic.outcomes``) into ``into``,
    under the same nesting."""
    *parents, last = key.split(".")
    source, target = summary, into
    for part in parents:
        if not isinstance(source.get(part), dict):
            raise SystemExit(f"{where}: no key {key}")
        source, target = source[part], target.setdefault(part, {})
    if last not in source:
        raise SystemExit(f"{where}: no key {key}")
    target[last] = source[last]


def main(argv: list[str] | None = None) -> int:
    """Write the results file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("out", type=Path)
    parser.add_argument("--command", required=True, help="the command that wrote RUN_DIR")
    parser.add_argument(
        "--key",
        action="append",
        default=[],
        help="a summary key, dotted for a nested one (realistic.outcomes)",
    )
    parser.add_argument("--commit", help="the commit the run ran on (default: HEAD)")
    args = parser.parse_args(argv)
    data = extract(args.run_dir, args.command, args.key, args.commit)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
