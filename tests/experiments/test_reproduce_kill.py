"""A SIGKILL of ``bimanual reproduce`` mid-run: no worker outlives it (``die_with_parent``), the
folder holds nothing that reads as complete, and a rerun with ``--overwrite`` completes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from bimanual.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"


def _children(pid: int) -> set[int]:
    """The live (not zombie) processes whose parent is ``pid`` (Linux /proc)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if int(ppid) == pid and state != "Z":
            found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie has ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_a_sigkilled_reproduce_leaves_no_worker_and_no_false_complete_run(
    tmp_path: Path,
) -> None:
    out = tmp_path / "repro"
    out.mkdir()
    # an earlier reproduction: --overwrite clears it before any work
    (out / "summary.json").write_text(json.dumps({"run_id": "earlier"}))
    (out / "report.html").write_text("<html>earlier</html>")
    args = ["reproduce", "--quick", "--no-realistic", "--scenario", str(PAPER),
            "--processes", "2", "--out", str(out), "--overwrite"]  # fmt: skip
    argv = [sys.executable, "-m", "bimanual.cli", *args]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    workers: set[int] = set()
    deadline = time.monotonic() + 300
    while len(workers) < 2:  # the pool's workers are running (after the --out check)
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no worker started"
        workers |= _children(proc.pid)
        time.sleep(0.02)
    time.sleep(1.0)  # mid-run: the workers compile and simulate
    workers |= _children(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    end = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < end:
        time.sleep(0.05)
    survivors = [w for w in workers if _alive(w)]
    for w in survivors:  # do not leave them running whatever the outcome
        os.kill(w, signal.SIGKILL)
    assert not survivors, f"workers outlived the SIGKILL: {survivors}"
    names = {p.name for p in out.iterdir()}
    # nothing that reads as a complete reproduction: no summary, no report (the earlier
    # one was cleared first, the new one comes last); partial data only, or hidden files
    assert not names & {"summary.json", "report.html", "report.md"}, names
    for sub in out.glob("*/summary.json"):  # a sub-run's summary names its whole files
        assert json.loads(sub.read_text())["run_id"]
    assert main(args) == 0  # the rerun, with --overwrite, completes
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run_id"] != "earlier" and (out / "report.html").stat().st_size > 10_000
