"""``tune --backend mujoco`` and ``sweep --backend mujoco``: every run on the engine, the
results in the analytic backend's files and columns (0.3 s runs, one in-process worker)."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.experiments import sweep as sw
from bimanual.experiments.comparison import human_operator
from bimanual.scenario.loading import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["--set", "time.duration_s=0.3", "--set", "operator.duration_s=0.3"]
SPEC = f"""
name = "mujoco smoke"
scenario = "{ROOT / "configs" / "paper.toml"}"
seed = 3
mode = "grid"
operators = ["human-1"]
[set]
"controller.name" = "pd-ff"
"time.duration_s" = 0.3
"operator.duration_s" = 0.3
[[param]]
key = "controller.kp0_nm_per_rad"
scale = true
values = [2.0]
"""
KEY = "all.mean_abs_distance_error_m"


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """A local cluster of one worker thread in this process (its kernels already loaded)."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp",
        dashboard_address=":0",
    ) as cluster:  # fmt: skip
        yield cluster.scheduler_address


def test_a_sweep_on_mujoco_writes_the_analytic_sweeps_files_and_columns(
    tmp_path: Path, cli: Callable[..., object], scheduler: str, engine: MujocoTable
) -> None:
    spec, out = tmp_path / "sweep.toml", tmp_path / "sweep"
    spec.write_text(SPEC)
    argv = ["sweep", str(spec), "--backend", "mujoco", "--scheduler", scheduler]
    done = cli(*argv, "--out", str(out))
    assert done.returncode == 0, done.stderr  # type: ignore[attr-defined]
    assert "mujoco: 1 runs" in done.stdout  # type: ignore[attr-defined]
    work = sw.load_sweep(spec)  # the analytic sweep of the file: its dataset's columns
    engined = sw.read_dataset(out / "runs")
    assert set(engined.schema) == set(sw.schema(work))
    assert sorted(p.name for p in out.iterdir()) == [".bimanual-run.json", "runs", "sweep.json"]
    assert json.loads((out / "sweep.json").read_text())["backend"] == "mujoco"
    (row,) = engined.to_pylist()
    assert row["outcome"] == "completed"
    # the row is the engine's run of the point's scenario (Kp0 x 2)
    base = load_scenario(ROOT / "configs" / "paper.toml")
    kp0 = [2.0 * k for k in base.config.controller.kp0_nm_per_rad]  # type: ignore[attr-defined]
    point = base.with_overrides(
        {"controller.name": "pd-ff", "time.duration_s": 0.3, "operator.duration_s": 0.3,
         "controller.kp0_nm_per_rad": kp0, "seed": row["seed"]}
    )  # fmt: skip
    run = simulate_engine(point, engine, human_operator(point, 1))
    assert row[KEY] == run.flat_metrics()[KEY]


def test_a_tuning_on_mujoco_runs_its_held_out_operators_on_the_engine(
    tmp_path: Path, cli: Callable[..., object], scheduler: str, engine: MujocoTable
) -> None:
    out = tmp_path / "tune"
    argv = ["tune", "--backend", "mujoco", "--controller", "pd-ff", "--space", "pd-ff"]
    # whole-run metrics: a 0.3 s run has no steady window
    argv += ["--objective", KEY, "--effort-metric", "all.torque_rate_rms_nm_per_s"]
    argv += ["--trials", "2", "--scenario", str(ROOT / "configs" / "paper.toml"), *SHORT]
    argv += ["--train-operators", "human-1000", "--test-operators", "human-2"]
    done = cli(*argv, "--scheduler", scheduler, "--out", str(out))
    assert done.returncode == 0, done.stderr  # type: ignore[attr-defined]
    summary = json.loads((out / "tune.json").read_text())
    assert summary["backend"] == "mujoco"
    assert summary["engine"] == engine.model_dump(mode="json")
    assert (out / "trials.csv").is_file() and (out / "best.toml").is_file()
    best = load_scenario(out / "best.toml")
    (row,) = summary["best"][0]["held_out"]
    run = simulate_engine(best, engine, human_operator(best, 2))
    assert (row["outcome"], row[KEY]) == (run.outcome, run.flat_metrics()[KEY])
