"""A streamed run (``bimanual simulate``): the recording on disk as the run in memory, its
metrics accumulated chunk by chunk equal to ``run_metrics`` on the whole recording, a
decimated recording with the same summary, and flat memory estimates."""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from bimanual.errors import InputError
from bimanual.metrics.offline import run_metrics
from bimanual.metrics.running import RunningMetrics
from bimanual.operator import parse_operator_spec
from bimanual.rundir import RunDir
from bimanual.scenario.loading import Scenario
from bimanual.sim import run as run_module
from bimanual.sim.run import TargetStream, check_run_size, operator_targets, simulate
from bimanual.sim.stream import read_results, simulate_streamed
from bimanual.tick.step import N_COLUMNS, signal_slices

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"


def _read(path: Path) -> np.ndarray:
    table = pq.read_table(path / "timeseries.parquet")
    return np.column_stack([c.to_numpy() for c in table.columns])


def _assert_same_metrics(a: dict[str, float], b: dict[str, float]) -> None:
    assert list(a) == list(b)
    for name in a:
        if math.isnan(a[name]):
            assert math.isnan(b[name]), name
        else:
            assert b[name] == pytest.approx(a[name], rel=1e-9, abs=1e-300), name


def test_target_stream_gives_the_targets_of_the_whole_run(paper: Scenario) -> None:
    source = parse_operator_spec("human:seed=5,duration_s=3")
    scenario = paper.with_overrides({"time.duration_s": 3.0})
    whole, clipped = operator_targets(scenario, source, scenario.n_ticks)
    stream = TargetStream(scenario, source)
    parts = [stream.rows(700)] + [stream.rows(m)[1:] for m in (1000, 1299, 1)]
    np.testing.assert_array_equal(np.vstack(parts), whole)  # noise drawn in the same order
    assert stream.n_clipped == clipped


@pytest.mark.parametrize("chunk_rows", [1, 137, 5000])
def test_running_metrics_equal_run_metrics(short: Scenario, chunk_rows: int) -> None:
    data = simulate(short).data
    period = 4.0
    running = RunningMetrics(short.dt, period)
    for start in range(0, len(data), chunk_rows):
        running.add(data[start : start + chunk_rows])
    _assert_same_metrics(run_metrics(data, short.dt, period_s=period), running.flat())


def test_running_metrics_keep_the_nan_rules(short: Scenario) -> None:
    data = simulate(short).data.copy()
    sl = signal_slices()
    data[1500:, sl["distance_error"]] = np.nan  # a steady window with a non-finite error
    data[1700, sl["tau"].start + 2] = np.inf  # one joint's torque, once
    running = RunningMetrics(short.dt, 4.0)
    for start in range(0, len(data), 333):
        running.add(data[start : start + 333])
    expected = run_metrics(data, short.dt, period_s=4.0)
    _assert_same_metrics(expected, running.flat())
    assert math.isnan(expected["steady.distance_error_drift_m"])
    assert math.isnan(expected["all.joint2_torque_rms_nm"])
    assert not math.isnan(expected["startup.mean_distance_error_m"])
    with pytest.raises(ValueError):
        running.add(np.zeros((2, N_COLUMNS - 1)))


