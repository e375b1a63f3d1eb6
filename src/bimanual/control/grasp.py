r"""``grasp-impedance``: a 6-D impedance of the follower's palm facing the ball, squeeze loop.

The task is the follower palm's pose relative to the leader's hand: its origin :math:`x` at the
target :math:`x_d = X^l + p n` (the grasp's distance and side at the start, ``TARGET``), and its
palm normal :math:`\nu = \sigma z` (the hand frame's z axis out of the palm) along the hands'
line :math:`u = (X^l - x)/\lVert X^l - x \rVert`, facing the ball.

**Orientation error.** With :math:`R` the hand's rotation, :math:`R_0` and
:math:`\nu_0 = \sigma R_0 e_z` the ones the law first sees (its twist about the normal is
kept), the target rotation turns the initial palm by the shortest rotation onto the line, and
the error is the rotation's log map (its rotation vector, root frame):

.. math:: R_d = \mathrm{Rot}(\nu_0 \to u)\,R_0, \qquad
          e_o = \log(R_d R^T)^\vee = \frac{\theta}{2 \sin\theta}
          \begin{bmatrix} R_{e,32} - R_{e,23} \\ R_{e,13} - R_{e,31} \\
          R_{e,21} - R_{e,12}\end{bmatrix}, \quad \cos\theta = \tfrac12 (\mathrm{tr} R_e - 1)

(:math:`R_e = R_d R^T`; valid for :math:`\theta < \pi`). Its analytic Jacobian, the target held
over a period, follows from :math:`\dot R = [\omega] R`, :math:`\omega = J_\omega \dot q`:

.. math:: \frac{\partial e_o}{\partial q} = -J_r^{-1}(e_o)\,J_\omega(q), \qquad
          J_r^{-1}(\phi) = I + \tfrac12 [\phi] + \Bigl(\frac{1}{\theta^2}
          - \frac{1 + \cos\theta}{2\theta\sin\theta}\Bigr) [\phi]^2

with :math:`J = [J_v; J_\omega]` the hand's 6 x 7 geometric Jacobian.

**Impedance.** The stiffness and damping are shaped on the hand's apparent inertias in the
controller's model at :math:`\hat q`, :math:`\Lambda_v = (J_v M^{-1} J_v^T)^{-1}` and
:math:`\Lambda_\omega = (J_\omega M^{-1} J_\omega^T)^{-1}` (the diagonal blocks of
:math:`A = J M^{-1} J^T`, inverted), so that each direction is a second-order loop of the set
bandwidth whatever the posture: with :math:`P = I - u u^T`,

.. math:: K_v = \omega_a^2 (u^T \Lambda_v u)\, u u^T + \omega_c^2 P \Lambda_v P, \qquad
          D_v = 2\zeta\left(\omega_a (u^T \Lambda_v u)\, u u^T + \omega_c P \Lambda_v P\right)

along (:math:`\omega_a`) and across (:math:`\omega_c`) the line, and :math:`K_\omega, D_\omega`
alike with the twist about the line (:math:`\omega_w`) and the tilt across it
(:math:`\omega_t`). The hand's wrench:

.. math:: F = K_v (x_d - x) + D_v (\dot x_d - J_v \hat{\dot q})
          + u\Bigl(k_f (F_s - f_n) + k_i \textstyle\int (F_s - f_n)\,dt\Bigr) - f

.. math:: m = J_r^{-T}(e_o)\,K_\omega e_o - D_\omega J_\omega \hat{\dot q}

:math:`m` is the gradient of :math:`\tfrac12 e_o^T K_\omega e_o` (a potential, so the
stiffness is passive); :math:`f` the ball's measured force on the hand, :math:`-f` the
paper's contact feed-forward (:math:`J_v^T F^f`, Eq. 15), :math:`f_n = -f\cdot u` the squeeze
and :math:`F_s` its set point, reached by the integral.

**Torque** (the registry's ``"cartesian"`` structure gives :math:`G(\hat q)`):

.. math:: \tau = G(\hat q) + M(\hat q)\ddot q_d + J_v^T F + J_\omega^T m + N^T \tau_0,
          \qquad N^T = I - J^T \Lambda J M^{-1}, \qquad \tau_0 = K_n e + D_n \dot e

with :math:`M(\hat q)\ddot q_d` the reference's acceleration (the feed-forward of the paper's
structure at the seen joints; :math:`q_d` follows the target, so :math:`J \ddot q_d` is its
acceleration, Coriolis left out at the operators' speeds) and the joint posture servo
:math:`\tau_0` towards :math:`q_d` projected into the dynamically consistent null space of the
6-D task, :math:`\Lambda = (A + \epsilon I)^{-1}` (:math:`\epsilon` = 1e-9 of :math:`A`'s
mean diagonal, which keeps it finite at a singular :math:`J`): :math:`J M^{-1} N^T = 0`, so it
accelerates the hand not at all.

**Stability under delay** (:func:`phase_margin`, checked when a scenario is loaded). With the
blocks' coupling left out, each task direction is the loop
:math:`L(s) = (2\zeta\omega s + \omega^2)\,e^{-sT}/s^2`, :math:`T` the controller's delay (the
state's age plus the control period the torque is held over); at the crossover
:math:`\omega_x^2 = \omega^2(2\zeta^2 + \sqrt{4\zeta^4 + 1})`,

.. math:: \phi_m = \arctan\frac{2\zeta\omega_x}{\omega} - \omega_x T \ge \phi_{min}

The coupling raises the loops' frequencies by at most :math:`\sqrt 2`: with equal bandwidths
:math:`K = \omega^2 B` (:math:`B` = blockdiag :math:`(A_{vv}^{-1}, A_{\omega\omega}^{-1})`),
the closed loop's :math:`\Lambda^{-1} K = \omega^2 A B` has the eigenvalues of
:math:`\omega^2 B^{1/2} A B^{1/2}`, whose diagonal blocks are :math:`I` and off-diagonal block a
contraction (:math:`A > 0`), so they lie in :math:`(0, 2\omega^2)`. The rule is therefore
checked at :math:`\sqrt 2\,\omega`. (Shaped on the full :math:`\Lambda`'s blocks instead, the
first version diverged near a 6-D singularity, where the Schur complements grow without
bound.) The realistic follower (200 Hz on 8 ms old state, :math:`T` = 13 ms) with
:math:`\zeta = 1` keeps 45 deg up to :math:`\omega` = 14.4 rad/s. The rule covers the delay on the
controller's model; on the realistic plant the drives' inertia that the model lacks is not
covered, and the ball is lost there (``docs/controllers.md``, measured).

``memory[0]`` holds the force integral [N s], ``memory[1]`` whether :math:`R_0` is latched,
``memory[2]`` :math:`\sigma`, ``memory[3:12]`` :math:`R_0`; the rest is scratch.

References
----------
.. [1] F. Caccavale, C. Natale, B. Siciliano, L. Villani, "Six-DOF impedance control based on
   angle/axis representations", IEEE Trans. Robot. Autom. 15(2), 1999.
.. [2] P. Chiacchio, S. Chiaverini, B. Siciliano, "Direct and inverse kinematics for coordinated
   motion tasks of a two-manipulator system", J. Dyn. Syst. Meas. Control 118, 1996.
.. [3] O. Khatib, "A unified approach for motion and force control of robot manipulators: the
   operational space formulation", IEEE J. Robot. Autom. 3(1), 1987.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from pydantic import Field

from bimanual._jit import kernel
from bimanual.control import view as slots
from bimanual.control.registry import ControllerConfig, ControllerSpec, register
from bimanual.control.squeeze_posture import SqueezeAndPosture
from bimanual.robot.dynamics import cholesky_factor, cholesky_substitute
from bimanual.validation import KeyedError, Positive

_N = 7
#: The law's memory: the integral, the latch, sigma, R_0, then scratch: M's factor, the rows
#: of M^-1 J^T, J M^-1 J^T's factor, Lambda, a 7- and two 6-vectors, tau_0, the rotations.
_LATCH, _SIGMA, _R0 = 1, 2, 3
_M, _W, _A, _L, _Y, _C, _B, _T0 = 12, 61, 103, 139, 175, 182, 188, 194
_U, _RD, _RE, _H = 201, 204, 222, 231
#: The task's errors (:func:`task_errors`): position, velocity, orientation, angular velocity.
EX, EV, EO, EW, _MEMORY = 267, 270, 273, 276, 279
#: The length of ``grasp_law``'s parameters (:func:`build_params`).
N_PARAMS = 8 + 2 * _N
#: The projector's regularisation of J M^-1 J^T, relative to its mean diagonal: keeps the
#: factorisation alive at a singular 6-D Jacobian, negligible elsewhere (numerical, no tuning).
_EPS = 1e-9


class GraspTable(SqueezeAndPosture):
    """The scenario's ``[controller.grasp]`` table (and :class:`SqueezeAndPosture`'s)."""

    owner: ClassVar[str | None] = "grasp-impedance controller"

    bandwidth_along_rad_per_s: Positive = Field(
        description="[rad/s] omega_a: the hand's loop along the hands' line (K = omega^2 Lambda)"
    )
    bandwidth_across_rad_per_s: Positive = Field(
        description="[rad/s] omega_c: the hand's loop across the line"
    )
    bandwidth_tilt_rad_per_s: Positive = Field(
        description="[rad/s] omega_t: the palm's rotation off the line (its tilt)"
    )
    bandwidth_twist_rad_per_s: Positive = Field(
        description="[rad/s] omega_w: the palm's rotation about the line"
    )
    damping_ratio: Positive = Field(description="[-] zeta of every task direction's loop")
    min_phase_margin_deg: Positive = Field(
        description="[deg] the stability rule: each loop's phase margin under the delay"
    )


@kernel
def rotation_log(R, e):
    r"""``e`` (3,) = :math:`\log(R)^\vee`, the rotation vector of ``R`` (3, 3); returns
    :math:`\theta = \lVert e \rVert`, as :math:`\operatorname{atan2}(\sin\theta, \cos\theta)`
    (accurate at small angles, where the trace's arccos is not). Valid for :math:`\theta < \pi`."""
    v0, v1, v2 = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    s2 = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)  # 2 sin(theta)
    theta = np.arctan2(0.5 * s2, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0))
    k = 0.5 + theta * theta / 12.0 if theta < 1e-4 else theta / s2
    e[0] = k * v0
    e[1] = k * v1
    e[2] = k * v2
    return theta


