"""The device trace of a live session, written in the replay CSV format ``t,x,y,z``.

The format is the operator-replay format (issue #3): a header ``t,x,y,z``, then one row per
control period, time in seconds from the session's reset and the device position in metres in
the haptic device frame. Replaying it offline through ``bimanual simulate --operator FILE``
drives the leader with exactly the commands the live leader saw (after the safety filter).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bimanual.teleop.safety import Vec3


class DeviceTrace:
    """Filtered device positions, one row per control period since the last reset.

    Parameters
    ----------
    dt : float
        Control period [s]; row ``k`` is at ``t = k dt``.
    """

    def __init__(self, dt: float, capacity: int = 65536) -> None:
        self.dt = dt
        self._rows = np.empty((capacity, 3))
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def clear(self) -> None:
        """Forget every row (the session was reset)."""
        self._n = 0

    def extend(self, position: Vec3, n_ticks: int) -> None:
        """Append ``n_ticks`` rows holding ``position`` [m]."""
        while self._n + n_ticks > self._rows.shape[0]:
            self._rows = np.concatenate([self._rows, np.empty_like(self._rows)])
        self._rows[self._n : self._n + n_ticks] = position
        self._n += n_ticks

    def positions(self) -> np.ndarray:
        """A copy of the rows, shape (n, 3) [m]."""
        return self._rows[: self._n].copy()

    def write_csv(self, path: Path) -> Path:
        """Write the trace as ``t,x,y,z`` with full float precision and return ``path``."""
        t = np.arange(self._n) * self.dt
        table = np.column_stack([t, self._rows[: self._n]])
        np.savetxt(path, table, delimiter=",", header="t,x,y,z", comments="", fmt="%.17g")
        return path
