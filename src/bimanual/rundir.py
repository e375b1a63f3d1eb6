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

Only the project's own files are ever deleted. A run directory carries a manifest
(:data:`MANIFEST`, ``.bimanual-run.json``) naming every top-level entry the run wrote: each
write through :class:`RunDir` adds its name and any entry that appeared in the folder since
it was opened (figures, a study's database), so the manifest is complete when the summary
is written last. ``overwrite`` removes only the entries a manifest lists (and the project's
own ``.partial`` leftovers), and refuses, when the run opens and before anything is
computed, a folder that holds any other entry. A folder without a manifest (a run written
before manifests existed) is cleared only if every entry is one of :data:`RUN_FILES`; any
other folder that is not empty is refused: the user removes it by hand.
"""

from __future__ import annotations

import json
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
#: and recording, a report (Markdown or HTML), a comparison's or sweep's rows, a sweep's or
#: tuning's summary, a tuning's study.
RUN_FILES = (
    "summary.json",
    "timeseries.parquet",
    "report.md",
    "report.html",
    "runs.csv",
    "runs",
    "sweep.json",
    "tune.json",
    "study.db",
)
#: The run's summary: written last, so its presence means the run's files are complete.
SUMMARY = "summary.json"
#: The manifest: the entries (top-level names) the run wrote, the only ones ``overwrite``
#: removes.
MANIFEST = ".bimanual-run.json"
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


def _is_ours_always(name: str) -> bool:
    """Whether entry ``name`` is the project's whatever the manifest says (the manifest, a
    file being written, a write probe)."""
    return (
        name == MANIFEST
        or (name.startswith(".") and PARTIAL_SUFFIX in name)
        or (name.startswith(".probe-"))
    )


def read_manifest(path: Path) -> set[str] | None:
    """The entries the manifest of run directory ``path`` lists, or ``None`` without one.

    Raises
    ------
    InputError
        If the manifest is not a JSON object with a list of names under ``"entries"``.
    """
    file = path / MANIFEST
    if not file.is_file():
        return None
    try:
        raw = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        raw = None
    entries = raw.get("entries") if isinstance(raw, dict) else None
    if not isinstance(entries, list) or not all(isinstance(e, str) for e in entries):
        raise InputError(f"--out {path}: {MANIFEST} is not a run manifest; remove it by hand")
    return {e for e in entries if e and "/" not in e and e not in (".", "..")}


def foreign_entries(path: Path) -> list[str]:
    """The entries of folder ``path`` that are not the project's (sorted; empty if none).

    Ours are the manifest's entries, or without a manifest the :data:`RUN_FILES` names;
    the manifest itself, ``.partial`` files and write probes are always ours.
    """
    if not path.is_dir():
        return []
    listed = read_manifest(path)
    ours = set(RUN_FILES) if listed is None else listed
    return sorted(
        e.name for e in path.iterdir() if e.name not in ours and not _is_ours_always(e.name)
    )


def check_clearable(path: Path) -> None:
    """Refuse (one line) to clear folder ``path`` if it holds an entry that is not ours.

    Raises
    ------
    InputError
        Naming the folder and the first foreign entry.
    """
    foreign = foreign_entries(path)
    if foreign:
        more = f" (and {len(foreign) - 1} more)" if len(foreign) > 1 else ""
        raise InputError(
            f"--out {path}: --overwrite refused: {foreign[0]!r}{more} was not written by a "
            "bimanual run; choose another directory or remove it by hand"
        )


def check_dir_out(path: Path, what: str = "--out") -> Path:
    """Check, before any work, that folder ``path`` is (or can be created as) a writable
    directory; it is created (a one-line error otherwise).

    Raises
    ------
    InputError
        If ``path`` is a file or lies under one, cannot be created or written.
    """
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {path}: is a file, not a directory")
    base = _first_existing(path.parent if not path.exists() else path)
    if base.exists() and not base.is_dir():
        raise InputError(f"{what} {path}: {base} is a file, not a directory")
    try:
        path.mkdir(parents=True, exist_ok=True)
        # Writable: create and remove a probe (permissions alone miss read-only mounts).
        with tempfile.NamedTemporaryFile(dir=path, prefix=".probe-"):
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
    track : bool
        Keep the folder's manifest (:data:`MANIFEST`); off for a folder inside a run
        (:meth:`sub`), which the outer manifest lists whole.
    """

    path: Path
    run_id: str = field(default_factory=new_run_id)
    overwrite: bool = False
    _cleared: bool = field(default=False, repr=False)
    track: bool = True
    #: Entries present when opened that no manifest lists: never ours, never listed.
    _foreign: frozenset[str] = field(default=frozenset(), repr=False)
    #: Entries the manifest lists (an earlier run's kept ones, and this run's).
    _listed: set[str] = field(default_factory=set, repr=False)

    def __post_init__(self) -> None:
        if self.track:
            self._snapshot()

    def _snapshot(self) -> None:
        """Note which entries are already listed and which are foreign."""
        listed = read_manifest(self.path) if self.path.is_dir() else None
        self._listed = set(listed or ())
        present = {e.name for e in self.path.iterdir()} if self.path.is_dir() else set()
        self._foreign = frozenset(
            n for n in present if n not in self._listed and not _is_ours_always(n)
        )

    def declare(self, *names: str) -> None:
        """List ``names`` in the manifest now, before they are written by writers outside
        this class, so that a run killed midway leaves a folder ``overwrite`` can clear.
        A name already in the folder that no manifest listed stays foreign (not declared)."""
        self.clear()
        for name in names:
            if Path(name).parts[0] not in self._foreign:
                self._note(name)

    def record(self) -> None:
        """List in the manifest every entry that appeared since the run opened (for files
        written into :attr:`path` by other writers after the last :meth:`write`)."""
        self.clear()
        self._note(MANIFEST)

    def _note(self, name: str) -> None:
        """Add ``name`` and every entry new since opening to the manifest (atomically)."""
        if not self.track:
            return
        name = Path(name).parts[0]  # a file in a sub-folder: the folder is the entry
        present = {e.name for e in self.path.iterdir()}
        new = {n for n in present if n not in self._foreign and not _is_ours_always(n)}
        self._listed = (self._listed | new | {name}) - {MANIFEST}  # absent ones: harmless
        text = json.dumps({"run_id": self.run_id, "entries": sorted(self._listed)}, indent=1)
        write_atomic(
            self.path / MANIFEST, lambda p: p.write_text(text + "\n", "utf-8"), self.run_id
        )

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
        out = check_dir_out(Path(path))
        if overwrite:  # refused now, before anything is computed, not at the first write
            check_clearable(out)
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

        Only the entries the manifest lists (without a manifest: :data:`RUN_FILES` names)
        are removed, the manifest last; a folder holding anything else is refused
        (:func:`check_clearable`) and left whole. The summary goes first so that no moment
        shows the old summary beside new data.

        Raises
        ------
        InputError
            If the folder holds an entry that is not the project's.
        """
        if self._cleared:
            return
        if not self.overwrite or not self.path.is_dir():
            self._cleared = True
            return
        check_clearable(self.path)
        self._cleared = True
        (self.path / SUMMARY).unlink(missing_ok=True)
        for entry in sorted(self.path.iterdir()):
            if entry.name == MANIFEST:
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
        (self.path / MANIFEST).unlink(missing_ok=True)
        if self.track:
            self._snapshot()

    def write(self, name: str, writer: Callable[[Path], object]) -> Path:
        """Write file ``name`` by ``writer(temporary_path)``, then rename it into place."""
        self.clear()
        final = write_atomic(self.path / name, writer, self.run_id)
        self._note(name)
        return final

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
        self._note(name)
        return final

    def write_text(self, name: str, text: str) -> Path:
        """Write text file ``name`` (UTF-8) atomically."""
        return self.write(name, lambda p: p.write_text(text, encoding="utf-8"))

    def sub(self, name: str) -> RunDir:
        """A run directory inside this one, of the same run (its files carry this id)."""
        self.clear()
        inner = RunDir(self.path / name, self.run_id, overwrite=False, _cleared=True, track=False)
        inner.path.mkdir(parents=True, exist_ok=True)
        self._note(name)
        return inner