@kernel
def right_jacobian_inverse(e, out):
    r"""``out`` (3, 3) = :math:`J_r^{-1}(e)` of SO(3) (module docstring)."""
    t2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    theta = np.sqrt(t2)
    if theta < 1e-3:
        c = 1.0 / 12.0 + t2 / 720.0
    else:
        c = 1.0 / t2 - (1.0 + np.cos(theta)) / (2.0 * theta * np.sin(theta))
    for i in range(3):
        for j in range(3):
            out[i, j] = c * (e[i] * e[j] - (t2 if i == j else 0.0)) + (1.0 if i == j else 0.0)
    out[0, 1] -= 0.5 * e[2]
    out[1, 0] += 0.5 * e[2]
    out[0, 2] += 0.5 * e[1]
    out[2, 0] -= 0.5 * e[1]
    out[1, 2] -= 0.5 * e[0]
    out[2, 1] += 0.5 * e[0]


@kernel
def facing_rotation(R0, sigma, u, out):
    r"""``out[9:18]`` = :math:`R_d = \mathrm{Rot}(\nu_0 \to u) R_0` (row-major), with
    :math:`\nu_0 = \sigma R_0 e_z`; ``out[0:9]`` the rotation :math:`\mathrm{Rot}`.

    Rodrigues' form of the shortest rotation: :math:`I + [w] + [w]^2/(1 + c)`,
    :math:`w = \nu_0 \times u`, :math:`c = \nu_0 \cdot u` (:math:`c > -1`).
    """
    n0, n1, n2 = sigma * R0[0, 2], sigma * R0[1, 2], sigma * R0[2, 2]
    w0 = n1 * u[2] - n2 * u[1]
    w1 = n2 * u[0] - n0 * u[2]
    w2 = n0 * u[1] - n1 * u[0]
    c = n0 * u[0] + n1 * u[1] + n2 * u[2]
    k = 1.0 / (1.0 + c) if c > -1.0 + 1e-12 else 0.0
    w = (w0, w1, w2)
    for i in range(3):
        for j in range(3):
            rot = k * (w[i] * w[j] - (w0 * w0 + w1 * w1 + w2 * w2 if i == j else 0.0))
            rot += 1.0 if i == j else 0.0
            if i == 0 and j == 1:
                rot -= w2
            elif i == 1 and j == 0:
                rot += w2
            elif i == 0 and j == 2:
                rot += w1
            elif i == 2 and j == 0:
                rot -= w1
            elif i == 1 and j == 2:
                rot -= w0
            elif i == 2 and j == 1:
                rot += w0
            out[3 * i + j] = rot
    # out holds Rot row-major; times R0, in place through the scratch's second half
    for i in range(3):
        a0, a1, a2 = out[3 * i], out[3 * i + 1], out[3 * i + 2]
        for j in range(3):
            out[9 + 3 * i + j] = a0 * R0[0, j] + a1 * R0[1, j] + a2 * R0[2, j]


