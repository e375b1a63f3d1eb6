r"""The grasp's metrics: how far the follower's palm turns off facing the ball, and how far
the ball slips on the palms (contact physics only).

The squeeze's internal-force error is a built-in metric already (``rms_force_error_n``,
:math:`F - F_0` with :math:`F_0` the grasp's start, which every scenario's squeeze set point
is). This module adds the palm's orientation error against the facing direction, the tilt
:math:`\theta^f` the tick records (``palm_tilt_f``: the follower palm's normal off the line to
the leader's hand, :func:`bimanual.tick.step._palm_tilt`), as its RMS over a window:

.. math:: \sqrt{\frac1n \sum_k (\theta^f_k)^2}

The ball's slip on the palms, :math:`s_k`, is the displacement of the ball's centre
:math:`b_k` relative to the hands' midpoint since the start of the run,

.. math:: r_k = b_k - \tfrac12 (X^l_k + X^f_k), \qquad s_k = \lVert r_k - r_0 \rVert,
          \qquad \max_k s_k \text{ over a window}

(:func:`ball_slip`; how far the ball has slid or rolled between the hands). Only a plant that
moves the ball itself has it: the MuJoCo backend records :math:`b_k` (its ``ball`` signal) and
fills the metric's windows (:meth:`bimanual.backends.mujoco.results.EngineResults.
flat_metrics`, with :func:`slip_windows`). The analytic plant holds the ball between the palms
by construction (no ball state of its own), so there the metric is NaN (null in
``summary.json``, absent from ``compare``'s pairs), not a zero it did not measure.

Importing this module registers the metrics (:func:`bimanual.metrics.descriptors.register`):
every later run's ``summary.json``, ``RunSummary`` and ``compare`` report then carry
``steady.rms_follower_palm_tilt_rad`` and ``steady.max_ball_slip_m``. The package's
``__init__`` imports it, so every run has them (after the built-in metrics of each window).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from bimanual.metrics import descriptors
from bimanual.tick.step import signal_slices

_TILT = signal_slices()["palm_tilt_f"].start
NAME = "rms_follower_palm_tilt_rad"


def rms_follower_palm_tilt(data: NDArray[np.float64], rows: NDArray[np.bool_], dt: float) -> float:
    r""":math:`\sqrt{\frac1n \sum_k (\theta^f_k)^2}` over the window's rows (NaN if none or
    not finite). ``dt`` is unused: a tilt has no rate."""
    x = data[rows, _TILT]
    return float(np.sqrt(np.mean(x * x))) if x.size and np.all(np.isfinite(x)) else math.nan


class RmsFollowerPalmTilt:
    """:func:`rms_follower_palm_tilt`, chunk by chunk."""

    def __init__(self, dt: float) -> None:
        self.sum, self.n, self.ok = 0.0, 0, True

    def add(self, block: NDArray[np.float64], keep: NDArray[np.bool_]) -> None:
        x = block[keep, _TILT]
        self.ok &= bool(np.all(np.isfinite(x)))
        self.sum += float(np.sum(x * x))
        self.n += x.size

    def value(self) -> float:
        return math.sqrt(self.sum / self.n) if self.n and self.ok else math.nan


METRIC = descriptors.register(
    descriptors.Metric(
        NAME, "rad", r"\sqrt{\frac1n \sum_k (\theta^f_k)^2}",
        "follower palm's tilt off facing the ball, RMS", kernel=rms_follower_palm_tilt,
        running=RmsFollowerPalmTilt, headline=("steady",),
    )
)  # fmt: skip


SLIP = "max_ball_slip_m"


def ball_slip(
    ball: NDArray[np.float64], hand_l: NDArray[np.float64], hand_f: NDArray[np.float64]
) -> NDArray[np.float64]:
    r""":math:`s_k = \lVert r_k - r_0 \rVert`, :math:`r_k = b_k - (X^l_k + X^f_k) / 2` [m],
    (n,), from the ball's centre and the hands' positions, each (n, 3) in one frame."""
    rel = ball - 0.5 * (hand_l + hand_f)
    return np.asarray(np.linalg.norm(rel - rel[:1], axis=1))


def max_slip(slip: NDArray[np.float64], rows: NDArray[np.bool_]) -> float:
    r""":math:`\max_k s_k` over the window's rows (NaN if none or not finite)."""
    x = slip[rows]
    return float(np.max(x)) if x.size and np.all(np.isfinite(x)) else math.nan


def slip_windows(
    slip: NDArray[np.float64], t: NDArray[np.float64], dt: float, startup_s: float
) -> dict[str, float]:
    r""":func:`max_slip` over each window of the metric, ``<window>.max_ball_slip_m``: the
    windows of :func:`bimanual.metrics.offline.run_metrics` (the start-up one the rows with
    :math:`t < T_s - \Delta t / 2`, the steady one the rest)."""
    early = t < startup_s - 0.5 * dt
    rows = {"all": np.ones_like(early), "startup": early, "steady": ~early}
    return {f"{w}.{SLIP}": max_slip(slip, rows[w]) for w in SLIP_METRIC.windows}


def no_ball_of_its_own(data: NDArray[np.float64], rows: NDArray[np.bool_], dt: float) -> float:
    """The slip on a recording alone: NaN (the analytic plant does not move the ball; the
    MuJoCo backend fills the value from its own ball, :func:`slip_windows`)."""
    return math.nan


class NoBallOfItsOwn:
    """:func:`no_ball_of_its_own`, chunk by chunk: NaN (a streamed run is analytic)."""

    def __init__(self, dt: float) -> None:
        pass

    def add(self, block: NDArray[np.float64], keep: NDArray[np.bool_]) -> None:
        pass

    def value(self) -> float:
        return math.nan


SLIP_METRIC = descriptors.register(
    descriptors.Metric(
        SLIP, "m", r"\max_k \lVert r_k - r_0 \rVert, r_k = b_k - (X^l_k + X^f_k) / 2",
        "ball's slip on the palms since the start, largest (MuJoCo only)",
        kernel=no_ball_of_its_own, running=NoBallOfItsOwn, headline=("steady",), reported=False,
    )
)  # fmt: skip
