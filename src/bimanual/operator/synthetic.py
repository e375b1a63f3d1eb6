"""Synthetic operators: the paper's back-and-forth motion and a human-like operator model.

Both are pure functions of time in the haptic device's frame [m]; the human-like one draws
its whole schedule (targets, reach and dwell times, tremor) from its seed at construction, so
a seed is one operator and two sources with the same seed agree exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bimanual.operator.source import as_times, require


@dataclass(frozen=True)
class BackAndForth:
    """The paper's operator motion: back and forth along the device's Y axis (Fig. 5, 7).

    .. math:: p(t) = (0,\\; A \\sin(2 \\pi t / T),\\; 0), \\qquad 0 \\le t \\le t_f

    and the last position is held after ``t_f``. The paper gives no amplitude or period
    (SPEC section 6); they are parameters.

    Parameters
    ----------
    amplitude : float
        ``A`` [m] in the device frame; the Falcon's workspace is about +-0.05 m per axis.
    period : float
        ``T`` [s], one full back-and-forth.
    duration : float
        ``t_f`` [s].
    """

    amplitude: float = 0.03
    period: float = 4.0
    duration: float = 10.0

    def __post_init__(self) -> None:
        require(
            self.amplitude >= 0.0, f"back-and-forth: amplitude must be >= 0 m, got {self.amplitude}"
        )
        require(self.period > 0.0, f"back-and-forth: period must be > 0 s, got {self.period}")
        require(self.duration > 0.0, f"back-and-forth: duration must be > 0 s, got {self.duration}")

    @property
    def duration_s(self) -> float:
        """Length of the motion [s]."""
        return self.duration

    def positions(self, t: np.ndarray) -> np.ndarray:
        """Device-frame positions [m], ``(n, 3)``, at times ``t`` [s]."""
        tt = np.clip(as_times(t), 0.0, self.duration)
        out = np.zeros((tt.size, 3))
        out[:, 1] = self.amplitude * np.sin(2.0 * math.pi * tt / self.period)
        return out


def minimum_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile on ``s`` in [0, 1]: :math:`10 s^3 - 15 s^4 + 6 s^5`.

    The point-to-point hand path that minimises integrated squared jerk, with zero velocity
    and acceleration at both ends (Flash & Hogan, J. Neurosci. 5(7), 1985).
    """
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


@dataclass(frozen=True)
class HumanOperator:
    """A human-like operator: minimum-jerk reaches between random targets, dwells, tremor.

    Starting at the device origin, the hand dwells, reaches a target drawn uniformly in the box
    ``+-extent`` per axis along a minimum-jerk path, dwells again, and so on until
    ``duration``. Physiological tremor (8-12 Hz, sub-millimetre; Elble & Koller, *Tremor*,
    1990) is added as a sum of ``tremor_components`` sinusoids per axis with random frequencies
    in ``[tremor_min_hz, tremor_max_hz]`` and random phases, each of amplitude
    ``tremor_amplitude / tremor_components``, so the tremor never exceeds ``tremor_amplitude``.

    Parameters
    ----------
    seed : int
        Seed of the whole schedule: each seed is a different operator.
    duration : float
        Length of the motion [s].
    extent : float
        Half side of the box the targets are drawn in [m] (device frame).
    reach_min, reach_max : float
        Range of one reach's duration [s]; a few-centimetre human reach takes 0.4-1.2 s.
    dwell_min, dwell_max : float
        Range of the pause between reaches [s].
    tremor_amplitude : float
        Upper bound of the tremor per axis [m].
    tremor_min_hz, tremor_max_hz : float
        Band of the tremor frequencies [Hz].
    tremor_components : int
        Number of sinusoids per axis.
    """

    seed: int = 0
    duration: float = 20.0
    extent: float = 0.03
    reach_min: float = 0.4
    reach_max: float = 1.2
    dwell_min: float = 0.1
    dwell_max: float = 0.8
    tremor_amplitude: float = 2e-4
    tremor_min_hz: float = 8.0
    tremor_max_hz: float = 12.0
    tremor_components: int = 3
    _plan: dict[str, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        require(self.duration > 0.0, f"human: duration must be > 0 s, got {self.duration}")
        require(self.extent > 0.0, f"human: extent must be > 0 m, got {self.extent}")
        require(
            0.0 < self.reach_min <= self.reach_max,
            f"human: need 0 < reach_min <= reach_max, got {self.reach_min}, {self.reach_max}",
        )
        require(
            0.0 <= self.dwell_min <= self.dwell_max,
            f"human: need 0 <= dwell_min <= dwell_max, got {self.dwell_min}, {self.dwell_max}",
        )
        require(
            self.tremor_amplitude >= 0.0,
            f"human: tremor_amplitude must be >= 0 m, got {self.tremor_amplitude}",
        )
        require(
            0.0 < self.tremor_min_hz <= self.tremor_max_hz,
            "human: need 0 < tremor_min_hz <= tremor_max_hz, "
            f"got {self.tremor_min_hz}, {self.tremor_max_hz}",
        )
        require(
            self.tremor_components >= 1,
            f"human: tremor_components must be >= 1, got {self.tremor_components}",
        )
        object.__setattr__(self, "_plan", self._draw_plan())

    def _draw_plan(self) -> dict[str, np.ndarray]:
        """Draw the reach schedule and the tremor from the seed."""
        rng = np.random.default_rng(self.seed)
        starts, lengths, points = [], [], [np.zeros(3)]
        t = rng.uniform(self.dwell_min, self.dwell_max)
        while t < self.duration:
            reach = rng.uniform(self.reach_min, self.reach_max)
            starts.append(t)
            lengths.append(reach)
            points.append(rng.uniform(-self.extent, self.extent, size=3))
            t += reach + rng.uniform(self.dwell_min, self.dwell_max)
        shape = (self.tremor_components, 3)
        return {
            "starts": np.array(starts),
            "lengths": np.array(lengths),
            "points": np.array(points),
            "freq": rng.uniform(self.tremor_min_hz, self.tremor_max_hz, size=shape),
            "phase": rng.uniform(0.0, 2.0 * math.pi, size=shape),
        }

    @property
    def duration_s(self) -> float:
        """Length of the motion [s]."""
        return self.duration

    def reaches(self) -> np.ndarray:
        """The reach targets [m], ``(m + 1, 3)``, starting with the device origin."""
        return self._plan["points"].copy()

    def tremor(self, t: np.ndarray) -> np.ndarray:
        """The tremor part of the motion [m], ``(n, 3)``, at times ``t`` [s]."""
        tt = np.clip(as_times(t), 0.0, self.duration)
        plan = self._plan
        angle = 2.0 * math.pi * tt[:, None, None] * plan["freq"][None] + plan["phase"][None]
        return (self.tremor_amplitude / self.tremor_components) * np.sin(angle).sum(axis=1)

    def positions(self, t: np.ndarray) -> np.ndarray:
        """Device-frame positions [m], ``(n, 3)``, at times ``t`` [s]."""
        tt = np.clip(as_times(t), 0.0, self.duration)
        plan = self._plan
        out = np.zeros((tt.size, 3))
        if plan["starts"].size:
            i = np.searchsorted(plan["starts"], tt, side="right") - 1
            moving = i >= 0
            k = i[moving]
            s = np.clip((tt[moving] - plan["starts"][k]) / plan["lengths"][k], 0.0, 1.0)
            a, b = plan["points"][k], plan["points"][k + 1]
            out[moving] = a + (b - a) * minimum_jerk(s)[:, None]
        return out + self.tremor(tt)
