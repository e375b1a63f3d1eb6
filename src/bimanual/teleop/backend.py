"""The simulation as the teleoperation loop sees it: a small protocol, nothing more.

The live loop depends only on :class:`LiveBackend`; the compiled simulation
(``bimanual.sim.live.LiveSession``) implements it, and :func:`open_backend` builds one from a
scenario file.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from bimanual.errors import InputError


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
    """

    dt: float
    controllers: tuple[str, ...]
    controller: str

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

    def save(self, out_dir: Path) -> Path:
        """Write a run directory like ``bimanual simulate``'s and return its path."""


def open_backend(scenario: Path, controller: str | None) -> LiveBackend:
    """Load ``scenario`` and open the compiled simulation's live session on it.

    Raises
    ------
    InputError
        If the scenario is bad; :class:`SimulationMissingError` if this build has no live session.
    """
    try:
        live = importlib.import_module("bimanual.sim.live")
        scenario_module = importlib.import_module("bimanual.sim.scenario")
    except ModuleNotFoundError as exc:
        if not (exc.name or "").startswith("bimanual.sim"):
            raise
        raise SimulationMissingError(f"the live simulation is not available ({exc})") from exc
    session: LiveBackend = live.LiveSession(
        scenario_module.load_scenario(scenario), controller=controller
    )
    return session


class SimulationMissingError(InputError):
    """This build has no ``bimanual.sim.live`` (the compiled simulation's live session)."""
