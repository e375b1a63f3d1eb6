"""Run directories as the replay viewer reads them, and ``bimanual view``'s refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from bimanual.cli import main
from bimanual.errors import InputError
from bimanual.teleop.recording import PAGE_COLUMNS, find_runs, read_recording


def write_run(path: Path, n: int = 25, drop: str | None = None) -> np.ndarray:
    """A run directory of ``n`` rows: column ``k`` holds ``k + row / 1000``; returns them."""
    path.mkdir(parents=True)
    names = [c for c in ("t", "x_cmd_x", *PAGE_COLUMNS[1:]) if c != drop]
    values = np.array([[k + r / 1000 for k in range(len(names))] for r in range(n)])
    values[:, 0] = np.arange(n) * 1e-3  # t
    pq.write_table(
        pa.table({c: values[:, i] for i, c in enumerate(names)}), path / "timeseries.parquet"
    )
    summary = {"outcome": "completed", "controller": "pd-ff", "events": [],
               "scenario": {"ball": {"radius_m": 0.065}, "robot": {"version": "1"}}}  # fmt: skip
    (path / "summary.json").write_text(json.dumps(summary))
    return values


def test_every_kept_row_is_the_files_row(tmp_path: Path) -> None:
    values = write_run(tmp_path / "run", n=26)
    rec = read_recording(tmp_path / "run", max_rows=10)
    assert rec.stride == 3 and rec.n_ticks == 26
    rows = rec.data[:, 0].astype(int)
    assert rows.tolist() == [*range(0, 26, 3), 25]  # every third row and the last
    names = ["t", "x_cmd_x", *PAGE_COLUMNS[1:]]
    for j, column in enumerate(rec.columns[1:]):
        np.testing.assert_array_equal(rec.data[:, 1 + j], values[rows, names.index(column)])
    series = np.frombuffer(rec.series_bytes(), dtype="<f8").reshape(len(rec.columns), -1)
    np.testing.assert_array_equal(series.T, rec.data)  # column-major, as the page reads it
    meta = rec.meta("run")
    assert meta["rows"] == 10 and meta["ball_radius_m"] == 0.065 and meta["kind"] == "simulate"
    assert meta["gain_units"] == ["N m/rad", "N m s/rad"]  # pd-ff's: torque per unit error


def test_a_folder_lists_its_runs(tmp_path: Path) -> None:
    for name in ("b", "a"):
        write_run(tmp_path / "runs" / name)
    assert [p.name for p in find_runs([tmp_path / "runs"])] == ["a", "b"]


@pytest.mark.parametrize(
    "damage, message",
    [
        ("no_parquet", "timeseries.parquet is missing"),
        ("no_summary", "summary.json is missing"),
        ("corrupt_parquet", "not a readable parquet file"),
        ("bad_json", "summary.json: not valid JSON"),
        ("no_column", "lacks the column(s) q_f_3"),
    ],
)
def test_a_damaged_run_is_refused(tmp_path: Path, damage: str, message: str) -> None:
    run = tmp_path / "run"
    write_run(run, drop="q_f_3" if damage == "no_column" else None)
    if damage == "no_parquet":
        (run / "timeseries.parquet").unlink()
    elif damage == "no_summary":
        (run / "summary.json").unlink()
    elif damage == "corrupt_parquet":
        data = (run / "timeseries.parquet").read_bytes()
        (run / "timeseries.parquet").write_bytes(data[: len(data) // 2])
    elif damage == "bad_json":
        (run / "summary.json").write_text("{not json")
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_recording(run)


@pytest.mark.parametrize("damage", ["missing_dir", "empty_dir", "corrupt_parquet"])
def test_view_refuses_a_bad_run_dir_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], damage: str
) -> None:
    run = tmp_path / "run"
    if damage == "empty_dir":
        run.mkdir()
    elif damage == "corrupt_parquet":
        write_run(run)
        (run / "timeseries.parquet").write_bytes(b"PAR1 this is not a parquet file PAR1")
    assert main(["view", str(run), "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bimanual view: error: ")
    assert "Traceback" not in err


def test_a_compare_output_lists_its_saved_runs(tmp_path: Path) -> None:
    """``compare`` writes its own summary.json beside ``runs/``: the runs are what is viewed."""
    out = tmp_path / "compare"
    for variant in ("pd-ff", "fuzzy"):
        write_run(out / "runs" / "human-1" / variant)
    (out / "summary.json").write_text("{}")
    assert [p.name for p in find_runs([out])] == ["fuzzy", "pd-ff"]
    (tmp_path / "only-summary").mkdir()
    (tmp_path / "only-summary" / "summary.json").write_text("{}")
    with pytest.raises(InputError, match=r"timeseries\.parquet is missing"):
        read_recording(*find_runs([tmp_path / "only-summary"]))
