"""``bimanual compare`` on MuJoCo: every run on the engine, the analytic files and columns."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from pathlib import Path

import pytest

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.experiments.comparison import RunSummary, human_operator
from bimanual.scenario.loading import load_scenario

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"
ENGINE = ROOT / "configs" / "engine" / "mujoco.toml"
SHORT = ["--set", "time.duration_s=0.5", "--set", "operator.duration_s=0.5"]


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_compare_on_both_plants_runs_each_and_ranks_them(
    tmp_path: Path, cli: Callable[..., object], engine: MujocoTable
) -> None:
    out = tmp_path / "both"
    args = ["compare", "--backend", "both", "--engine", str(ENGINE), "--scenario", str(PAPER)]
    args += ["--variant", "fuzzy-pd-ff", "--variant", "pd-ff", "--humans", "2"]
    args += ["--no-scenario-operator", "--processes", "2", "--rank-metric", "mean_abs_m"]
    done = cli(*args, *SHORT, "--out", str(out))
    assert done.returncode == 0, done.stderr  # type: ignore[attr-defined]
    analytic, mujoco = _rows(out / "analytic" / "runs.csv"), _rows(out / "mujoco" / "runs.csv")
    assert list(analytic[0]) == list(mujoco[0])  # the same columns on either plant
    assert len(analytic) == len(mujoco) == 4  # 2 controllers x 2 operators
    summaries = {
        p: json.loads((out / p / "summary.json").read_text()) for p in ("analytic", "mujoco")
    }
    assert summaries["analytic"]["backend"] == "analytic" and "engine" not in summaries["analytic"]
    assert summaries["mujoco"]["backend"] == "mujoco"
    assert summaries["mujoco"]["engine"] == engine.model_dump(mode="json")
    # the MuJoCo row is the engine's run of that controller on that operator, as a direct run
    base = load_scenario(PAPER).with_overrides({"time.duration_s": 0.5, "operator.duration_s": 0.5})
    scenario = base.with_controller("pd-ff")
    direct = RunSummary.of(
        "human-2", "pd-ff", simulate_engine(scenario, engine, human_operator(scenario, 2))
    )
    (row,) = [r for r in mujoco if (r["operator"], r["variant"]) == ("human-2", "pd-ff")]
    assert float(row["mean_abs_m"]) == direct.mean_abs_m
    (other,) = [r for r in analytic if (r["operator"], r["variant"]) == ("human-2", "pd-ff")]
    assert float(other["mean_abs_m"]) != direct.mean_abs_m  # and not the analytic model's
    top = json.loads((out / "summary.json").read_text())
    assert top["backend"] == "both"
    assert top["carry_over"]["metric"] == "mean_abs_m"
    assert set(top["carry_over"]["ranking"]) == {"fuzzy-pd-ff", "pd-ff"}
    assert "## What carries over" in (out / "report.md").read_text()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--backend", "bullet"], "argument --backend: invalid choice: 'bullet'"),
        (["--engine", str(ENGINE)], "--engine: the MuJoCo backend's option"),
        (["--backend", "both", "--rank-metric", "nope"], "--rank-metric 'nope': not a compared"),
        (["--rank-metric", "mean_abs_m"], "--rank-metric: ranks the two plants"),
    ],
)
def test_bad_backend_input_is_one_line_and_exit_2(
    tmp_path: Path, cli: Callable[..., object], extra: list[str], message: str
) -> None:
    args = ["compare", "--variant", "pd-ff", "--variant", "fuzzy-pd-ff", *extra]
    done = cli(*args, "--out", str(tmp_path / "x"))
    assert done.returncode == 2  # type: ignore[attr-defined]
    err = done.stderr.strip()  # type: ignore[attr-defined]
    assert len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "x").exists()
