"""A MuJoCo run's results: the analytic backend's :class:`Results`, plus the engine's own.

:class:`EngineResults` is a :class:`~bimanual.sim.results.Results` (the same columns, metrics,
``timeseries.parquet`` and ``summary.json``, so ``compare``'s and the report's readers take
it as they are), whose summary also names the backend and the engine's settings, and which
keeps the signals only the engine has (:data:`ENGINE_SIGNALS`), written as ``engine.parquet``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.metrics import grasp
from bimanual.metrics.offline import STARTUP_S
from bimanual.rundir import RunDir
from bimanual.sim.results import Results
from bimanual.tick.step import signal_slices

#: The engine's own recorded signals: (name, width), one row per instant as the analytic ones.
ENGINE_SIGNALS: tuple[tuple[str, int], ...] = (
    ("ball", 3),  # [m] ball centre, root frame
    ("penetration_l", 1),  # [m] the ball's deepest penetration into the leader's palm
    ("penetration_f", 1),  # [m] ... into the follower's palm
    ("squeeze", 1),  # [m] their sum: the ball's compression in the engine
    ("normal_force_l", 1),  # [N] normal force on the leader's palm
    ("normal_force_f", 1),  # [N] normal force on the follower's palm
    ("friction_force_l", 1),  # [N] friction force on the leader's palm (magnitude)
    ("friction_force_f", 1),  # [N] ... on the follower's palm
    ("tau_l", 7),  # [N m] the leader servo's torque
    ("q_c", 7),  # [rad] the leader's IK command
)

#: The backend's name, as summaries record it.
BACKEND = "mujoco"


def engine_columns() -> dict[str, slice]:
    """Column slice of every engine signal in a row of :attr:`EngineResults.extra`."""
    return signal_slices(ENGINE_SIGNALS)


@dataclass
class EngineResults(Results):
    """A MuJoCo run (see the module docstring).

    Attributes
    ----------
    engine : MujocoTable
        The engine's settings.
    extra : ndarray (n_rows, n_engine_columns)
        The :data:`ENGINE_SIGNALS`, row for row with ``data``.
    contact_inverse_inertia : float
        The palm contacts' inverse inertia A that their solref was computed with [1/kg].
    """

    engine: MujocoTable = field(default_factory=lambda: MujocoTable.model_validate({}))
    extra: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    contact_inverse_inertia: float = 0.0

    def engine_signal(self, name: str) -> np.ndarray:
        """An engine signal by name (a column for width 1)."""
        sl = engine_columns()[name]
        block = self.extra[:, sl]
        return block[:, 0] if sl.stop - sl.start == 1 else block

    def ball_slip(self) -> np.ndarray:
        """The ball's displacement relative to the hands' midpoint since the start [m] (n,).

        The hands carry the ball; this is how far it has slipped or rolled between them
        (:func:`bimanual.metrics.grasp.ball_slip`).
        """
        return grasp.ball_slip(self.engine_signal("ball"), self["hand_l"], self["hand_f"])

    def flat_metrics(self) -> dict[str, float | None]:
        """The analytic metrics, with the ball's slip (``<window>.max_ball_slip_m``, NaN on
        a recording alone) measured on the engine's ball (:func:`bimanual.metrics.grasp.
        slip_windows`), null where not finite."""
        flat = super().flat_metrics()
        slip = grasp.slip_windows(self.ball_slip(), self["t"], self.scenario.dt, STARTUP_S)
        flat.update({k: float(v) if np.isfinite(v) else None for k, v in slip.items()})
        return flat

    def summary(self) -> dict[str, Any]:
        """The analytic summary, with the backend, its settings and the ball's own metrics."""
        squeeze = self.engine_signal("squeeze")
        return {
            "backend": BACKEND,
            **super().summary(),
            "engine": self.engine.model_dump(mode="json"),
            "engine_metrics": {
                "ball_slip_max_m": float(np.max(self.ball_slip())),
                "squeeze_min_m": float(np.min(squeeze)),
                "squeeze_max_m": float(np.max(squeeze)),
                "friction_force_f_max_n": float(np.max(self.engine_signal("friction_force_f"))),
                "contact_inverse_inertia_per_kg": self.contact_inverse_inertia,
            },
        }

    def extra_files(self, run: RunDir) -> None:
        """``engine.parquet``: the engine's own signals, before the summary."""
        names: list[str] = []
        for name, width in ENGINE_SIGNALS:
            names += [name] if width == 1 else [f"{name}_{i}" for i in range(width)]
        table = pa.table({n: pa.array(self.extra[:, i]) for i, n in enumerate(names)})
        table = table.replace_schema_metadata({"bimanual.run_id": run.run_id})
        run.write("engine.parquet", lambda p: pq.write_table(table, p, compression="zstd"))
