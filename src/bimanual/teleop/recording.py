"""A recorded run as the replay page sees it: the signals it draws, read from a run directory.

A run directory (``bimanual simulate``, a ``bimanual teleop`` recording, any
``Results.save``) holds ``timeseries.parquet`` (one row per tick, the flat columns
``t, q_l_0 .. q_l_6, ...``: the file format of :mod:`bimanual.sim.results`) and
``summary.json`` (outcome, events, the scenario). This module reads them with pyarrow alone,
so that the viewer never needs the simulation, and refuses a directory that lacks a file or a
column, or whose parquet or JSON is unreadable, with an :class:`~bimanual.errors.InputError`
that names the file and the problem.

The page gets the columns it draws (:data:`PAGE_COLUMNS`) as float64, every ``stride``-th row
(and the last one), so that a long recording stays a few megabytes; ``row`` keeps each kept
row's index in the file (its tick).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from bimanual.errors import InputError
from bimanual.teleop.session import gain_units

TIMESERIES = "timeseries.parquet"
SUMMARY = "summary.json"
RUN_FILES = (TIMESERIES, SUMMARY)

_AXES = ("x", "y", "z")


def _joints(name: str) -> list[str]:
    return [f"{name}_{i}" for i in range(7)]


def _vector(name: str) -> list[str]:
    return [f"{name}_{a}" for a in _AXES]


#: The file's columns the page draws: time, both arms' joints, hands, ball, force, gains.
PAGE_COLUMNS: tuple[str, ...] = (
    "t",
    *_joints("q_l"),
    *_joints("q_f"),
    *_vector("hand_l"),
    *_vector("hand_f"),
    "compression",
    "contact_force",
    *_vector("force"),
    "distance_error",
    *_joints("kp"),
    *_joints("kd"),
    "ball_state",
    "palm_tilt_l",
    "palm_tilt_f",
)
#: At most this many rows go to the page per run (a 20 s run at 1 kHz is sent whole).
MAX_PAGE_ROWS = 20_001


@dataclass(frozen=True)
class Recording:
    """One run directory's signals (every ``stride``-th row) and its summary.

    Attributes
    ----------
    path : Path
        The run directory.
    columns : tuple of str
        ``row`` (the tick, the row's index in the file), then :data:`PAGE_COLUMNS`.
    data : ndarray, shape (n_rows, n_columns)
        The kept rows, float64.
    n_ticks : int
        Rows in the file.
    stride : int
        Every ``stride``-th row is kept (and the last).
    summary : dict
        ``summary.json``.
    """

    path: Path
    columns: tuple[str, ...]
    data: np.ndarray
    n_ticks: int
    stride: int
    summary: dict[str, Any]

    def meta(self, label: str) -> dict[str, Any]:
        """What the page needs to know of the run, JSON-ready."""
        scenario = self.summary.get("scenario") or {}
        ball = scenario.get("ball") or {}
        robot = scenario.get("robot") or {}
        controller = scenario.get("controller") or {}
        name = self.summary.get("controller", controller.get("name"))
        return {
            "label": label,
            "path": str(self.path),
            "kind": "teleop" if (self.path / "teleop.json").is_file() else "simulate",
            "controller": name,
            "gain_units": gain_units(name),
            "outcome": self.summary.get("outcome"),
            "events": self.summary.get("events", []),
            "duration_s": float(self.data[-1, 1]) if len(self.data) else 0.0,
            "n_ticks": self.n_ticks,
            "stride": self.stride,
            "rows": len(self.data),
            "columns": list(self.columns),
            "ball_radius_m": ball.get("radius_m"),
            "ball_damage_compression_m": ball.get("damage_compression_m"),
            "ball_max_palm_tilt_deg": ball.get("max_palm_tilt_deg"),
            "robot_version": str(robot.get("version", "1")),
        }

    def series_bytes(self) -> bytes:
        """The kept rows column by column (column-major), little-endian float64."""
        return np.ascontiguousarray(self.data.T, dtype="<f8").tobytes()


def _runs_below(path: Path) -> list[Path]:
    """The folders one to three levels below ``path`` that hold a run's file, in name order."""
    patterns = [f"{depth}{name}" for depth in ("*/", "*/*/", "*/*/*/") for name in RUN_FILES]
    return sorted({p.parent for pattern in patterns for p in path.glob(pattern)})


def read_recording(path: Path, max_rows: int = MAX_PAGE_ROWS) -> Recording:
    """Read a run directory: every ``stride``-th row of the page's columns, and the summary.

    The rows are read in batches of :data:`BATCH_ROWS` (:meth:`pyarrow.parquet.ParquetFile
    .iter_batches`) and only the kept ones of each batch are converted, so that the memory
    is that of one batch and the page's rows, whatever the length of the file (a 40 M-row
    file took 6.2 GB read whole).

    Raises
    ------
    InputError
        If a file is missing, the parquet is unreadable or lacks a column the page draws (or
        has one that is not numeric), the summary is not a JSON object of the fields the page
        reads (:func:`check_summary`), or the recording has no row.
    """
    for name in RUN_FILES:
        if not (path / name).is_file():
            raise InputError(f"{path}: not a run directory: {name} is missing")
    summary = check_summary(_read_summary(path / SUMMARY), path / SUMMARY)
    try:
        parquet = pq.ParquetFile(path / TIMESERIES)
        _check_columns(parquet.schema_arrow, path / TIMESERIES)
        n = parquet.metadata.num_rows
        if n == 0:
            raise InputError(f"{path / TIMESERIES}: holds no row")
        stride = max(1, math.ceil(n / max_rows))
        block = _strided_rows(parquet, n, stride)
    except (pa.ArrowException, OSError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{path / TIMESERIES}: not a readable parquet file ({reason})") from None
    if len(block) != len(_kept(n, stride)):
        raise InputError(f"{path / TIMESERIES}: holds fewer rows than its footer says")
    data = np.column_stack([_kept(n, stride).astype(np.float64), block])
    return Recording(path, ("row", *PAGE_COLUMNS), data, n, stride, summary)


#: Rows per batch read from a recording (~8 MB of the page's 60 columns as float64).
BATCH_ROWS = 16_384


def _kept(n: int, stride: int) -> np.ndarray:
    """The indices of the kept rows: every ``stride``-th, and the last."""
    rows = np.arange(0, n, stride)
    return rows if rows[-1] == n - 1 else np.append(rows, n - 1)


def _strided_rows(parquet: pq.ParquetFile, n: int, stride: int) -> np.ndarray:
    """The kept rows (:func:`_kept`) of the page's columns, float64, one batch at a time."""
    kept = _kept(n, stride)
    parts = []
    offset = 0
    for batch in parquet.iter_batches(batch_size=BATCH_ROWS, columns=list(PAGE_COLUMNS)):
        lo, hi = np.searchsorted(kept, [offset, offset + batch.num_rows])
        taken = batch.take(pa.array(kept[lo:hi] - offset))
        parts.append(np.column_stack([_floats(taken.column(c)) for c in PAGE_COLUMNS]))
        offset += batch.num_rows
    return np.concatenate(parts) if parts else np.zeros((0, len(PAGE_COLUMNS)))


def _floats(column: pa.Array) -> np.ndarray:
    """A numeric column as float64 (nulls as NaN)."""
    return np.asarray(column.cast(pa.float64()).to_numpy(zero_copy_only=False))


def _check_columns(schema: pa.Schema, where: Path) -> None:
    """Refuse a recording that lacks a page column or holds one that is not a number."""
    missing = [c for c in PAGE_COLUMNS if c not in schema.names]
    if missing:
        raise InputError(
            f"{where}: lacks the column(s) {', '.join(missing[:5])}"
            + (" ..." if len(missing) > 5 else "")
        )
    for c in PAGE_COLUMNS:
        kind = schema.field(c).type
        if not (pa.types.is_floating(kind) or pa.types.is_integer(kind)
                or pa.types.is_boolean(kind)):  # fmt: skip
            raise InputError(f"{where}: column {c} holds {kind}, not numbers")


def _read_summary(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError, OSError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"{path}: not valid JSON ({reason})") from None


#: The summary's tables the page reads, and their numbers (finite or null).
_SUMMARY_TABLES = {
    "ball": ("radius_m", "damage_compression_m", "max_palm_tilt_deg"),
    "robot": (),
    "controller": (),
}


def check_summary(summary: Any, where: Path) -> dict[str, Any]:
    """``summary`` if the fields the page reads have the types it reads; else InputError.

    ``scenario`` and its ``ball``, ``robot``, ``controller`` are objects (or absent), the
    ball's sizes finite numbers (or absent), ``outcome`` and ``controller`` strings,
    ``events`` a list of objects each with a finite ``t`` and a string ``event``; nothing
    the page is sent may be NaN or infinite (JSON has no such numbers).
    """
    if not isinstance(summary, dict):
        raise InputError(f"{where}: not a JSON object")
    scenario = summary.get("scenario")
    if scenario is None:
        scenario = {}
    if not isinstance(scenario, dict):
        raise InputError(f"{where}: scenario: not an object (got {type(scenario).__name__})")
    for table, numbers in _SUMMARY_TABLES.items():
        value = scenario.get(table)
        if value is not None and not isinstance(value, dict):
            raise InputError(f"{where}: scenario.{table}: not an object ({value!r:.40})")
        for key in numbers:
            number = (value or {}).get(key)
            if number is not None and not _finite(number):
                raise InputError(f"{where}: scenario.{table}.{key}: not a finite number")
    for key in ("outcome", "controller"):
        if summary.get(key) is not None and not isinstance(summary[key], str):
            raise InputError(f"{where}: {key}: not a string")
    name = (scenario.get("controller") or {}).get("name")
    if name is not None and not isinstance(name, str):
        raise InputError(f"{where}: scenario.controller.name: not a string")
    _check_events(summary.get("events", []), where)
    return summary


def _check_events(events: Any, where: Path) -> None:
    if not isinstance(events, list):
        raise InputError(f"{where}: events: not a list")
    for k, event in enumerate(events):
        if not (isinstance(event, dict) and _finite(event.get("t"))):
            raise InputError(f"{where}: events[{k}]: not an object with a finite t")
        if not isinstance(event.get("event"), str):
            raise InputError(f"{where}: events[{k}].event: not a string")
    try:
        json.dumps(events, allow_nan=False)
    except (ValueError, TypeError):
        raise InputError(f"{where}: events: holds NaN or infinity") from None


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def read_runs(paths: list[Path]) -> tuple[list[Recording], list[str]]:
    """The recordings of ``paths`` (:func:`find_runs`), and why each unreadable one was skipped.

    A run directory named on the command line that cannot be read is refused (InputError);
    one found in a folder's listing is skipped, its one-line reason returned, so that one bad
    run does not hide the others.
    """
    recordings: list[Recording] = []
    skipped: list[str] = []
    for path in paths:
        for run in find_runs([path]):
            try:
                recordings.append(read_recording(run))
            except InputError as exc:
                if run == path:
                    raise
                skipped.append(str(exc))
    if not recordings:
        raise InputError(f"no readable run ({skipped[0]})" if skipped else "no run to view")
    return recordings, skipped


def find_runs(paths: list[Path]) -> list[Path]:
    """The run directories named by ``paths``: each is one, or a folder holding some.

    A folder without ``timeseries.parquet`` is searched three levels down (``runs/teleop/*``,
    a ``compare --save-runs`` output's ``runs/*/*``), its runs in name order; with nothing
    below, a folder holding ``summary.json`` is taken as a run directory (and refused by
    :func:`read_recording` for its missing parquet).

    Raises
    ------
    InputError
        If a path does not exist or holds no run directory.
    """
    found: list[Path] = []
    for path in paths:
        if not path.exists():
            raise InputError(f"{path}: no such directory")
        if not path.is_dir():
            raise InputError(f"{path}: not a directory (give a run directory)")
        below = [] if (path / TIMESERIES).exists() else _runs_below(path)
        if below:
            found.extend(below)
        elif any((path / name).exists() for name in RUN_FILES):
            found.append(path)
        else:
            raise InputError(
                f"{path}: no run directory here (none holds {TIMESERIES} and {SUMMARY})"
            )
    return found
