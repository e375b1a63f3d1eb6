"""``bimanual duel --backend mujoco``: trials and held-out runs on the engine."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.experiments.comparison import human_operator
from bimanual.scenario.loading import load_scenario

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"


def test_a_short_duel_on_mujoco_tunes_and_judges_on_the_engine(
    tmp_path: Path, cli: Callable[..., object], engine: MujocoTable
) -> None:
    out = tmp_path / "duel"
    argv = ["duel", "--backend", "mujoco", "--controller", "pd-ff", "--controller", "fuzzy-pd-ff"]
    argv += ["--space-dir", str(ROOT / "configs" / "tuning"), "--trials", "2"]
    argv += ["--scenario", str(PAPER), "--set", "time.duration_s=1.5"]
    argv += ["--set", "operator.duration_s=1.5", "--train-operators", "human-1000"]
    argv += ["--test-operators", "human-1..2", "--workers", "1", "--out", str(out)]
    done = cli(*argv)
    assert done.returncode == 0, done.stderr  # type: ignore[attr-defined]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"] == "mujoco"
    assert summary["engine"] == engine.model_dump(mode="json")
    assert "plant: mujoco" in (out / "report.md").read_text()
    # a held-out run of a tuned controller is the engine's run of its best scenario
    tuned = [c for c, b in summary["best"].items() if b is not None]
    assert tuned, summary["best"]
    best = load_scenario(out / f"best-{tuned[0]}.toml")
    (row,) = [r for r in summary["held_out"][tuned[0]] if r["operator"] == "human-2"]
    run = simulate_engine(best, engine, human_operator(best, 2))
    assert (row["outcome"], row["duration_s"]) == (run.outcome, run.duration_s)
    key = "all.mean_abs_distance_error_m"
    assert row[key] == run.flat_metrics()[key]


def test_duel_refuses_an_unknown_backend_and_engine_without_mujoco_in_one_line(
    tmp_path: Path, cli: Callable[..., object]
) -> None:
    base = ["duel", "--controller", "pd-ff", "--controller", "fuzzy-pd-ff"]
    for extra, message in (
        (["--backend", "bullet"], "argument --backend: invalid choice: 'bullet'"),
        (["--engine", "x.toml"], "--engine: the MuJoCo backend's option"),
    ):
        done = cli(*base, *extra, "--out", str(tmp_path / "d"))
        err = done.stderr.strip()  # type: ignore[attr-defined]
        assert done.returncode == 2 and len(err.splitlines()) == 1 and message in err, err  # type: ignore[attr-defined]
        assert not (tmp_path / "d").exists()
