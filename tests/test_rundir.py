"""The run directory's writer: checked before a run, files renamed into place, summary last."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bimanual.errors import InputError
from bimanual.rundir import MANIFEST, PARTIAL_SUFFIX, RunDir, foreign_entries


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
    run = RunDir.open(tmp_path, overwrite=True)  # no manifest, only run files: cleared
    assert (tmp_path / "summary.json").exists()  # kept until the new run writes
    run.write_text("report.md", "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == [MANIFEST, "report.md"]


def test_overwrite_never_clears_a_folder_of_other_files(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match=r"--overwrite refused: 'notes.txt' was not written"):
        RunDir.open(tmp_path, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_overwrite_refuses_a_project_folder_that_has_a_runs_folder(tmp_path: Path) -> None:
    """Issue 35, case 1: one run-marker name (``runs/``) made the whole folder cleared."""
    (tmp_path / "runs").mkdir()
    (tmp_path / ".git").mkdir()
    (tmp_path / ".git" / "HEAD").write_text("ref")
    (tmp_path / "thesis.tex").write_text("mine")
    with pytest.raises(InputError, match=r"--out .*: --overwrite refused: '.git' \(and 1 more\)"):
        RunDir.open(tmp_path, overwrite=True)
    run = RunDir(tmp_path, overwrite=True)  # a writer that skipped open is refused too
    with pytest.raises(InputError, match="--overwrite refused"):
        run.write_text("summary.json", "{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == [".git", "runs", "thesis.tex"]
    assert (tmp_path / ".git" / "HEAD").read_text() == "ref"


def _a_run(path: Path, overwrite: bool = False) -> RunDir:
    """A run as the commands write one: a sub-folder, a file its writer puts in the folder
    itself (a figure), the summary last."""
    run = RunDir.open(path, overwrite=overwrite)
    run.sub("runs").write_text("0.json", "{}")
    (path / "figure.png").write_text("png")
    run.write_text("summary.json", json.dumps({"run_id": run.run_id}))
    return run


def test_overwrite_of_a_previous_run_removes_only_its_files(tmp_path: Path) -> None:
    first = _a_run(tmp_path)
    listed = json.loads((tmp_path / MANIFEST).read_text())
    assert listed == {"run_id": first.run_id, "entries": ["figure.png", "runs", "summary.json"]}
    assert not (tmp_path / "runs" / MANIFEST).exists()  # the outer manifest lists it whole
    second = _a_run(tmp_path, overwrite=True)
    assert json.loads((tmp_path / "summary.json").read_text())["run_id"] == second.run_id
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        MANIFEST, "figure.png", "runs", "summary.json"
    ]  # fmt: skip
    (tmp_path / "mine.txt").write_text("mine")  # the user's file beside a run: refused
    with pytest.raises(InputError, match=r"'mine\.txt' was not written by a bimanual run"):
        RunDir.open(tmp_path, overwrite=True)
    assert (tmp_path / "summary.json").exists() and (tmp_path / "mine.txt").exists()


def test_a_run_beside_other_files_never_lists_them(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    RunDir.open(tmp_path).write_text("report.md", "r")  # no --overwrite: written beside
    assert json.loads((tmp_path / MANIFEST).read_text())["entries"] == ["report.md"]
    assert foreign_entries(tmp_path) == ["notes.txt"]


def test_a_malformed_manifest_is_refused_in_one_line(tmp_path: Path) -> None:
    (tmp_path / MANIFEST).write_text("[1, 2]")
    with pytest.raises(InputError, match=f"{MANIFEST} is not a run manifest"):
        RunDir.open(tmp_path, overwrite=True)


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
    assert sorted(p.name for p in tmp_path.iterdir()) == [MANIFEST, "runs"]  # no partial left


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


def test_a_nested_name_lists_its_top_folder(tmp_path: Path) -> None:
    run = RunDir.open(tmp_path)
    run.sub("runs/human-1").write_text("summary.json", "{}")
    run.write_text("figures/a.svg", "<svg/>")
    assert json.loads((tmp_path / MANIFEST).read_text())["entries"] == ["figures", "runs"]


def test_a_killed_run_that_declared_its_entries_can_be_overwritten(tmp_path: Path) -> None:
    """Entries declared before other writers fill them (a reproduction's figures) are ours
    even if the run is killed before its summary."""
    RunDir.open(tmp_path).declare("figures", "report.md")
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "a.png").write_text("png")  # killed here
    run = RunDir.open(tmp_path, overwrite=True)
    run.write_text("report.md", "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == [MANIFEST, "report.md"]


def test_a_declared_name_the_user_already_had_stays_theirs(tmp_path: Path) -> None:
    (tmp_path / "figures").mkdir()  # the user's, before the run
    RunDir.open(tmp_path).declare("figures", "report.md")
    assert json.loads((tmp_path / MANIFEST).read_text())["entries"] == ["report.md"]
    with pytest.raises(InputError, match="'figures' was not written"):
        RunDir.open(tmp_path, overwrite=True)