@kernel
def _jac(view, r, j):
    """Entry (r, j) of the hand's 6 x 7 geometric Jacobian :math:`[J_v; J_\\omega]`."""
    if r < 3:
        return view[slots.JAC + _N * r + j]
    return view[slots.JAC_W + _N * (r - 3) + j]


@kernel
def task_inertia(view, memory):
    r""":math:`\Lambda = (J M^{-1} J^T)^{-1}` into ``memory[_L]`` (6, 6); False if singular.

    Leaves :math:`M`'s factor in ``memory[_M]`` and the rows of :math:`M^{-1} J^T` in
    ``memory[_W]`` for :func:`_null_space`.
    """
    L = memory[_M : _M + _N * _N].reshape((_N, _N))
    for i in range(_N):
        for j in range(_N):
            L[i, j] = view[slots.MASS + _N * i + j]
    if not cholesky_factor(L):
        return False
    W = memory[_W : _W + 6 * _N].reshape((6, _N))
    for r in range(6):
        for j in range(_N):
            W[r, j] = _jac(view, r, j)
        cholesky_substitute(L, W[r])
    A = memory[_A : _A + 36].reshape((6, 6))
    for r in range(6):
        for k in range(6):
            s = 0.0
            for j in range(_N):
                s += _jac(view, r, j) * W[k, j]
            A[r, k] = s
    _apparent_masses(memory, A)
    eps = _EPS * (A[0, 0] + A[1, 1] + A[2, 2] + A[3, 3] + A[4, 4] + A[5, 5]) / 6.0
    for r in range(6):
        A[r, r] += eps
    if not cholesky_factor(A):
        return False
    Lam = memory[_L : _L + 36].reshape((6, 6))
    b = memory[_B : _B + 6]
    for k in range(6):
        for r in range(6):
            b[r] = 1.0 if r == k else 0.0
        cholesky_substitute(A, b)
        for r in range(6):
            Lam[r, k] = b[r]
    return True


