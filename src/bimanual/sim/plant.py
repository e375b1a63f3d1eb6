r"""The follower arm's plant step: rigid-body dynamics with the PD part taken implicitly.

The follower obeys Eq. (14), :math:`M(q)\ddot q + C(q,\dot q)\dot q + G(q) = \tau + J^T f`,
with :math:`f` the force the ball applies to the hand. iCub's wrist links are so light
(joint-space inertia ~1e-4 kg m^2) that a PD with :math:`K_d` of a few N m s/rad stepped
explicitly at 1 ms has :math:`h K_d / M \approx 20`: explicit Euler diverges.

So the PD torque is evaluated at the *end* of each plant step (a semi-implicit or "stable PD"
step, after Tan, Liu & Turk, IEEE CG&A 2011):

.. math::

    \tau_{pd} &= K_p (q_r - q - h v^+) + K_d (\dot q_r - v^+) \\
    (M + h K_d + h^2 K_p)\, v^+ &= M v + h\,[\tau_{ff} + K_p (q_r - q) + K_d \dot q_r
                                    - b(q, v)] \\
    q^+ &= q + h v^+

with :math:`b = C v + G - J^T f` from one Newton-Euler pass. The step is unconditionally
stable in the PD gains and first-order accurate; the simulation test halves :math:`h` to show
convergence. A joint whose total torque would pass its limit is taken out of the implicit part
and driven at the limit, and the system is solved again.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from bimanual.robot.dynamics import (
    cholesky_solve_into,
    inverse_dynamics_into,
    mass_matrix_into,
    work_size,
)

#: Return codes of :func:`implicit_pd_step`.
STEP_OK, STEP_SINGULAR = 0, 1


class PlantBuffers(NamedTuple):
    """Scratch arrays of one plant step, allocated once per run, not per step."""

    work: np.ndarray  # robot kernels' work array, ``work_size()`` floats
    M: np.ndarray  # (7, 7) joint-space inertia
    A: np.ndarray  # (7, 7) the implicit step's matrix, overwritten by its Cholesky factor
    b: np.ndarray  # (7,) bias torques C v + G - J^T f
    x: np.ndarray  # (7,) right-hand side, then v+
    implicit: np.ndarray  # (7,) bool: joint's PD taken implicitly (not saturated)
    zero: np.ndarray  # (7,) zeros: the bias is Newton-Euler at zero acceleration


@njit(cache=True)
def plant_buffers(n: int) -> PlantBuffers:
    """Allocate the scratch arrays for an ``n``-joint arm."""
    return PlantBuffers(
        np.empty(work_size()),
        np.empty((n, n)),
        np.empty((n, n)),
        np.empty(n),
        np.empty(n),
        np.empty(n, dtype=np.bool_),
        np.zeros(n),
    )


@njit(cache=True)
def implicit_pd_step(
    model,
    q,
    v,
    h,
    tau_ff,
    kp,
    kd,
    q_ref,
    v_ref,
    f_hand,
    tau_max,
    buf,
    tau_out,
):
    """Advance ``q`` and ``v`` in place by one plant step ``h`` [s].

    Parameters
    ----------
    model : ArmModel
    q, v : ndarray, shape (7,)
        Joint positions [rad] and velocities [rad/s]; updated in place.
    h : float
        Plant step [s].
    tau_ff : ndarray, shape (7,)
        Torque applied besides the PD term: feed-forward, force compensation, extra [N m].
    kp, kd : ndarray, shape (7,)
        Diagonal PD gains [N m/rad], [N m s/rad].
    q_ref, v_ref : ndarray, shape (7,)
        Reference position and velocity at the end of the step.
    f_hand : ndarray, shape (3,)
        Force the environment applies at the hand, root frame [N].
    tau_max : ndarray, shape (7,)
        Torque limits [N m], symmetric.
    buf : PlantBuffers
    tau_out : ndarray, shape (7,)
        Filled with the torque applied over the step [N m].

    Returns
    -------
    int
        ``STEP_OK``, or ``STEP_SINGULAR`` when the step's system was not positive definite
        (a NaN in the state, for example).
    """
    n = q.shape[0]
    M, A, b, x, implicit = buf.M, buf.A, buf.b, buf.x, buf.implicit
    mass_matrix_into(model, q, buf.work, M)
    inverse_dynamics_into(model, q, v, buf.zero, f_hand, buf.work, b)
    implicit[:] = True
    for _ in range(n + 1):
        for i in range(n):
            s = -h * b[i]
            for j in range(n):
                A[i, j] = M[i, j]
                s += M[i, j] * v[j]
            if implicit[i]:
                A[i, i] += h * kd[i] + h * h * kp[i]
                s += h * (tau_ff[i] + kp[i] * (q_ref[i] - q[i]) + kd[i] * v_ref[i])
            else:
                s += h * tau_out[i]
            x[i] = s
        if not cholesky_solve_into(A, x):
            return STEP_SINGULAR
        saturated = False
        for i in range(n):
            if implicit[i]:
                tau = tau_ff[i] + kp[i] * (q_ref[i] - q[i] - h * x[i]) + kd[i] * (v_ref[i] - x[i])
                if abs(tau) > tau_max[i]:
                    implicit[i] = False
                    tau_out[i] = tau_max[i] if tau > 0.0 else -tau_max[i]
                    saturated = True
                else:
                    tau_out[i] = tau
        if not saturated:
            break
    for i in range(n):
        v[i] = x[i]
        q[i] += h * x[i]
    return STEP_OK
