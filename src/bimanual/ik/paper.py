"""The paper's inverse kinematics: Eq. (6) integrated open loop by Runge-Kutta (Eq. 9).

.. math:: \\dot q = J_v(q)^{+} \\dot X_d, \\qquad
          \\hat q(t_f) = q(0) + \\int_0^{t_f} J_v(q(t))^{+} \\dot X_d \\, dt

with :math:`X_d(0) = fkine(q(0))` (Eq. 8). Nothing feeds the achieved position back, so any
error (integration, a velocity estimate that is not the exact derivative of the command)
stays in the result: this is what the paper's Fig. 5 measures.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bimanual.ik.dls import dls_into
from bimanual.robot.kinematics import jacobian_into
from bimanual.robot.model import ArmModel


@njit(cache=True)
def _pinv_rate(
    model: ArmModel,
    q: np.ndarray,
    xdot: np.ndarray,
    J: np.ndarray,
    G: np.ndarray,
    w: np.ndarray,
    out: np.ndarray,
) -> None:
    """``out = J_v(q)^+ xdot``, the exact (undamped) pseudo-inverse of paper Eq. (6)."""
    jacobian_into(model, q, J)
    dls_into(J[:3, :], xdot, 0.0, G, w, out)


@njit(cache=True)
def pinv_step(model: ArmModel, q: np.ndarray, xdot: np.ndarray, dt: float, out: np.ndarray) -> None:
    """One classical RK4 step of paper Eq. (9) with ``xdot`` (3,) constant over ``dt`` [s].

    .. math:: q_{k+1} = q_k + \\tfrac{\\Delta t}{6}(k_1 + 2 k_2 + 2 k_3 + k_4), \\quad
              k_i = J_v(q_k + c_i \\Delta t\\, k_{i-1})^{+} \\dot X_d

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
    out : ndarray (7,)
        Joint angles at the end of the step [rad]; may be ``q`` itself. NaN at a singularity
        (the paper's form has no damping).
    """
    J = np.empty((6, 7))
    G = np.empty((3, 3))
    w = np.empty(3)
    k1, k2, k3, k4 = np.empty(7), np.empty(7), np.empty(7), np.empty(7)
    qs = np.empty(7)
    _pinv_rate(model, q, xdot, J, G, w, k1)
    for i in range(7):
        qs[i] = q[i] + 0.5 * dt * k1[i]
    _pinv_rate(model, qs, xdot, J, G, w, k2)
    for i in range(7):
        qs[i] = q[i] + 0.5 * dt * k2[i]
    _pinv_rate(model, qs, xdot, J, G, w, k3)
    for i in range(7):
        qs[i] = q[i] + dt * k3[i]
    _pinv_rate(model, qs, xdot, J, G, w, k4)
    for i in range(7):
        out[i] = q[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