@kernel
def _apparent_masses(memory, A):
    r"""``memory[_H]`` (6, 6) = blockdiag :math:`(A_{vv}^{-1}, A_{\omega\omega}^{-1})`, the
    diagonal blocks of :math:`A = J M^{-1} J^T` inverted: :math:`\Lambda_v, \Lambda_\omega`."""
    H = memory[_H : _H + 36].reshape((6, 6))
    F = memory[_RE : _RE + 9].reshape((3, 3))
    b = memory[_B : _B + 3]
    for i in range(6):
        for j in range(6):
            H[i, j] = 0.0
    for o in (0, 3):
        for i in range(3):
            for j in range(3):
                F[i, j] = A[o + i, o + j]
        if not cholesky_factor(F):
            continue  # a lost rank of J_v or J_w: no stiffness in that block
        for k in range(3):
            for r in range(3):
                b[r] = 1.0 if r == k else 0.0
            cholesky_substitute(F, b)
            for r in range(3):
                H[o + r, o + k] = b[r]


@kernel
def _shaped(Lam, o, u, w_u, w_p, x, out):
    r"""``out`` (3,) = :math:`(w_u (u^T B u) u u^T + w_p P B P)\,x`, :math:`B` the block of
    ``Lam`` at offset ``o`` (0: linear, 3: angular), :math:`P = I - u u^T`."""
    b_uu = 0.0
    for i in range(3):
        for j in range(3):
            b_uu += u[i] * Lam[o + i, o + j] * u[j]
    ux = u[0] * x[0] + u[1] * x[1] + u[2] * x[2]
    px0, px1, px2 = x[0] - ux * u[0], x[1] - ux * u[1], x[2] - ux * u[2]
    y0 = Lam[o, o] * px0 + Lam[o, o + 1] * px1 + Lam[o, o + 2] * px2
    y1 = Lam[o + 1, o] * px0 + Lam[o + 1, o + 1] * px1 + Lam[o + 1, o + 2] * px2
    y2 = Lam[o + 2, o] * px0 + Lam[o + 2, o + 1] * px1 + Lam[o + 2, o + 2] * px2
    uy = u[0] * y0 + u[1] * y1 + u[2] * y2
    out[0] = w_u * b_uu * ux * u[0] + w_p * (y0 - uy * u[0])
    out[1] = w_u * b_uu * ux * u[1] + w_p * (y1 - uy * u[1])
    out[2] = w_u * b_uu * ux * u[2] + w_p * (y2 - uy * u[2])


