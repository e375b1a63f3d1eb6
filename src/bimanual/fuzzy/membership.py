"""Membership functions: Gaussian (Eq. 18), triangular and trapezoidal.

A membership function is named by its MATLAB type and carries MATLAB's parameter order:

- ``gaussmf``, ``(sigma, c)``: :math:`\\mu(x) = \\exp(-(x - c)^2 / (2\\sigma^2))`, Eq. (18);
- ``trimf``, ``(a, b, c)``: 0 at ``a``, 1 at ``b``, 0 at ``c``, linear between;
- ``trapmf``, ``(a, b, c, d)``: 0 at ``a``, 1 on ``[b, c]``, 0 at ``d``, linear between.

For compiled evaluation every set becomes a row of four floats and a kind code: a Gaussian
stores ``(c, sigma, 1/(2 sigma^2), 1/(sigma sqrt 2))`` (the last two spare a division in the
inner loop); a triangle is stored as the trapezoid ``(a, b, b, c)``, so one linear kernel
serves both.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bimanual._jit import inline_kernel
from bimanual.errors import InputError

GAUSS = 0
TRAP = 1

N_PARAMS = {"gaussmf": 2, "trimf": 3, "trapmf": 4}


@dataclass(frozen=True)
class MembershipFunction:
    """A named fuzzy set over one variable.

    Parameters
    ----------
    name : str
        The linguistic label (``"ZO"``, ``"S"``, ...).
    kind : str
        ``"gaussmf"``, ``"trimf"`` or ``"trapmf"``.
    params : tuple of float
        MATLAB's parameter order for ``kind`` (see the module docstring).
    """

    name: str
    kind: str
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        if self.kind not in N_PARAMS:
            raise InputError(
                f"membership function {self.name!r}: unknown type {self.kind!r} "
                f"(known: {', '.join(N_PARAMS)})"
            )
        p = tuple(float(v) for v in self.params)
        object.__setattr__(self, "params", p)
        if len(p) != N_PARAMS[self.kind]:
            raise InputError(
                f"membership function {self.name!r}: {self.kind} takes "
                f"{N_PARAMS[self.kind]} parameters, got {len(p)}"
            )
        if not all(math.isfinite(v) for v in p):
            raise InputError(f"membership function {self.name!r}: parameters must be finite")
        # 1/(2 sigma^2) is precomputed: a sigma whose square underflows to 0 would divide by
        # zero, so the square must be a normal float (sigma >= ~1.5e-154).
        if self.kind == "gaussmf" and not 2.0 * p[0] * p[0] >= sys.float_info.min:
            raise InputError(
                f"membership function {self.name!r}: gaussmf sigma must be > 0 with a "
                f"representable square (>= 1e-150), got {p[0]!r}"
            )
        if self.kind != "gaussmf" and (list(p) != sorted(p) or p[0] == p[-1]):
            raise InputError(
                f"membership function {self.name!r}: {self.kind} parameters must be "
                "non-decreasing with a < last"
            )

    @property
    def centre(self) -> float:
        """The set's centre for centre-of-sets (Eq. 21): the peak, or the plateau's middle."""
        p = self.params
        if self.kind == "gaussmf":
            return p[1]
        if self.kind == "trimf":
            return p[1]
        return 0.5 * (p[1] + p[2])

    def compiled_row(self) -> tuple[int, tuple[float, float, float, float]]:
        """Kind code and the four floats of the compiled form (module docstring)."""
        p = self.params
        if self.kind == "gaussmf":
            sigma, c = p
            return GAUSS, (c, sigma, 1.0 / (2.0 * sigma * sigma), 1.0 / (sigma * math.sqrt(2.0)))
        if self.kind == "trimf":
            return TRAP, (p[0], p[1], p[1], p[2])
        return TRAP, (p[0], p[1], p[2], p[3])


@inline_kernel
def trap_value(a: float, b: float, c: float, d: float, x: float) -> float:
    """Trapezoid (or triangle, ``b == c``) membership at ``x``; vertical edges allowed."""
    if x < a or x > d:
        return 0.0
    if x < b:
        return (x - a) / (b - a)
    if x > c:
        return (d - x) / (d - c)
    return 1.0


@inline_kernel
def mf_value(kind: int, pars: NDArray[np.float64], j: int, x: float) -> float:
    """Membership of ``x`` in compiled set ``j`` (kind ``kind``, parameter row ``pars[j]``).

    The row index is passed rather than a row view: a view costs a reference count per call.
    """
    if kind == GAUSS:
        dx = x - pars[j, 0]
        return math.exp(-dx * dx * pars[j, 2])
    return trap_value(pars[j, 0], pars[j, 1], pars[j, 2], pars[j, 3], x)
