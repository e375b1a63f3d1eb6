"""The one writer of run directories: checked before a run, every file renamed into place.

A run directory is checked when the run starts (:meth:`RunDir.open`), before anything is
computed: ``--out`` must be a directory (or creatable as one), writable, with room for the
run, and must not hold another run's files unless ``overwrite`` (which clears them, at the
first write, so an interrupted run before that leaves the previous run whole).

Every file is written under a temporary name in the same directory and renamed into place
(:func:`os.replace`, atomic on one file system), and the summary is written last. So a crash
at any moment leaves either the previous run, a new complete run, or a directory without a
``summary.json`` (which no reader takes for a complete run). Each run has an id
(:attr:`RunDir.run_id`) that its files carry (the summary's ``run_id``, the parquet's
metadata), so files of different runs cannot be mistaken for one.
"""

from __future__ import annotations

import os
import secrets
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from bimanual.errors import InputError
from bimanual.resources import check_disk

#: Names that mark a directory as holding a run's results (any command's): a run's summary
#: and recording, a report, a comparison's or sweep's rows, a sweep's or tuning's summary,
#: a tuning's study.
RUN_FILES = (
    "summary.json",
    "timeseries.parquet",
    "report.md",
    "runs.csv",
    "runs",
    "sweep.json",
    "tune.json",
    "study.db",
)
#: The run's summary: written last, so its presence means the run's files are complete.
SUMMARY = "summary.json"
#: The suffix of a file being written (renamed into place when complete).
PARTIAL_SUFFIX = ".partial"


def new_run_id() -> str:
    """A fresh run id: 12 hex digits from the system's random source."""
    return secrets.token_hex(6)


def _first_existing(path: Path) -> Path:
    """The nearest ancestor of ``path`` (or itself) that exists."""
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def write_atomic(final: Path, writer: Callable[[Path], object], tag: str | None = None) -> Path:
    """Write file ``final`` by ``writer(temporary_path)``, fsync it, rename it into place.

    The temporary file is ``.<stem>.<tag>.partial<suffix>`` beside ``final`` (the same
    extension at the end, so writers that infer a format from it still work); it is removed
    if ``writer`` fails or is interrupted. ``tag`` defaults to a fresh run id.
    """
    final.parent.mkdir(parents=True, exist_ok=True)
    partial = final.with_name(f".{final.stem}.{tag or new_run_id()}{PARTIAL_SUFFIX}{final.suffix}")
    try:
        writer(partial)
        with open(partial, "rb+") as f:  # on disk before the rename makes it visible
            os.fsync(f.fileno())
        os.replace(partial, final)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return final


def check_file_out(path: Path, what: str = "--out") -> Path:
    """Check, before any computing, that file ``path`` can be written (a one-line error).

    Raises
    ------
    InputError
        If ``path`` is a directory, its folder is a file or missing, or not writable.
    """
    if path.is_dir():
        raise InputError(f"{what} {path}: is a directory, not a file")
    folder = path.parent
    if not folder.is_dir():
        raise InputError(f"{what} {path}: {folder} is not a directory")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".probe-"):
            pass
    except OSError as exc:
        raise InputError(f"{what} {path}: cannot write: {exc.strerror or exc}") from None
    return path


@dataclass
class RunDir:
    """A run directory being written (see the module docstring).

    Attributes
    ----------
    path : Path
        The directory.
    run_id : str
        The id every file of this run carries.
    overwrite : bool
        Clear another run's files at the first write instead of refusing them.
    """

    path: Path
    run_id: str = field(default_factory=new_run_id)
    overwrite: bool = False
    _cleared: bool = field(default=False, repr=False)

    @classmethod
    def open(
        cls,
        path: str | Path,
        overwrite: bool = False,
        need_bytes: float = 0.0,
        run_id: str | None = None,
        need_fix: str = "",
        own: tuple[str, ...] = (),
    ) -> RunDir:
        """Check ``path`` for a run that writes ~``need_bytes`` and create it.

        ``need_fix`` ends the message of a disk too small (how to need less). ``own`` names
        run files the command resumes or replaces in place (a tuning's ``study.db`` and
        ``tune.json``; the caller checks they are its own): they are not refused.

        Raises
        ------
        InputError
            If ``path`` is a file or lies under one, cannot be created or written, holds
            another run's files (without ``overwrite``), or its disk has less than
            ``need_bytes`` free.
        """
        out = Path(path)
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out}: is a file, not a directory")
        base = _first_existing(out.parent if not out.exists() else out)
        if base.exists() and not base.is_dir():
            raise InputError(f"--out {out}: {base} is a file, not a directory")
        try:
            out.mkdir(parents=True, exist_ok=True)
            # Writable: create and remove a probe (permissions alone miss read-only mounts).
            with tempfile.NamedTemporaryFile(dir=out, prefix=".probe-"):
                pass
        except OSError as exc:
            raise InputError(f"--out {out}: cannot write: {exc.strerror or exc}") from None
        held = [name for name in RUN_FILES if (out / name).exists() and name not in own]
        if held and not overwrite:
            raise InputError(
                f"--out {out}: holds another run's files ({', '.join(held)}); "
                "choose another directory or pass --overwrite"
            )
        check_disk(out, need_bytes, "the run", need_fix)
        return cls(out, run_id or new_run_id(), overwrite)

    def clear(self) -> None:
        """Remove the previous run's files, its summary first (once; a no-op afterwards).

        The summary goes first so that no moment shows the old summary beside new data.
        """
        if self._cleared:
            return
        self._cleared = True
        # Only a directory holding run files is cleared: --overwrite on a folder of other
        # files (--out .) must not delete them.
        if not self.overwrite or not any((self.path / n).exists() for n in RUN_FILES):
            return
        summary = self.path / SUMMARY
        summary.unlink(missing_ok=True)
        for entry in sorted(self.path.iterdir()):
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()

    def write(self, name: str, writer: Callable[[Path], object]) -> Path:
        """Write file ``name`` by ``writer(temporary_path)``, then rename it into place."""
        self.clear()
        return write_atomic(self.path / name, writer, self.run_id)

    def write_dir(self, name: str, writer: Callable[[Path], object]) -> Path:
        """Write folder ``name`` (a dataset) by ``writer(temporary_folder)``, then rename it
        into place (its files fsynced first); an earlier folder of that name is replaced."""
        self.clear()
        final = self.path / name
        partial = final.with_name(f".{final.name}.{self.run_id}{PARTIAL_SUFFIX}")
        try:
            writer(partial)
            for file in sorted(p for p in partial.rglob("*") if p.is_file()):
                with open(file, "rb+") as f:
                    os.fsync(f.fileno())
            if final.exists():
                shutil.rmtree(final)
            os.replace(partial, final)
        except BaseException:
            shutil.rmtree(partial, ignore_errors=True)
            raise
        return final

    def write_text(self, name: str, text: str) -> Path:
        """Write text file ``name`` (UTF-8) atomically."""
        return self.write(name, lambda p: p.write_text(text, encoding="utf-8"))

    def sub(self, name: str) -> RunDir:
        """A run directory inside this one, of the same run (its files carry this id)."""
        self.clear()
        inner = RunDir(self.path / name, self.run_id, overwrite=False, _cleared=True)
        inner.path.mkdir(parents=True, exist_ok=True)
        return inner
