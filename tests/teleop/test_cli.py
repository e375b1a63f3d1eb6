"""``bimanual teleop`` refuses bad input with a one-line error and exit status 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from bimanual.cli import main


def test_missing_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["teleop", "--scenario", str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "scenario file not found" in err


def test_bad_safety_limit(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text("")
    assert main(["teleop", "--scenario", str(scenario), "--timeout-ms", "-5"]) == 2
    assert "argument --timeout-ms: must be a finite number > 0" in capsys.readouterr().err
