"""The paper's inverse kinematics: Eq. (6) integrated open loop by Runge-Kutta (Eq. 9).

.. math:: \\dot q = J_v(q)^{+} \\dot X_d, \\qquad
          \\hat q(t_f) = q(0) + \\int_0^{t_f} J_v(q(t))^{+} \\dot X_d \\, dt

with :math:`X_d(0) = fkine(q(0))` (Eq. 8). Nothing feeds the achieved position back, so any
error (integration, a velocity estimate that is not the exact derivative of the command)
stays in the result: this is what the paper's Fig. 5 measures.

:func:`pinv_step` is the one form: it takes its caller's :class:`PinvScratch` (allocated
once, :func:`pinv_scratch`), in which :func:`pinv_start` has put the Jacobian at the step's
start. A compiled loop calls :func:`pinv_start` once per state anyway, for the hand position
at the end of each step, so the first RK4 stage costs no extra chain evaluation. The
allocating, whole-trajectory form is :func:`bimanual.ik.track.track_paper`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bimanual._jit import compiled, inline_kernel, kernel
from bimanual.ik.dls import dls_into
from bimanual.robot.kinematics import jacobian
from bimanual.robot.model import ArmModel


class PinvScratch(NamedTuple):
    """Scratch arrays of :func:`pinv_step`, allocated once by :func:`pinv_scratch`."""

    J0: np.ndarray  # (3, 7) J_v at the step's start, set by pinv_start
    T: np.ndarray  # (3, 4) hand pose at a stage (a by-product of the Jacobian)
    J: np.ndarray  # (6, 7) geometric Jacobian at a stage
    G: np.ndarray  # (3, 3) J J^T
    w: np.ndarray  # (3,) (J J^T)^-1 xdot
    k: np.ndarray  # (4, 7) RK4 stage rates
    qs: np.ndarray  # (7,) RK4 stage joints


@compiled
def pinv_scratch() -> PinvScratch:
    """Allocate a :class:`PinvScratch`."""
    return PinvScratch(
        J0=np.empty((3, 7)),
        T=np.empty((3, 4)),
        J=np.empty((6, 7)),
        G=np.empty((3, 3)),
        w=np.empty(3),
        k=np.empty((4, 7)),
        qs=np.empty(7),
    )


@inline_kernel
def jacobian_v_into(model: ArmModel, q: np.ndarray, scr: PinvScratch) -> None:
    """``scr.J[:3]`` = :math:`J_v(q)` and ``scr.T[:, 3]`` = the hand origin at ``q``."""
    jacobian(model, q, scr.T, scr.J)


@inline_kernel
def pinv_start(model: ArmModel, q: np.ndarray, scr: PinvScratch) -> None:
    """Prepare :func:`pinv_step` from ``q``: ``scr.J0`` = :math:`J_v(q)`, ``scr.T`` = hand pose.

    After it, ``scr.T[:, 3]`` is the hand position at ``q`` (paper Eq. 5), which a loop
    reads as the achieved hand; :func:`pinv_step` overwrites ``scr.T`` and ``scr.J`` (not
    ``scr.J0``) with its later stages.
    """
    jacobian_v_into(model, q, scr)
    for i in range(3):
        for j in range(7):
            scr.J0[i, j] = scr.J[i, j]


@kernel
def pinv_step(
    model: ArmModel,
    q: np.ndarray,
    xdot: np.ndarray,
    dt: float,
    scr: PinvScratch,
    out: np.ndarray,
) -> None:
    """One classical RK4 step of paper Eq. (9) with ``xdot`` (3,) constant over ``dt`` [s].

    .. math:: q_{k+1} = q_k + \\tfrac{\\Delta t}{6}(k_1 + 2 k_2 + 2 k_3 + k_4), \\quad
              k_i = J_v(q_k + c_i \\Delta t\\, k_{i-1})^{+} \\dot X_d

    with :math:`c = (0, 1/2, 1/2, 1)`. Allocates nothing.

    Parameters
    ----------
    model : ArmModel
        The arm (``bimanual.robot``).
    q : ndarray (7,)
        Joint angles at the start of the step [rad].
    xdot : ndarray (3,)
        Commanded hand velocity [m/s], root frame.
    dt : float
        Step [s].
    scr : PinvScratch
        The caller's scratch; ``scr.J0`` must hold :math:`J_v(q)` (:func:`pinv_start` at
        ``q``), and is only read. The three later stages' Jacobians are computed into it.
    out : ndarray (7,)
        Joint angles at the end of the step [rad]; may be ``q`` itself. NaN at a singularity
        (the paper's form has no damping).
    """
    k = scr.k
    dls_into(scr.J0, xdot, 0.0, scr.G, scr.w, k[0])
    c = (0.5, 0.5, 1.0)
    for stage in range(1, 4):
        a = c[stage - 1] * dt
        for i in range(7):
            scr.qs[i] = q[i] + a * k[stage - 1, i]
        jacobian_v_into(model, scr.qs, scr)
        dls_into(scr.J[:3, :], xdot, 0.0, scr.G, scr.w, k[stage])
    for i in range(7):
        out[i] = q[i] + dt / 6.0 * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
