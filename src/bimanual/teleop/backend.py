"""The simulation as the teleoperation loop sees it: a small protocol, nothing more.

The live loop depends only on :class:`LiveBackend`; the compiled simulation
(:class:`bimanual.sim.live.LiveSimulation`) implements it, and
:func:`bimanual.teleop.simulation.open_backend` opens one on a scenario file. Tests drive the
loop with fakes that honour the same protocol (``tests/teleop/fakes.py``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol

import numpy as np

from bimanual.rundir import RunDir


class LiveBackend(Protocol):
    """A simulation stepped one control period at a time by a live device.

    Attributes
    ----------
    dt : float
        Control period [s] (0.001 for the paper scenario).
    controllers : tuple of str
        Names of the follower controllers the user can switch between.
    controller : str
        The follower controller in use.
    recording : bool
        Keep every tick for :meth:`save` (set by a recording session); otherwise only a
        bounded ring of the latest ones, so memory stays flat.
    """

    dt: float
    controllers: tuple[str, ...]
    recording: bool

    @property
    def controller(self) -> str:
        """The follower controller in use (read-only: :meth:`set_controller` changes it)."""

    def reset(self) -> None:
        """Return to the scenario's initial state."""

    def set_controller(self, name: str) -> None:
        """Switch the follower's controller by name."""

    def step(self, device_position: np.ndarray, n_ticks: int = 1) -> None:
        """Advance ``n_ticks`` periods with the device at ``device_position`` (3,) [m].

        The position is in the haptic device frame, already through the safety filter; the
        backend applies the scenario's device map.
        """

    def hold(self, n_ticks: int = 1) -> None:
        """Advance ``n_ticks`` periods with the leader holding its last target."""

    def snapshot(self) -> dict[str, Any]:
        """Return the JSON-ready state (time, arms, ball, forces, gains, outcome)."""

    def flag_input_lost(self) -> None:
        """Record the ``input_lost`` event at the current time."""

    def save(self, out: RunDir) -> Path:
        """Write a run directory like ``bimanual simulate``'s into ``out`` (its summary
        last) and return its path."""
