r"""The grasp's metrics: how far the follower's palm turns off facing the ball.

The squeeze's internal-force error is a built-in metric already (``rms_force_error_n``,
:math:`F - F_0` with :math:`F_0` the grasp's start, which every scenario's squeeze set point
is). This module adds the palm's orientation error against the facing direction, the tilt
:math:`\theta^f` the tick records (``palm_tilt_f``: the follower palm's normal off the line to
the leader's hand, :func:`bimanual.tick.step._palm_tilt`), as its RMS over a window:

.. math:: \sqrt{\frac1n \sum_k (\theta^f_k)^2}

Importing this module registers the metric (:func:`bimanual.metrics.descriptors.register`):
every later run's ``summary.json``, ``RunSummary`` and ``compare`` report then carry
``steady.rms_follower_palm_tilt_rad``. The package's ``__init__`` imports it, so every run
has it (after the built-in metrics of each window).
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
