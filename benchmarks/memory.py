"""Peak resident memory of ``bimanual simulate``: a 60 s run with its full recording.

Run ``.venv/bin/python benchmarks/memory.py``. Each case is the real command in a fresh
process (``bimanual.cli.main``, what the ``bimanual`` script runs), on the paper scenario
(``configs/paper.toml``, its length and the operator's set to the case's duration), writing
its run directory (every tick in ``timeseries.parquet``, ``--record-every 1``). The figure is
the process's peak resident set, ``VmHWM`` of ``/proc/self/status`` read when the command
has returned (an ``atexit`` hook of the child): the whole process, Python, numpy, numba and
its LLVM, pyarrow, the loaded kernels and the data, shared-library pages included.

Cases, ``REPEATS`` interleaved rounds each, medians reported:

- ``startup``: ``bimanual simulate --help``, the command line's imports alone;
- ``short``: a 0.01 s run, the imports and the kernels loaded from numba's cache (warm);
- ``full``: a ``DURATION_S`` run, the figure issue 36 bounds (``TARGET_MB``).

The run's kernels are compiled (or loaded) by a first, untimed 0.01 s run, so every
measured case loads them warm. Writes ``benchmarks/results/memory.json``.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "memory.json"
SCENARIO = ROOT / "configs" / "paper.toml"
DURATION_S = 60.0
REPEATS = 3  # interleaved rounds of every case
TARGET_MB = 250.0  # issue 36: a 60 s run with its full recording

#: The child: the command line, then its own peak resident set on stdout's last line.
_CHILD = r"""
import atexit, json, sys

def _peak():
    with open("/proc/self/status") as f:
        kb = {l.split(":")[0]: int(l.split()[1]) for l in f if l.startswith(("VmHWM", "VmRSS"))}
    print(json.dumps({"peak_rss_mb": kb["VmHWM"] / 1024, "rss_at_exit_mb": kb["VmRSS"] / 1024}))

atexit.register(_peak)
from bimanual.cli import main
sys.exit(main(sys.argv[1:]))
"""


def simulate_args(duration_s: float, out: Path) -> list[str]:
    """``bimanual simulate`` of the paper scenario for ``duration_s``, into ``out``."""
    return [
        "simulate", "--scenario", str(SCENARIO), "--set", f"time.duration_s={duration_s}",
        "--set", f"operator.duration_s={duration_s}", "--out", str(out), "--overwrite",
    ]  # fmt: skip


def measure(args: list[str]) -> dict[str, Any]:
    """Run ``bimanual ARGS`` in a fresh process; its peak (and final) resident set [MB]."""
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, *args], cwd=ROOT, capture_output=True, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    if done.returncode != 0:
        raise SystemExit(f"bimanual {' '.join(args)} failed:\n{done.stderr}")
    result: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    """Warm the kernels, run the rounds, print the medians, write the JSON."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cases = {
            "startup": ["simulate", "--help"],
            "short": simulate_args(0.01, out),
            "full": simulate_args(DURATION_S, out),
        }
        measure(cases["short"])  # compile or load the kernels once, untimed
        rounds: dict[str, list[dict[str, Any]]] = {name: [] for name in cases}
        for _ in range(REPEATS):
            for name, args in cases.items():
                rounds[name].append(measure(args))
    medians = {
        name: statistics.median(r["peak_rss_mb"] for r in runs) for name, runs in rounds.items()
    }
    for name, runs in rounds.items():
        peaks = ", ".join(f"{r['peak_rss_mb']:.1f}" for r in runs)
        print(f"{name:8s} peak RSS median {medians[name]:6.1f} MB  ({peaks})")
    met = medians["full"] <= TARGET_MB
    print(
        f"{DURATION_S:.0f} s run, full recording: {medians['full']:.1f} MB "
        f"(target {TARGET_MB:.0f} MB: {'met' if met else 'NOT met'})"
    )
    OUT.parent.mkdir(parents=True, exist_ok=True)
    result = {
        "command": "bimanual " + " ".join(simulate_args(DURATION_S, Path("OUT"))),
        "scenario": str(SCENARIO.relative_to(ROOT)),
        "duration_s": DURATION_S,
        "repeats": REPEATS,
        "target_mb": TARGET_MB,
        "target_met": met,
        "median_peak_rss_mb": medians,
        "rounds": rounds,
        "machine": {"python": platform.python_version(), "load_avg": os.getloadavg()},
    }
    OUT.write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
