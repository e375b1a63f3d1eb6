r"""``impedance``: a Cartesian impedance at the follower's hand with a squeeze-force loop.

.. math:: F_h = K (x_d - \hat x) + D (\dot x_d - J \hat{\dot q})
          + u \left(F_s + k_f (F_s - f_n) + k_i \textstyle\int (F_s - f_n)\,dt\right)

.. math:: \tau = G(\hat q) + J^T F_h + N^T \tau_0, \qquad
          \tau_0 = K_n e + D_n \dot e, \qquad
          N^T = I - J^T \bar J^T, \quad \bar J = M^{-1} J^T (J M^{-1} J^T)^{-1}

:math:`x_d = X^l + p n` is the hand's target (the hands' distance at the start kept),
:math:`u` the unit vector from the follower's hand to the leader's (the hands' line),
:math:`f_n = -f \cdot u` the squeeze the ball's measured force :math:`f` on the hand gives,
and :math:`F_s` its set point: the integral drives the measured squeeze to :math:`F_s`,
which is the grip regulation that Eqs. (16)-(17) lack. The joint-space servo
:math:`\tau_0` holds the arm's redundancy towards the reference posture :math:`q_d` through
the dynamically consistent null-space projector (the model's :math:`M(\hat q)`), so it adds
no force at the hand. The registry's ``"cartesian"`` structure supplies :math:`G(\hat q)` and
:math:`M(\hat q)`, and does not cancel the contact force.

``memory[0]`` holds the force integral [N s]; the rest is the law's scratch (the projector's
solves).

References
----------
.. [1] N. Hogan, "Impedance control: an approach to manipulation", ASME J. Dyn. Syst. Meas.
   Control 107, 1985.
.. [2] C. Ott, *Cartesian Impedance Control of Redundant and Flexible-Joint Robots*,
   Springer 2008, ch. 3 (the null-space projection).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from bimanual._jit import kernel
from bimanual.control import view as slots
from bimanual.control.registry import ControllerConfig, ControllerSpec, register
from bimanual.control.squeeze_posture import SqueezeAndPosture
from bimanual.robot.dynamics import cholesky_factor, cholesky_solve, cholesky_substitute
from bimanual.validation import NonNegative, Positive

_N = 7
#: The law's memory: the force integral, then scratch (M's copy, M^-1 tau_0, M^-1 J^T,
#: J M^-1 J^T and its solve).
_M, _Y, _W, _A, _C, _MEMORY = 1, 50, 57, 78, 87, 90


class ImpedanceTable(SqueezeAndPosture):
    """The scenario's ``[controller.impedance]`` table (and :class:`SqueezeAndPosture`'s)."""

    owner: ClassVar[str | None] = "impedance controller"

    stiffness_n_per_m: tuple[Positive, Positive, Positive] = Field(
        description="[N/m] K, the hand's stiffness along the root frame's x, y, z"
    )
    damping_n_s_per_m: tuple[NonNegative, NonNegative, NonNegative] = Field(
        description="[N s/m] D, the hand's damping along x, y, z"
    )


@kernel
def _null_space(view, memory, tau0, tau_out):
    r"""``tau_out`` += :math:`N^T \tau_0 = \tau_0 - J^T (J M^{-1} J^T)^{-1} J M^{-1} \tau_0`.

    :math:`M` (``view[MASS]``) is factored once, for its four right-hand sides.
    """
    L = memory[_M : _M + _N * _N].reshape((_N, _N))
    for i in range(_N):
        for j in range(_N):
            L[i, j] = view[slots.MASS + _N * i + j]
    cholesky_factor(L)
    y = memory[_Y : _Y + _N]
    for i in range(_N):
        y[i] = tau0[i]
    cholesky_substitute(L, y)
    W = memory[_W : _W + 3 * _N].reshape((3, _N))
    for r in range(3):
        for j in range(_N):
            W[r, j] = view[slots.JAC + _N * r + j]
        cholesky_substitute(L, W[r])
    A = memory[_A : _A + 9].reshape((3, 3))
    c = memory[_C : _C + 3]
    for r in range(3):
        c[r] = 0.0
        for j in range(_N):
            c[r] += view[slots.JAC + _N * r + j] * y[j]
        for k in range(3):
            s = 0.0
            for j in range(_N):
                s += view[slots.JAC + _N * r + j] * W[k, j]
            A[r, k] = s
    cholesky_solve(A, c)
    for j in range(_N):
        s = tau0[j]
        for r in range(3):
            s -= view[slots.JAC + _N * r + j] * c[r]
        tau_out[j] += s


@kernel  # compiled for LAW_SIGNATURE on first use (ControllerSpec.compiled_law)
def impedance_law(params, memory, e, de, view, dt, kp_out, kd_out, tau_out):
    """Law: ``tau_x = J^T F_h + N^T tau_0``, no joint PD (module docstring).

    ``params = [K (3), D (3), F_s, k_f, k_i, K_n (7), D_n (7)]``.
    """
    ux = view[slots.LEADER] - view[slots.HAND]
    uy = view[slots.LEADER + 1] - view[slots.HAND + 1]
    uz = view[slots.LEADER + 2] - view[slots.HAND + 2]
    norm = np.sqrt(ux * ux + uy * uy + uz * uz)
    if norm > 0.0:
        ux, uy, uz = ux / norm, uy / norm, uz / norm
    f_n = -(view[slots.FORCE] * ux + view[slots.FORCE + 1] * uy + view[slots.FORCE + 2] * uz)
    f_s = params[6]
    push = f_s + params[7] * (f_s - f_n) + params[8] * memory[0]
    memory[0] += dt * (f_s - f_n)
    for j in range(_N):
        kp_out[j] = 0.0
        kd_out[j] = 0.0
        tau_out[j] = 0.0
    for r in range(3):
        v = 0.0
        for j in range(_N):
            v += view[slots.JAC + _N * r + j] * view[slots.DQ + j]
        u_r = ux if r == 0 else (uy if r == 1 else uz)
        force = params[r] * (view[slots.TARGET + r] - view[slots.HAND + r])
        force += params[3 + r] * (view[slots.TARGET_VEL + r] - v) + u_r * push
        for j in range(_N):
            tau_out[j] += view[slots.JAC + _N * r + j] * force
    tau0 = memory[_C + 3 : _C + 3 + _N]
    for j in range(_N):
        tau0[j] = params[9 + j] * e[j] + params[9 + _N + j] * de[j]
    _null_space(view, memory, tau0, tau_out)


def build_params(config: ControllerConfig) -> np.ndarray:
    """Pack ``[K, D, F_s, k_f, k_i, K_n, D_n]``."""
    t: ImpedanceTable = config.table("impedance")
    scalars = [t.squeeze_force_n, t.force_gain, t.force_integral_gain_per_s]
    parts = [t.stiffness_n_per_m, t.damping_n_s_per_m, scalars]
    parts += [t.nullspace_stiffness_nm_per_rad, t.nullspace_damping_nm_s_per_rad]
    return np.ascontiguousarray(np.concatenate(parts), dtype=np.float64)


CONTROLLER = register(
    ControllerSpec(
        name="impedance",
        summary="Cartesian impedance at the hand with a squeeze-force loop, null space to q_d",
        law=impedance_law,
        build_params=build_params,
        memory_size=_MEMORY + _N,
        structure="cartesian",
        tables={"impedance": ImpedanceTable},
        reads_gains=False,
    )
)
