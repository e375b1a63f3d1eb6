"""Damped least-squares pseudo-inverse of the 3x7 linear Jacobian, without LAPACK.

.. math:: \\dot q = J_v^{\\#} \\dot X = J_v^T (J_v J_v^T + \\lambda^2 I_3)^{-1} \\dot X

with the damping rule of Nakamura & Hanafusa (J. Dyn. Syst. Meas. Control 108, 1986) and
Chiaverini (IEEE Trans. Robot. Autom. 13(3), 1997): no damping while the smallest singular
value :math:`\\sigma_{min}` of :math:`J_v` is above a threshold :math:`\\varepsilon`, and

.. math:: \\lambda^2 = \\left(1 - (\\sigma_{min} / \\varepsilon)^2\\right) \\lambda_{max}^2

below it, so the solution is the exact pseudo-inverse (paper Eq. 6) away from singularities
and its joint speed stays bounded (by about :math:`|\\dot X| / (2 \\lambda_{max})`) at them.
The 3x3 system is small enough to solve by its adjugate; everything writes into caller arrays
(:func:`pinv_velocity` takes a :class:`DlsScratch` from :func:`dls_scratch`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from bimanual._jit import compiled, kernel


@kernel
def gram_into(J: np.ndarray, G: np.ndarray) -> None:
    """``G = J J^T`` for ``J`` (3, n), written into ``G`` (3, 3)."""
    n = J.shape[1]
    for r in range(3):
        for c in range(r, 3):
            s = 0.0
            for k in range(n):
                s += J[r, k] * J[c, k]
            G[r, c] = s
            G[c, r] = s


@kernel
def min_eig_sym3(G: np.ndarray) -> float:
    """Smallest eigenvalue of a symmetric 3x3 matrix, closed form (Smith, CACM 4(4), 1961).

    With :math:`m = \\operatorname{tr} G / 3`, :math:`B = (G - m I) / p` and
    :math:`p^2 = \\lVert G - m I \\rVert_F^2 / 6`, the eigenvalues are
    :math:`m + 2 p \\cos(\\phi + 2 \\pi k / 3)`, :math:`\\phi = \\arccos(\\det B / 2) / 3`.
    """
    m = (G[0, 0] + G[1, 1] + G[2, 2]) / 3.0
    a, b, c = G[0, 0] - m, G[1, 1] - m, G[2, 2] - m
    off = G[0, 1] ** 2 + G[0, 2] ** 2 + G[1, 2] ** 2
    p2 = (a * a + b * b + c * c + 2.0 * off) / 6.0
    if p2 <= 0.0:
        return m
    p = math.sqrt(p2)
    det = (
        a * (b * c - G[1, 2] ** 2)
        - G[0, 1] * (G[0, 1] * c - G[1, 2] * G[0, 2])
        + G[0, 2] * (G[0, 1] * G[1, 2] - b * G[0, 2])
    ) / (p2 * p)
    half = min(1.0, max(-1.0, det / 2.0))
    phi = math.acos(half) / 3.0
    return m + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)


@kernel
def damping_sq(G: np.ndarray, damping_max: float, sigma_threshold: float) -> float:
    """:math:`\\lambda^2` of the damping rule from ``G = J_v J_v^T`` (module docstring)."""
    sigma_sq = max(min_eig_sym3(G), 0.0)
    eps_sq = sigma_threshold * sigma_threshold
    if sigma_sq >= eps_sq:
        return 0.0
    return (1.0 - sigma_sq / eps_sq) * damping_max * damping_max


@kernel
def solve_sym3_into(G: np.ndarray, v: np.ndarray, out: np.ndarray) -> bool:
    """Solve ``G out = v`` for symmetric 3x3 ``G`` by its adjugate; False if ``G`` is singular."""
    c00 = G[1, 1] * G[2, 2] - G[1, 2] * G[1, 2]
    c01 = G[0, 2] * G[1, 2] - G[0, 1] * G[2, 2]
    c02 = G[0, 1] * G[1, 2] - G[0, 2] * G[1, 1]
    c11 = G[0, 0] * G[2, 2] - G[0, 2] * G[0, 2]
    c12 = G[0, 1] * G[0, 2] - G[0, 0] * G[1, 2]
    c22 = G[0, 0] * G[1, 1] - G[0, 1] * G[0, 1]
    det = G[0, 0] * c00 + G[0, 1] * c01 + G[0, 2] * c02
    if det == 0.0 or not math.isfinite(det):
        return False
    out[0] = (c00 * v[0] + c01 * v[1] + c02 * v[2]) / det
    out[1] = (c01 * v[0] + c11 * v[1] + c12 * v[2]) / det
    out[2] = (c02 * v[0] + c12 * v[1] + c22 * v[2]) / det
    return True


@kernel
def dls_into(
    J: np.ndarray, xdot: np.ndarray, lam_sq: float, G: np.ndarray, w: np.ndarray, out: np.ndarray
) -> bool:
    """``out = J^T (J J^T + lam_sq I)^{-1} xdot`` using scratch ``G`` (3, 3) and ``w`` (3,).

    Returns False (``out`` set to NaN) when the system is singular, so a caller cannot miss it.
    """
    gram_into(J, G)
    for i in range(3):
        G[i, i] += lam_sq
    ok = solve_sym3_into(G, xdot, w)
    for k in range(J.shape[1]):
        out[k] = (J[0, k] * w[0] + J[1, k] * w[1] + J[2, k] * w[2]) if ok else np.nan
    return ok


class DlsScratch(NamedTuple):
    """Scratch arrays of :func:`pinv_velocity`, allocated once by :func:`dls_scratch`."""

    G: np.ndarray  # (3, 3) J_v J_v^T (+ lambda^2 I)
    w: np.ndarray  # (3,) (J_v J_v^T + lambda^2 I)^-1 xdot


@compiled
def dls_scratch() -> DlsScratch:
    """Allocate a :class:`DlsScratch`."""
    return DlsScratch(G=np.empty((3, 3)), w=np.empty(3))


@kernel
def pinv_velocity(
    J_v: np.ndarray,
    xdot: np.ndarray,
    damping_max: float,
    sigma_threshold: float,
    scr: DlsScratch,
    out: np.ndarray,
) -> float:
    """Damped least-squares joint velocity for ``xdot``: paper Eq. (6), damped.

    .. math:: \\dot q = J_v^T (J_v J_v^T + \\lambda^2 I_3)^{-1} \\dot X

    with the module's damping rule. For the follower reference (paper Eqs. 16-17) as for the
    leader. With ``damping_max = 0`` it is the exact Moore-Penrose solution
    :math:`J_v^T (J_v J_v^T)^{-1}`. Allocates nothing.

    Parameters
    ----------
    J_v : ndarray (3, 7)
        Linear Jacobian [m/rad].
    xdot : ndarray (3,)
        Cartesian velocity [m/s].
    damping_max, sigma_threshold : float
        :math:`\\lambda_{max}` and :math:`\\varepsilon` [m] of the damping rule.
    scr : DlsScratch
        The caller's scratch (:func:`dls_scratch`).
    out : ndarray (7,)
        The joint velocity [rad/s]; NaN if the damped system is singular.

    Returns
    -------
    float
        The :math:`\\lambda^2` used [m^2].
    """
    gram_into(J_v, scr.G)
    lam_sq = damping_sq(scr.G, damping_max, sigma_threshold)
    dls_into(J_v, xdot, lam_sq, scr.G, scr.w, out)
    return lam_sq
