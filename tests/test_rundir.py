"""The run directory's writer: checked before a run, files renamed into place, summary last."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bimanual.errors import InputError
from bimanual.rundir import PARTIAL_SUFFIX, RunDir


def test_a_new_directory_is_created_and_checked(tmp_path: Path) -> None:
    run = RunDir.open(tmp_path / "a" / "b")
    assert run.path.is_dir() and list(run.path.iterdir()) == []  # the probe is gone
    assert len(run.run_id) == 12 and run.run_id != RunDir.open(tmp_path / "c").run_id


def test_a_file_or_a_path_under_a_file_is_refused(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="is a file, not a directory"):
        RunDir.open(tmp_path / "f")
    with pytest.raises(InputError, match="f is a file, not a directory"):
        RunDir.open(tmp_path / "f" / "g" / "h")


def test_another_runs_files_are_refused_unless_overwrite(tmp_path: Path) -> None:
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(InputError, match=r"holds another run's files \(summary.json\)"):
        RunDir.open(tmp_path)
    run = RunDir.open(tmp_path, overwrite=True)
    assert (tmp_path / "summary.json").exists()  # kept until the new run writes
    (tmp_path / "old.png").write_text("old")
    run.write_text("report.md", "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.md"]


def test_overwrite_never_clears_a_folder_of_other_files(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    run = RunDir.open(tmp_path, overwrite=True)
    run.write_text("summary.json", "{}")
    assert (tmp_path / "notes.txt").read_text() == "mine"


def test_the_disk_need_is_checked(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="MB of disk"):
        RunDir.open(tmp_path, need_bytes=1e18)


def test_a_failed_write_leaves_neither_the_file_nor_its_partial(tmp_path: Path) -> None:
    run = RunDir.open(tmp_path)

    def broken(path: Path) -> None:
        path.write_text("half")
        raise OSError(28, "No space left on device", str(path))

    with pytest.raises(OSError, match="No space"):
        run.write("timeseries.parquet", broken)
    assert list(tmp_path.iterdir()) == []


def test_a_file_appears_only_complete(tmp_path: Path) -> None:
    run = RunDir.open(tmp_path)
    seen: list[list[str]] = []

    def writer(path: Path) -> None:
        path.write_text(json.dumps({"run_id": run.run_id}))
        seen.append(sorted(p.name for p in tmp_path.iterdir()))

    run.write("summary.json", writer)
    # while being written it exists only under its partial name
    assert seen == [[f".summary.{run.run_id}{PARTIAL_SUFFIX}.json"]]
    assert json.loads((tmp_path / "summary.json").read_text())["run_id"] == run.run_id


def test_a_sub_directory_belongs_to_the_same_run(tmp_path: Path) -> None:
    run = RunDir.open(tmp_path)
    inner = run.sub("runs/human-1")
    assert inner.run_id == run.run_id and inner.path == tmp_path / "runs" / "human-1"


def test_a_folder_is_renamed_into_place_whole(tmp_path: Path) -> None:
    run = RunDir.open(tmp_path)
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "old.parquet").write_text("old")

    def dataset(folder: Path) -> None:
        (folder / "operator=a").mkdir(parents=True)
        (folder / "operator=a" / "part-0.parquet").write_text("new")

    run.write_dir("runs", dataset)
    assert sorted(p.name for p in (tmp_path / "runs").rglob("*")) == [
        "operator=a",
        "part-0.parquet",
    ]

    def broken(folder: Path) -> None:
        folder.mkdir()
        (folder / "half").write_text("x")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run.write_dir("other", broken)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]  # no partial folder left


def test_a_file_out_is_checked_and_written_atomically(tmp_path: Path) -> None:
    from bimanual.rundir import check_file_out, write_atomic

    with pytest.raises(InputError, match="is a directory, not a file"):
        check_file_out(tmp_path)
    with pytest.raises(InputError, match="missing is not a directory"):
        check_file_out(tmp_path / "missing" / "x.png")
    out = check_file_out(tmp_path / "x.toml")
    write_atomic(out, lambda p: p.write_text("a = 1\n"))
    with pytest.raises(ValueError):
        write_atomic(out, lambda p: (p.write_text("half"), int("x")))
    assert out.read_text() == "a = 1\n" and [p.name for p in tmp_path.iterdir()] == ["x.toml"]


def test_own_files_are_not_refused(tmp_path: Path) -> None:
    (tmp_path / "tune.json").write_text("{}")
    (tmp_path / "study.db").write_text("")
    with pytest.raises(InputError, match=r"\(tune.json, study.db\)"):
        RunDir.open(tmp_path)
    RunDir.open(tmp_path, own=("tune.json", "study.db"))
