"""``bimanual fuzzy surface`` and ``bimanual fuzzy eval``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bimanual.cli import main
from bimanual.fuzzy import read_fis, shipped_fis
from bimanual.fuzzy.surface import control_surface


@pytest.mark.parametrize("name", ["paper_dkp", "paper_dkd"])
def test_surface_png(tmp_path: Path, name: str) -> None:
    out = tmp_path / f"{name}.png"
    assert main(["fuzzy", "surface", name, "--out", str(out), "--points", "11"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_surface_grid_is_the_evaluation() -> None:
    system = read_fis(shipped_fis("paper_dkd"))
    X0, X1, Y = control_surface(system, n=7)
    assert Y[2, 5] == system.evaluate([[X0[2, 5], X1[2, 5]]])[0, 0]
    assert X0[0, 0] == 0.0 and X1[-1, -1] == 1.0


def test_eval_prints_outputs(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fuzzy", "eval", "paper_dkp", "0.2,0.5", "--defuzz", "centre-of-sets"]) == 0
    printed = float(capsys.readouterr().out.split("->")[1])
    system = read_fis(shipped_fis("paper_dkp")).with_defuzz("centre-of-sets")
    assert printed == pytest.approx(system.evaluate(np.array([[0.2, 0.5]]))[0, 0], rel=1e-9)


@pytest.mark.parametrize(
    "argv",
    [
        ["fuzzy", "eval", "paper_dkp", "0.2,x"],
        ["fuzzy", "surface", "nope.fis"],
        ["fuzzy", "eval", "paper_dkp", "0.1"],
    ],
)
def test_bad_input_exits_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error:" in err