@kernel
def _null_space(view, memory, tau0, tau_out):
    r"""``tau_out`` += :math:`N^T \tau_0 = \tau_0 - J^T \Lambda J M^{-1} \tau_0` (6-D task).

    Reads :func:`task_inertia`'s factor of :math:`M` and :math:`\Lambda`.
    """
    L = memory[_M : _M + _N * _N].reshape((_N, _N))
    Lam = memory[_L : _L + 36].reshape((6, 6))
    y = memory[_Y : _Y + _N]
    c = memory[_C : _C + 6]
    b = memory[_B : _B + 6]
    for i in range(_N):
        y[i] = tau0[i]
    cholesky_substitute(L, y)
    for r in range(6):
        s = 0.0
        for j in range(_N):
            s += _jac(view, r, j) * y[j]
        c[r] = s
    for r in range(6):
        s = 0.0
        for k in range(6):
            s += Lam[r, k] * c[k]
        b[r] = s
    for j in range(_N):
        s = tau0[j]
        for r in range(6):
            s -= _jac(view, r, j) * b[r]
        tau_out[j] += s


@kernel
def _latch(view, memory, u):
    """On the first call: :math:`R_0` and :math:`\\sigma`, the sign making the palm face ``u``."""
    if memory[_LATCH] != 0.0:
        return
    zu = 0.0
    for r in range(3):
        zu += view[slots.ROT + 3 * r + 2] * u[r]
        for c in range(3):
            memory[_R0 + 3 * r + c] = view[slots.ROT + 3 * r + c]
    memory[_SIGMA] = 1.0 if zu >= 0.0 else -1.0
    memory[_LATCH] = 1.0


@kernel
def orientation_error(view, memory, u, e):
    r"""``e`` (3,) = :math:`e_o = \log(R_d R^T)^\vee` (module docstring); returns its angle."""
    R0 = memory[_R0 : _R0 + 9].reshape((3, 3))
    rd = memory[_RD : _RD + 18]
    facing_rotation(R0, memory[_SIGMA], u, rd)
    Rd = rd[9:18].reshape((3, 3))
    Re = memory[_RE : _RE + 9].reshape((3, 3))
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += Rd[i, k] * view[slots.ROT + 3 * j + k]
            Re[i, j] = s
    return rotation_log(Re, e)