def test_a_streamed_run_is_the_run_in_memory(
    short: Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(run_module, "CHUNK_S", 0.3)  # 7 chunks, the last one short
    in_memory = simulate(short)
    run = simulate_streamed(short, RunDir.open(tmp_path / "a"))
    np.testing.assert_array_equal(_read(tmp_path / "a"), in_memory.data)
    ours, theirs = run.summary(), in_memory.summary()
    assert ours["outcome"] == theirs["outcome"] == "completed"
    assert ours["ticks"] == theirs["ticks"] == 2000 and ours["recorded_rows"] == 2001
    for group in ("distance_error", "joint_error", "compression", "contact_force", "torque"):
        assert list(ours[group]) == list(theirs[group])
        for name, value in theirs[group].items():
            np.testing.assert_allclose(ours[group][name], value, rtol=1e-12, err_msg=name)
    flat = {k: math.nan if v is None else v for k, v in theirs["metrics"].items()}
    mine = {k: math.nan if v is None else v for k, v in ours["metrics"].items()}
    _assert_same_metrics(flat, mine)


def test_a_decimated_recording_keeps_the_summary(short: Scenario, tmp_path: Path) -> None:
    full_dir = RunDir.open(tmp_path / "full")
    full = simulate_streamed(short, full_dir).save_summary(full_dir)
    run = simulate_streamed(short, RunDir.open(tmp_path / "dec"), record_every=7)
    decimated = run.summary()
    rows = _read(tmp_path / "dec")
    ticks = np.rint(rows[:, 0] / short.dt).astype(int)
    # every 7th tick from 0, and the last (2000 is not a multiple of 7)
    np.testing.assert_array_equal(ticks, [*range(0, 2000, 7), 2000])
    np.testing.assert_array_equal(rows, _read(tmp_path / "full")[ticks])
    assert decimated["record_every"] == 7 and decimated["recorded_rows"] == len(ticks)
    for key in ("metrics", "distance_error", "joint_error", "torque", "ticks", "duration_s"):
        assert decimated[key] == full[key], key  # computed on every tick, whatever is written


def test_an_interrupted_streamed_run_keeps_its_ticks(short: Scenario, tmp_path: Path) -> None:
    polls = iter(range(100))
    run = simulate_streamed(
        short, RunDir.open(tmp_path), stop=lambda: next(polls) == 1, record_every=3
    )
    assert run.outcome == "interrupted" and run.ticks == 1000
    rows = _read(tmp_path)
    assert rows[-1, 0] == pytest.approx(1.0) and len(rows) == run.recorded_rows == 335
    meta = pq.read_metadata(tmp_path / "timeseries.parquet").metadata
    assert meta[b"outcome"] == b"interrupted"
    figure = read_results(tmp_path / "timeseries.parquet", short, run.outcome, max_rows=50)
    np.testing.assert_array_equal(figure.data, rows[[*range(0, 335, 7), 334]])  # stride 7


def test_a_long_run_is_refused_in_memory_but_not_streamed(paper: Scenario) -> None:
    long = paper.with_overrides({"time.duration_s": 1e5, "operator.duration_s": 1e5})
    with pytest.raises(InputError, match="GB of memory"):
        check_run_size(long)
    check_run_size(long, streamed=True)  # one chunk, and each row group's metadata
    hundred = paper.with_overrides({"time.duration_s": 100.0})
    assert run_module.memory_need(hundred) > 2 * run_module.memory_need(hundred, streamed=True)
    # the footer's metadata grows with the groups written: 10^7 s is decimated or refused
    longest = paper.with_overrides({"time.duration_s": 1e7, "operator.duration_s": 1e7})
    with pytest.raises(InputError, match="--record-every"):
        check_run_size(longest, streamed=True)
    check_run_size(longest, streamed=True, record_every=100)


def test_record_every_and_the_disk_are_checked_in_one_line(
    tmp_path: Path, cli: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    for bad in ("0", "-3", "1.5", "x"):
        proc = cli("simulate", "--record-every", bad, "--out", str(tmp_path / "r"))
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
        assert "--record-every" in proc.stderr
    # twice the free disk's worth of recording at 1 kHz (memory allowed: the disk refuses it)
    duration = 2.0 * shutil.disk_usage(tmp_path).free / (1000 * N_COLUMNS * 8)
    monkeypatch.setenv("BIMANUAL_MEMORY_LIMIT_GB", "1e6")
    proc = cli("simulate", "--set", f"time.duration_s={duration:.0f}", "--set",
               f"operator.duration_s={duration:.0f}", "--out", str(tmp_path / "big"))  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "MB of disk" in proc.stderr and "--record-every" in proc.stderr
    assert not (tmp_path / "big" / "summary.json").exists()
