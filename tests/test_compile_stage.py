"""The first run's compile stage: shown when kernels are written to the cache, silent when not."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from bimanual.compile_stage import CompileWatch, cached_kernels


def test_a_warm_run_prints_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "tick.run_ticks-1.py311.nbi").write_bytes(b"")  # cached before
    with CompileWatch(tmp_path, poll_s=0.01) as watch:
        time.sleep(0.05)
    assert watch.compiled == 0
    assert capsys.readouterr().err == ""


def test_kernels_written_during_the_run_are_counted_and_shown(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with CompileWatch(tmp_path / "cache", poll_s=0.01) as watch:  # the folder appears later
        folder = tmp_path / "cache" / "robot"
        folder.mkdir(parents=True)
        for name in ("dynamics.rnea-10", "dynamics.gravity-20", "kinematics.fk-5"):
            (folder / f"{name}.py311.nbi").write_bytes(b"")
            (folder / f"{name}.py311.1.nbc").write_bytes(b"")  # data files are not counted
            time.sleep(0.05)
    assert watch.compiled == 3
    err = capsys.readouterr().err
    assert "compiling kernels (first run only)" in err
    assert "compiled 3 kernels" in err


def test_no_cache_folder_is_no_kernels(tmp_path: Path) -> None:
    assert cached_kernels(tmp_path / "absent") == set()
    assert cached_kernels(None) == set()