@kernel
def task_errors(view, memory):
    r"""The task's errors into ``memory``: :math:`u` at ``_U``, :math:`x_d - x` at ``EX``,
    :math:`\dot x_d - J_v \hat{\dot q}` at ``EV``, :math:`e_o` at ``EO`` and
    :math:`-J_\omega \hat{\dot q}` at ``EW`` (the target's angular velocity taken as 0);
    :math:`\Lambda_v, \Lambda_\omega` at ``_H`` (:func:`task_inertia`). False (nothing to
    do) with the hands at one point or a singular model."""
    u = memory[_U : _U + 3]
    d = 0.0
    for r in range(3):
        u[r] = view[slots.LEADER + r] - view[slots.HAND + r]
        d += u[r] * u[r]
    d = np.sqrt(d)
    if not d > 0.0 or not task_inertia(view, memory):
        return False
    for r in range(3):
        u[r] /= d
    _latch(view, memory, u)
    for r in range(3):
        memory[EX + r] = view[slots.TARGET + r] - view[slots.HAND + r]
        v = 0.0
        w = 0.0
        for j in range(_N):
            v += view[slots.JAC + _N * r + j] * view[slots.DQ + j]
            w += view[slots.JAC_W + _N * r + j] * view[slots.DQ + j]
        memory[EV + r] = view[slots.TARGET_VEL + r] - v
        memory[EW + r] = -w
    orientation_error(view, memory, u, memory[EO : EO + 3])
    return True


@kernel
def task_torque(params, memory, e, de, view, dt, s_kv, s_dv, s_kw, s_dw, tau_out):
    r"""``tau_out`` += the law's torque (module docstring) on :func:`task_errors`' errors,
    the position block's stiffness and damping scaled by ``s_kv``, ``s_dv`` and the
    orientation block's by ``s_kw``, ``s_dw`` (1 for ``grasp-impedance``: exact in floating
    point, so its torque is the unscaled one bit for bit).

    ``params = [omega_a, omega_c, omega_t, omega_w, zeta, F_s, k_f, k_i, K_n (7), D_n (7)]``.
    """
    u = memory[_U : _U + 3]
    zeta = params[4]
    Lam = memory[_H : _H + 36].reshape((6, 6))
    # --- position: K_v (x_d - x) + D_v (v_d - v)
    force = memory[_B : _B + 3]
    damp = memory[_B + 3 : _B + 6]
    wa, wc = params[0], params[1]
    _shaped(Lam, 0, u, wa * wa * s_kv, wc * wc * s_kv, memory[EX : EX + 3], force)
    _shaped(Lam, 0, u, 2.0 * zeta * wa * s_dv, 2.0 * zeta * wc * s_dv, memory[EV : EV + 3], damp)
    f_n = -(view[slots.FORCE] * u[0] + view[slots.FORCE + 1] * u[1] + view[slots.FORCE + 2] * u[2])
    push = params[6] * (params[5] - f_n) + params[7] * memory[0]
    memory[0] += dt * (params[5] - f_n)
    for r in range(3):
        fr = force[r] + damp[r] + u[r] * push - view[slots.FORCE + r]
        for j in range(_N):
            tau_out[j] += view[slots.JAC + _N * r + j] * fr
    # --- orientation: J_r^-T(e_o) K_w e_o - D_w omega
    eo = memory[EO : EO + 3]
    wt, ww = params[2], params[3]
    _shaped(Lam, 3, u, ww * ww * s_kw, wt * wt * s_kw, eo, force)
    _shaped(Lam, 3, u, 2.0 * zeta * ww * s_dw, 2.0 * zeta * wt * s_dw, memory[EW : EW + 3], damp)
    Ji = memory[_RD : _RD + 9].reshape((3, 3))  # R_d is used up
    right_jacobian_inverse(eo, Ji)
    for r in range(3):
        mr = damp[r]
        for k in range(3):
            mr += Ji[k, r] * force[k]
        for j in range(_N):
            tau_out[j] += view[slots.JAC_W + _N * r + j] * mr
    for j in range(_N):  # the reference's acceleration: M(q^) qdd_d
        s = 0.0
        for k in range(_N):
            s += view[slots.MASS + _N * j + k] * view[slots.DDQ_D + k]
        tau_out[j] += s
    tau0 = memory[_T0 : _T0 + _N]
    for j in range(_N):
        tau0[j] = params[8 + j] * e[j] + params[8 + _N + j] * de[j]
    _null_space(view, memory, tau0, tau_out)


