"""Recorded operator motion: the CSV format, its validation, replay and recording.

The format is one header line ``t,x,y,z`` then one sample per line: time [s] strictly
increasing, position [m] in the haptic device's frame. Replay interpolates linearly between
samples, which resamples a recording made at any rate to the control rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bimanual.errors import InputError
from bimanual.operator.source import Source, as_times, require
from bimanual.validation import read_text

HEADER = ("t", "x", "y", "z")


def _parse_row(cells: list[str], where: str) -> list[float]:
    """Parse one row's cells into four finite floats, or raise naming the column."""
    if len(cells) != len(HEADER):
        raise InputError(f"{where}: expected {len(HEADER)} columns (t,x,y,z), got {len(cells)}")
    row = []
    for name, cell in zip(HEADER, cells, strict=True):
        try:
            value = float(cell)
        except ValueError:
            raise InputError(f"{where}: column {name!r} is not a number: {cell!r}") from None
        if not math.isfinite(value):
            raise InputError(f"{where}: column {name!r} is not finite: {cell!r}")
        row.append(value)
    return row


def _check_header(cells: list[str], where: str) -> None:
    """Refuse a header that is not exactly ``t,x,y,z``, saying what is missing or extra."""
    if tuple(cells) == HEADER:
        return
    missing = [c for c in HEADER if c not in cells]
    extra = [c for c in cells if c not in HEADER]
    detail = []
    if missing:
        detail.append(f"missing {', '.join(missing)}")
    if extra:
        detail.append(f"extra {', '.join(repr(c) for c in extra)}")
    if not detail:
        detail.append(f"columns out of order: {','.join(cells)}")
    raise InputError(f"{where}: header must be t,x,y,z ({'; '.join(detail)})")


def read_csv(
    path: str | Path,
    workspace_half_m: np.ndarray | None = None,
    strict: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Read and validate an operator recording.

    Parameters
    ----------
    path : str or Path
        The CSV file (header ``t,x,y,z``; seconds, metres in the device frame).
    workspace_half_m : ndarray, optional
        Half sides of the device workspace [m], (3,). With ``strict``, a sample outside it is
        refused; otherwise it is left for the device map to clip and count.
    strict : bool
        Refuse samples outside the workspace.

    Returns
    -------
    t : ndarray (n,)
        Sample times [s] as written.
    p : ndarray (n, 3)
        Device-frame positions [m].

    Raises
    ------
    InputError
        On any malformed content, with a one-line message naming the file, line and problem.
    """
    path = Path(path)
    lines = read_text(path, "operator CSV").splitlines()
    if not lines or not lines[0].strip():
        raise InputError(f"{path}:1: empty file; expected the header t,x,y,z")
    _check_header([c.strip() for c in lines[0].split(",")], f"{path}:1")
    rows: list[list[float]] = []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        where = f"{path}:{number}"
        row = _parse_row([c.strip() for c in line.split(",")], where)
        if rows and not row[0] > rows[-1][0]:
            raise InputError(
                f"{where}: time {row[0]!r} s is not after the previous {rows[-1][0]!r} s"
            )
        if strict and workspace_half_m is not None and np.any(np.abs(row[1:]) > workspace_half_m):
            raise InputError(
                f"{where}: sample {tuple(row[1:])} m is outside the device workspace "
                f"+-{tuple(float(h) for h in workspace_half_m)} m (strict mode)"
            )
        rows.append(row)
    if len(rows) < 2:
        raise InputError(f"{path}: needs at least two samples, got {len(rows)}")
    data = np.array(rows)
    return data[:, 0], data[:, 1:]


@dataclass(frozen=True)
class CsvReplay:
    """Replay of a recorded file, resampled by linear interpolation.

    Time is taken relative to the first sample, so a recording that starts at any clock value
    replays from ``t = 0``; before the start and after the end the end samples are held.

    Parameters
    ----------
    path : str
        The CSV file (see :func:`read_csv`).
    """

    path: str
    _t: np.ndarray = field(init=False, repr=False, compare=False)
    _p: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t, p = read_csv(self.path)
        object.__setattr__(self, "_t", t - t[0])
        object.__setattr__(self, "_p", p)

    @property
    def duration_s(self) -> float:
        """Length of the recording [s]."""
        return float(self._t[-1])

    @property
    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """The recorded times [s] (from 0) and positions [m], as copies."""
        return self._t.copy(), self._p.copy()

    def positions(self, t: np.ndarray) -> np.ndarray:
        """Device-frame positions [m], ``(n, 3)``, interpolated at times ``t`` [s]."""
        tt = as_times(t)
        return np.column_stack([np.interp(tt, self._t, self._p[:, i]) for i in range(3)])


def sample_times(duration_s: float, rate_hz: float) -> np.ndarray:
    """Times ``k / rate_hz`` [s] from 0 up to and including ``duration_s`` (within 1e-9 s)."""
    require(rate_hz > 0.0, f"rate must be > 0 Hz, got {rate_hz}")
    n = math.floor(duration_s * rate_hz + 1e-9) + 1
    return np.arange(n) / rate_hz


def record_csv(source: Source, path: str | Path, rate_hz: float) -> int:
    """Sample ``source`` at ``rate_hz`` over its duration and write it as CSV.

    Returns
    -------
    int
        The number of samples written.
    """
    t = sample_times(source.duration_s, rate_hz)
    data = np.column_stack([t, source.positions(t)])
    np.savetxt(path, data, fmt="%.12g", delimiter=",", header=",".join(HEADER), comments="")
    return int(t.size)
