"""``bimanual simulate``: a run directory, and a one-line error with exit 2 on bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from bimanual.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"


def test_simulate_writes_a_run_directory(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    short = tmp_path / "short.toml"
    short.write_text(PAPER.read_text().replace("duration_s = 20.0", "duration_s = 0.5"))
    code = main(
        ["simulate", "--scenario", str(short), "--controller", "pd-ff",
         "--operator", "human:seed=3,duration_s=0.5", "--out", str(tmp_path / "run")]
    )  # fmt: skip
    assert code == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["outcome"] == "completed" and summary["controller"] == "pd-ff"
    table = pq.read_table(tmp_path / "run" / "timeseries.parquet")
    assert table.num_rows == 501 and "q_f_6" in table.column_names
    assert "pd-ff: completed" in capsys.readouterr().out


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, cli: Any) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(PAPER.read_text().replace("radius_m = 0.065", "radius_m = 0.05"))
    for args in (
        ["--scenario", str(bad)],
        ["--scenario", str(tmp_path / "missing.toml")],
        ["--scenario", str(PAPER), "--operator", "wobble:amp=1"],
        ["--scenario", str(PAPER), "--controller", "lqr"],
    ):
        proc = cli("simulate", *args, "--out", str(tmp_path))
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1, proc.stderr
        assert proc.stderr.startswith("bimanual simulate: error: ")


def test_in_a_process_of_its_own_bad_input_is_one_line_and_exit_2(tmp_path: Path) -> None:
    """The module's entry point passes main's status to the process (the others run main)."""
    proc = subprocess.run(
        [sys.executable, "-m", "bimanual.cli", "simulate", "--scenario", str(PAPER),
         "--controller", "lqr", "--out", str(tmp_path)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith("bimanual simulate: error: ")


def test_set_overrides_a_scenario_value(tmp_path: Path) -> None:
    short = tmp_path / "short.toml"
    short.write_text(PAPER.read_text().replace("duration_s = 20.0", "duration_s = 0.2"))
    out = tmp_path / "run"
    args = ["simulate", "--scenario", str(short), "--out", str(out)]
    assert main([*args, "--set", "follower.plant.payload_kg=0.2", "--set", 'leader.ik="clik"']) == 0
    scenario = json.loads((out / "summary.json").read_text())["scenario"]
    assert scenario["follower"]["plant"]["payload_kg"] == 0.2
    assert scenario["leader"]["ik"] == "clik"
    assert main([*args, "--set", "ball.radius_m"]) == 2
    assert main([*args, "--set", "ball.radius_m=oops"]) == 2