@kernel  # compiled for LAW_SIGNATURE on first use (ControllerSpec.compiled_law)
def grasp_law(params, memory, e, de, view, dt, kp_out, kd_out, tau_out):
    """Law: ``tau_x = J_v^T F + J_w^T m + N^T tau_0``, no joint PD (module docstring).

    ``params = [omega_a, omega_c, omega_t, omega_w, zeta, F_s, k_f, k_i, K_n (7), D_n (7)]``.
    """
    for j in range(_N):
        kp_out[j] = 0.0
        kd_out[j] = 0.0
        tau_out[j] = 0.0
    if task_errors(view, memory):
        task_torque(params, memory, e, de, view, dt, 1.0, 1.0, 1.0, 1.0, tau_out)


def phase_margin(bandwidth: float, zeta: float, delay: float) -> float:
    r"""[rad] The phase margin of :math:`(2\zeta\omega s + \omega^2) e^{-sT}/s^2` (module
    docstring): :math:`\arctan(2\zeta\omega_x/\omega) - \omega_x T`."""
    crossover = bandwidth * math.sqrt(2.0 * zeta**2 + math.sqrt(4.0 * zeta**4 + 1.0))
    return math.atan(2.0 * zeta * crossover / bandwidth) - crossover * delay


BANDWIDTHS = (
    "bandwidth_along_rad_per_s",
    "bandwidth_across_rad_per_s",
    "bandwidth_tilt_rad_per_s",
    "bandwidth_twist_rad_per_s",
)


def check_delay(config: ControllerConfig, delay: float) -> None:
    """The stability rule: every task loop, at :math:`\\sqrt 2` its bandwidth (the coupling's
    bound), keeps ``min_phase_margin_deg`` under ``delay`` [s].

    Raises :class:`~bimanual.validation.KeyedError` naming ``controller.grasp.damping_ratio``
    when the ratio alone cannot give the margin (a loop with no delay keeps
    :math:`\\arctan(2\\zeta\\omega_x/\\omega)`, below the margin for a small ratio) or is above 1
    (then the delayed damping is what costs the margin), else the bandwidth at fault.
    """
    t: GraspTable = config.table("grasp")
    need = math.radians(t.min_phase_margin_deg)
    for key in BANDWIDTHS:
        w = math.sqrt(2.0) * getattr(t, key)  # the blocks' coupling, at most sqrt 2
        margin = phase_margin(w, t.damping_ratio, delay)
        if margin < need:
            undelayed = phase_margin(w, t.damping_ratio, 0.0)
            at = "damping_ratio" if undelayed < need or t.damping_ratio > 1.0 else key
            raise KeyedError(
                f"controller.grasp.{at}",
                f"damping ratio {t.damping_ratio:g} at sqrt 2 x {key} = {w:.4g} keeps "
                f"{math.degrees(margin):.1f} deg of phase margin under the controller's "
                f"{1e3 * delay:g} ms delay, below min_phase_margin_deg = "
                f"{t.min_phase_margin_deg:g}",
            )


def build_params(config: ControllerConfig) -> np.ndarray:
    """Pack ``[omega_a, omega_c, omega_t, omega_w, zeta, F_s, k_f, k_i, K_n, D_n]``."""
    t: GraspTable = config.table("grasp")
    scalars = [getattr(t, key) for key in BANDWIDTHS]
    scalars += [t.damping_ratio, t.squeeze_force_n, t.force_gain, t.force_integral_gain_per_s]
    parts = [scalars, t.nullspace_stiffness_nm_per_rad, t.nullspace_damping_nm_s_per_rad]
    return np.ascontiguousarray(np.concatenate(parts), dtype=np.float64)


CONTROLLER = register(
    ControllerSpec(
        name="grasp-impedance",
        summary="6-D impedance of the palm facing the ball, squeeze-force loop, 6-D null space",
        law=grasp_law,
        build_params=build_params,
        memory_size=_MEMORY,
        structure="cartesian",
        tables={"grasp": GraspTable},
        reads_gains=False,
        check_delay=check_delay,
    )
)
