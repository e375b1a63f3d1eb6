r"""The range a rule base's crisp output can take: its floor and its maximum.

A gain scheduler maps each joint's :math:`|e|, |\dot e|` onto the rule base's input universes
and saturates them at the top (:func:`bimanual.fuzzy.scheduler.fuzzy_gains`):

.. math:: x_e = lo + (hi - lo) \min(|e| / e_s, 1)

so every input the controller can ever see is a point of the box
:math:`[lo_e, hi_e] \times [lo_{de}, hi_{de}]`, and the gains it can ever give are
:math:`K_{p0} + \Delta K^{max}_p\, y` for :math:`y` in the output's range over that box,

.. math:: y_{min} = \min_{x \in B} y(x), \qquad y_{max} = \max_{x \in B} y(x).

With centroid defuzzification on a bounded output universe neither is the universe's end:
the centroid of clipped sets that reach past the peak of the lowest (highest) set lies
inside the universe, whatever the inputs. Both extremes are found here from the system
itself, never assumed: the system is evaluated on a dense grid of the box (one compiled
batch), and the best grid points are refined by a bounded local search
(:func:`scipy.optimize.minimize`, Nelder-Mead inside the box).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from bimanual.errors import InputError
from bimanual.fuzzy.scheduler import SchedulerConfig, load_rule_base
from bimanual.fuzzy.system import FuzzySystem

#: Grid points per input of the first search (101 x 101 = 10,201 evaluations, one batch).
GRID_POINTS = 101
#: Grid points refined by the local search, per extreme.
REFINED_STARTS = 4


@dataclass(frozen=True)
class OutputRange:
    """The floor and the maximum of a 2-input system's crisp output over its input box.

    Attributes
    ----------
    y_min, y_max : float
        The smallest and the largest crisp output.
    at_min, at_max : tuple of float
        An input point (on the input universes) where each is reached.
    """

    y_min: float
    y_max: float
    at_min: tuple[float, float]
    at_max: tuple[float, float]


def output_range(
    system: FuzzySystem, grid_points: int = GRID_POINTS, output: int = 0
) -> OutputRange:
    """The floor and maximum of ``system``'s output ``output`` over its whole input box.

    Parameters
    ----------
    system : FuzzySystem
        A two-input system (the gain rule bases'); inputs outside a universe saturate to it.
    grid_points : int
        Points per input of the grid search (>= 2).
    output : int
        Which output.

    Returns
    -------
    OutputRange
        The extremes after refining the ``REFINED_STARTS`` best grid points of each.
    """
    if len(system.inputs) != 2:
        raise InputError(f"output_range needs a 2-input system, got {len(system.inputs)} inputs")
    if grid_points < 2:
        raise InputError(f"output_range: grid_points must be >= 2, got {grid_points}")
    bounds = [v.range for v in system.inputs]
    axes = [np.linspace(lo, hi, grid_points) for lo, hi in bounds]
    g0, g1 = np.meshgrid(*axes, indexing="ij")
    points = np.column_stack([g0.ravel(), g1.ravel()])
    y = system.evaluate(points)[:, output]

    def value(x: NDArray[np.float64]) -> float:
        inside = np.clip(x, [b[0] for b in bounds], [b[1] for b in bounds])
        return float(system.evaluate(inside[None, :])[0, output])

    low = _refine(value, points, y, bounds, sign=1.0)
    high = _refine(value, points, y, bounds, sign=-1.0)
    return OutputRange(low[1], high[1], low[0], high[0])


def _refine(
    value: Callable[[NDArray[np.float64]], float],
    points: NDArray[np.float64],
    y: NDArray[np.float64],
    bounds: list[tuple[float, float]],
    sign: float,
) -> tuple[tuple[float, float], float]:
    """The best of the grid's ``REFINED_STARTS`` best points of ``sign * y`` after a bounded
    Nelder-Mead search from each: ``(point, y)``."""
    order = np.argsort(sign * y)[:REFINED_STARTS]
    best_x, best_y = points[order[0]], float(y[order[0]])
    for i in order:
        found = optimize.minimize(
            lambda x: sign * value(x),
            points[i],
            method="Nelder-Mead",
            bounds=bounds,
            options={"xatol": 1e-9, "fatol": 1e-12, "maxiter": 2000},
        )
        candidate = sign * float(found.fun)
        if sign * candidate < sign * best_y:
            best_x, best_y = found.x, candidate
    return (float(best_x[0]), float(best_x[1])), best_y


@dataclass(frozen=True)
class GainRange:
    """The gains a fuzzy scheduler can give: the output range of each rule base.

    Attributes
    ----------
    dkp, dkd : OutputRange
        Of the dKp (Table III) and dKd (Table IV) rule bases; the gains are
        :math:`K_{p0} + \\Delta K^{max}_p y` with :math:`y \\in [y_{min}, y_{max}]`.
    """

    dkp: OutputRange
    dkd: OutputRange

    def as_dict(self) -> dict[str, dict[str, object]]:
        """As JSON values: each rule base's floor, maximum and where they are reached."""
        return {
            name: {"y_min": r.y_min, "y_max": r.y_max, "at_min": r.at_min, "at_max": r.at_max}
            for name, r in (("dkp", self.dkp), ("dkd", self.dkd))
        }


def gain_range(dkp: FuzzySystem, dkd: FuzzySystem) -> GainRange:
    """The output ranges of a scheduler's two rule bases (:func:`output_range` of each)."""
    return GainRange(output_range(dkp), output_range(dkd))


def scheduler_range(config: SchedulerConfig) -> GainRange:
    """The output ranges of the rule bases a ``[controller.fuzzy]`` table names, with its
    defuzzification."""
    return gain_range(
        load_rule_base(config.dkp_fis, config.defuzz), load_rule_base(config.dkd_fis, config.defuzz)
    )
