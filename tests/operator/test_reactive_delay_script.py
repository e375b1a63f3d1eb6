"""``scripts/reactive_delay.py``, the experiment of docs/operators.md, on a tiny case (the
documented run takes minutes and is not run by the doc tests)."""

from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "reactive_delay.py"


def test_the_delay_experiment_runs_every_mode_at_every_delay(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    argv = ["--out", str(tmp_path), "--humans", "1", "--delays-ms", "0,60", "--seconds", "0.3"]
    monkeypatch.setattr(sys, "argv", [str(SCRIPT), *argv, "--controllers", "fuzzy-pd-ff"])
    runpy.run_path(str(SCRIPT), run_name="__main__")
    rows = json.loads((tmp_path / "runs.json").read_text())
    cases = {(r["delay_ms"], r["mode"]) for r in rows}
    assert cases == {(d, m) for d in (0, 60) for m in ("off", "plain", "passivity")}
    assert all(r["outcome"] == "completed" for r in rows)
    off = [r for r in rows if r["mode"] == "off"]
    assert all(r["handle_force_rms_n"] == 0.0 == r["plan_deviation_rms_m"] for r in off)
    plain = [r for r in rows if r["mode"] == "plain"]
    assert all(r["handle_force_rms_n"] > 1.0 for r in plain)  # the squeeze, ~3 N, is felt
    assert "smallest delay at which plain force feedback" in (tmp_path / "report.md").read_text()
