"""The compiled simulation as a live backend: the adapter between teleoperation and ``sim``.

The one module of :mod:`bimanual.teleop` that imports :mod:`bimanual.sim` and
:mod:`bimanual.backends` (an import contract in ``pyproject.toml`` holds the others to
:class:`~bimanual.teleop.backend.LiveBackend`), so that the page, the server, the session and
the devices run as well against a fake backend, or on either plant.
"""

from __future__ import annotations

from pathlib import Path

from bimanual.errors import InputError
from bimanual.scenario.loading import load_scenario
from bimanual.sim.live import LiveSimulation
from bimanual.teleop.backend import LiveBackend

#: The plants a live session runs on.
BACKENDS = ("analytic", "mujoco")


def open_backend(
    scenario: Path, controller: str | None, backend: str = "analytic", engine: Path | None = None
) -> LiveBackend:
    """Load ``scenario`` and open a live simulation of it on ``backend``'s plant.

    Parameters
    ----------
    scenario : Path
        A scenario file (TOML).
    controller : str or None
        A registered follower controller; None keeps the scenario's.
    backend : str
        ``"analytic"`` (:class:`~bimanual.sim.live.LiveSimulation`) or ``"mujoco"``
        (:class:`~bimanual.backends.mujoco.live.LiveEngine`, the ``[mujoco]`` extra).
    engine : Path or None
        The MuJoCo engine file (``backend="mujoco"`` only; the shipped one if None).

    Returns
    -------
    LiveBackend
        The live simulation at the scenario's initial state.

    Raises
    ------
    InputError
        If the scenario file, the controller, the backend or the engine file is bad (the
        message names the key).
    """
    if backend not in BACKENDS:
        raise InputError(f"--backend: unknown backend {backend!r} (known: {', '.join(BACKENDS)})")
    if backend == "analytic":
        if engine is not None:
            raise InputError("--engine: the MuJoCo backend's option (with --backend mujoco)")
        live: LiveBackend = LiveSimulation(load_scenario(scenario), controller=controller)
        return live
    from bimanual.backends.mujoco import load_engine_config
    from bimanual.backends.mujoco.closed_loop import check_supported
    from bimanual.backends.mujoco.library import mujoco

    mujoco()  # the extra's one-line error first
    config = load_engine_config(engine)
    loaded = load_scenario(scenario)
    loaded = loaded if controller is None else loaded.with_controller(controller)
    check_supported(loaded)
    from bimanual.backends.mujoco.live import LiveEngine

    live = LiveEngine(loaded, config)
    return live
