r"""Rigid-body dynamics of a 7-joint DH arm (paper Eq. 1/14), as numba kernels.

.. math:: M(q) \ddot q + C(q, \dot q) \dot q + G(q) - J_v(q)^T f_{ext} = \tau

``f_ext`` (3,) is the force the environment applies at the hand origin, in the root frame
(the paper's :math:`\tau_{ext} = J^T F` with :math:`F = -f_{ext}` the force the hand exerts
on the object). Gravity is the model's root-frame vector (0, 0, -9.81) m/s^2.

Inverse dynamics is the recursive Newton-Euler algorithm in DH link frames over scalars
(:func:`inverse_dynamics_into`); the mass matrix is the composite-rigid-body algorithm in the
root frame (:func:`mass_matrix_into`); forward dynamics solves
:math:`M \ddot q = \tau - h` by Cholesky (:func:`forward_dynamics_into`). The ``*_into``
variants take their output and a work array (``work_size()`` floats), so a compiled tick
calls them without allocating.

References
----------
.. [1] J. J. Craig, *Introduction to Robotics*, ch. 6 (Newton-Euler in link frames).
.. [2] R. Featherstone, *Rigid Body Dynamics Algorithms*, ch. 6 (composite rigid bodies).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from bimanual.robot.coriolis import coriolis_matrix
from bimanual.robot.kinematics import frames_into

#: Work floats of the Newton-Euler pass: per link cos, sin, omega, domega, a_c.
_RNEA_WORK = 7 * 11
#: Work floats of the composite-rigid-body pass: 8 frame rotations and origins, one inertia.
_CRBA_WORK = 8 * 9 + 8 * 3 + 9


@njit(cache=True)
def work_size():
    """Floats a caller allocates once for the ``work`` argument of the ``*_into`` kernels."""
    return _RNEA_WORK + _CRBA_WORK + 7 + 49


@njit(cache=True, inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True, inline="always")
def _rot_t(ct, st, ca, sa, x, y, z):
    """``R^T v`` for the DH link rotation ``R = Rz(theta) Rx(alpha)``: frame i-1 -> frame i."""
    return ct * x + st * y, -st * ca * x + ct * ca * y + sa * z, st * sa * x - ct * sa * y + ca * z


@njit(cache=True, inline="always")
def _rot(ct, st, ca, sa, x, y, z):
    """``R v`` for the DH link rotation ``R = Rz(theta) Rx(alpha)``: frame i -> frame i-1."""
    return ct * x - st * ca * y + st * sa * z, st * x + ct * ca * y - ct * sa * z, sa * y + ca * z


@njit(cache=True, inline="always")
def _inertia_times(inertia, x, y, z):
    return (
        inertia[0, 0] * x + inertia[0, 1] * y + inertia[0, 2] * z,
        inertia[1, 0] * x + inertia[1, 1] * y + inertia[1, 2] * z,
        inertia[2, 0] * x + inertia[2, 1] * y + inertia[2, 2] * z,
    )


@njit(cache=True)
def _forward_pass(model, q, dq, ddq, g_scale, f_ext, w):
    r"""Newton-Euler outward pass: link velocities and accelerations in link frames.

    For link i (frame i, :math:`u_i` = joint axis, :math:`r_i` = origin i from origin i-1,
    :math:`R_i` = rotation of frame i in frame i-1):

    .. math::
        \omega_i = R_i^T \omega_{i-1} + u_i \dot q_i, \quad
        \dot\omega_i = R_i^T \dot\omega_{i-1} + u_i \ddot q_i
            + (R_i^T \omega_{i-1}) \times u_i \dot q_i,

        a_i = R_i^T a_{i-1} + \dot\omega_i \times r_i + \omega_i \times (\omega_i \times r_i),
        \quad a_{c,i} = a_i + \dot\omega_i \times c_i + \omega_i \times (\omega_i \times c_i),

    with :math:`a_0 = -g` (gravity as a base acceleration). Stores per link
    ``cos, sin, omega, domega, a_c`` in ``w`` (7, 11) and returns ``f_ext`` in frame 7.
    """
    B = model.base
    gx = -g_scale * model.gravity[0]
    gy = -g_scale * model.gravity[1]
    gz = -g_scale * model.gravity[2]
    # Base frame quantities: R_base^T (-g) and R_base^T f_ext.
    ax = B[0, 0] * gx + B[1, 0] * gy + B[2, 0] * gz
    ay = B[0, 1] * gx + B[1, 1] * gy + B[2, 1] * gz
    az = B[0, 2] * gx + B[1, 2] * gy + B[2, 2] * gz
    fx = B[0, 0] * f_ext[0] + B[1, 0] * f_ext[1] + B[2, 0] * f_ext[2]
    fy = B[0, 1] * f_ext[0] + B[1, 1] * f_ext[1] + B[2, 1] * f_ext[2]
    fz = B[0, 2] * f_ext[0] + B[1, 2] * f_ext[1] + B[2, 2] * f_ext[2]
    wx = wy = wz = 0.0
    dwx = dwy = dwz = 0.0
    for i in range(7):
        theta = model.dh[i, 3] + q[i]
        ct = np.cos(theta)
        st = np.sin(theta)
        ca = model.cos_alpha[i]
        sa = model.sin_alpha[i]
        uy = sa
        uz = ca
        r = model.r[i]
        c = model.com[i]
        pwx, pwy, pwz = _rot_t(ct, st, ca, sa, wx, wy, wz)
        wx, wy, wz = pwx, pwy + uy * dq[i], pwz + uz * dq[i]
        dwx, dwy, dwz = _rot_t(ct, st, ca, sa, dwx, dwy, dwz)
        cx, cy, cz = _cross(pwx, pwy, pwz, 0.0, uy * dq[i], uz * dq[i])
        dwx += cx
        dwy += uy * ddq[i] + cy
        dwz += uz * ddq[i] + cz
        ax, ay, az = _rot_t(ct, st, ca, sa, ax, ay, az)
        t1 = _cross(dwx, dwy, dwz, r[0], r[1], r[2])
        t2 = _cross(wx, wy, wz, r[0], r[1], r[2])
        t3 = _cross(wx, wy, wz, t2[0], t2[1], t2[2])
        ax += t1[0] + t3[0]
        ay += t1[1] + t3[1]
        az += t1[2] + t3[2]
        t1 = _cross(dwx, dwy, dwz, c[0], c[1], c[2])
        t2 = _cross(wx, wy, wz, c[0], c[1], c[2])
        t3 = _cross(wx, wy, wz, t2[0], t2[1], t2[2])
        fx, fy, fz = _rot_t(ct, st, ca, sa, fx, fy, fz)
        row = w[i]
        row[0] = ct
        row[1] = st
        row[2] = wx
        row[3] = wy
        row[4] = wz
        row[5] = dwx
        row[6] = dwy
        row[7] = dwz
        row[8] = ax + t1[0] + t3[0]
        row[9] = ay + t1[1] + t3[1]
        row[10] = az + t1[2] + t3[2]
    return fx, fy, fz


@njit(cache=True)
def _backward_pass(model, w, fx, fy, fz, tau):
    r"""Newton-Euler inward pass: joint torques from link forces and moments.

    With :math:`f_i, n_i` the force and moment (about origin i-1) that link i-1 exerts on
    link i, in frame i:

    .. math::
        f_i = R_{i+1} f_{i+1} + m_i a_{c,i}, \quad
        n_i = R_{i+1} n_{i+1} + (r_i + c_i) \times f_i - c_i \times R_{i+1} f_{i+1}
            + I_i \dot\omega_i + \omega_i \times I_i \omega_i,
        \quad \tau_i = u_i \cdot n_i,

    starting from :math:`f_8 = -f_{ext}` (in frame 7) and :math:`n_8 = 0`.
    """
    fx, fy, fz = -fx, -fy, -fz
    nx = ny = nz = 0.0
    for i in range(6, -1, -1):
        if i < 6:
            # Bring link i+1's force and moment into frame i.
            row = w[i + 1]
            ca = model.cos_alpha[i + 1]
            sa = model.sin_alpha[i + 1]
            fx, fy, fz = _rot(row[0], row[1], ca, sa, fx, fy, fz)
            nx, ny, nz = _rot(row[0], row[1], ca, sa, nx, ny, nz)
        row = w[i]
        m = model.mass[i]
        r = model.r[i]
        c = model.com[i]
        inertia = model.inertia[i]
        gx = fx + m * row[8]
        gy = fy + m * row[9]
        gz = fz + m * row[10]
        t1 = _cross(r[0] + c[0], r[1] + c[1], r[2] + c[2], gx, gy, gz)
        t2 = _cross(c[0], c[1], c[2], fx, fy, fz)
        t3 = _inertia_times(inertia, row[5], row[6], row[7])
        iw = _inertia_times(inertia, row[2], row[3], row[4])
        t4 = _cross(row[2], row[3], row[4], iw[0], iw[1], iw[2])
        nx += t1[0] - t2[0] + t3[0] + t4[0]
        ny += t1[1] - t2[1] + t3[1] + t4[1]
        nz += t1[2] - t2[2] + t3[2] + t4[2]
        fx, fy, fz = gx, gy, gz
        tau[i] = model.sin_alpha[i] * ny + model.cos_alpha[i] * nz


@njit(cache=True)
def rnea_into(model, q, dq, ddq, g_scale, f_ext, work, tau):
    """Newton-Euler torques with gravity scaled by ``g_scale`` (0 or 1), into ``tau`` (7,)."""
    w = work[:_RNEA_WORK].reshape((7, 11))
    fx, fy, fz = _forward_pass(model, q, dq, ddq, g_scale, f_ext, w)
    _backward_pass(model, w, fx, fy, fz, tau)
    return tau


@njit(cache=True)
def inverse_dynamics_into(model, q, dq, ddq, f_ext, work, tau):
    r""":math:`\tau = M \ddot q + C \dot q + G - J_v^T f_{ext}` (paper Eq. 1) into ``tau``."""
    return rnea_into(model, q, dq, ddq, 1.0, f_ext, work, tau)


@njit(cache=True)
def inverse_dynamics(model, q, dq, ddq, f_ext):
    """Joint torques (7,) for motion ``(q, dq, ddq)`` under hand force ``f_ext`` (Eq. 1)."""
    work = np.empty(_RNEA_WORK)
    return rnea_into(model, q, dq, ddq, 1.0, f_ext, work, np.empty(7))


@njit(cache=True)
def gravity(model, q):
    """Gravity torques :math:`G(q)` (7,): Newton-Euler at rest with no hand force."""
    zero = np.zeros(7)
    work = np.empty(_RNEA_WORK)
    return rnea_into(model, q, zero, zero, 1.0, zero[:3], work, np.empty(7))


@njit(cache=True)
def bias_into(model, q, dq, f_ext, work, out):
    r"""Bias torques :math:`h = C \dot q + G - J_v^T f_{ext}` into ``out`` (7,)."""
    zero = work[_RNEA_WORK + _CRBA_WORK : _RNEA_WORK + _CRBA_WORK + 7]
    zero[:] = 0.0
    return rnea_into(model, q, dq, zero, 1.0, f_ext, work, out)


@njit(cache=True, inline="always")
def _add_shift(out, m, dx, dy, dz):
    """Add the parallel-axis term :math:`m (|d|^2 E - d d^T)` to ``out`` (3, 3) in place."""
    d2 = dx * dx + dy * dy + dz * dz
    out[0, 0] += m * (d2 - dx * dx)
    out[1, 1] += m * (d2 - dy * dy)
    out[2, 2] += m * (d2 - dz * dz)
    out[0, 1] -= m * dx * dy
    out[1, 0] -= m * dx * dy
    out[0, 2] -= m * dx * dz
    out[2, 0] -= m * dx * dz
    out[1, 2] -= m * dy * dz
    out[2, 1] -= m * dy * dz


@njit(cache=True, inline="always")
def _add_rotated(out, R, Ib):
    """Add :math:`R I_b R^T` (a body inertia turned into the root frame) to ``out`` in place."""
    for a in range(3):
        for b in range(3):
            s = 0.0
            for k in range(3):
                t = R[b, 0] * Ib[k, 0] + R[b, 1] * Ib[k, 1] + R[b, 2] * Ib[k, 2]
                s += R[a, k] * t
            out[a, b] += s


@njit(cache=True)
def mass_matrix_into(model, q, work, M):
    r"""Joint-space inertia :math:`M(q)` (paper Eq. 1) by composite rigid bodies, into ``M``.

    Going from the hand inwards, the composite body :math:`j..7` (mass :math:`m^c_j`, centre
    :math:`c^c_j`, inertia :math:`I^c_j` about it, root frame) gets, for a unit acceleration
    of joint j about :math:`z_{j-1}` through :math:`o_{j-1}`, the force and moment

    .. math:: F_j = m^c_j \, z_{j-1} \times (c^c_j - o_{j-1}), \quad
              N_j = I^c_j z_{j-1} + (c^c_j - o_{j-1}) \times F_j,

    and :math:`M_{ij} = z_{i-1} \cdot (N_j + (o_{j-1} - o_{i-1}) \times F_j)` for i <= j.
    """
    base = _RNEA_WORK
    rot = work[base : base + 72].reshape((8, 3, 3))
    pos = work[base + 72 : base + 96].reshape((8, 3))
    Ic = work[base + 96 : base + 105].reshape((3, 3))
    frames_into(model, q, rot, pos)
    Ic[:, :] = 0.0
    mc = 0.0
    ccx = ccy = ccz = 0.0
    for j in range(6, -1, -1):
        m = model.mass[j]
        R = rot[j + 1]
        cb = model.com[j]
        px = pos[j + 1, 0] + R[0, 0] * cb[0] + R[0, 1] * cb[1] + R[0, 2] * cb[2]
        py = pos[j + 1, 1] + R[1, 0] * cb[0] + R[1, 1] * cb[1] + R[1, 2] * cb[2]
        pz = pos[j + 1, 2] + R[2, 0] * cb[0] + R[2, 1] * cb[1] + R[2, 2] * cb[2]
        m_new = mc + m
        if m > 0.0:
            nx = (mc * ccx + m * px) / m_new
            ny = (mc * ccy + m * py) / m_new
            nz = (mc * ccz + m * pz) / m_new
            if mc > 0.0:
                _add_shift(Ic, mc, ccx - nx, ccy - ny, ccz - nz)
            _add_shift(Ic, m, px - nx, py - ny, pz - nz)
            _add_rotated(Ic, R, model.inertia[j])
            mc, ccx, ccy, ccz = m_new, nx, ny, nz
        zx, zy, zz = rot[j, 0, 2], rot[j, 1, 2], rot[j, 2, 2]
        dx, dy, dz = ccx - pos[j, 0], ccy - pos[j, 1], ccz - pos[j, 2]
        Fx, Fy, Fz = _cross(zx, zy, zz, dx, dy, dz)
        Fx, Fy, Fz = mc * Fx, mc * Fy, mc * Fz
        Nx, Ny, Nz = _inertia_times(Ic, zx, zy, zz)
        t = _cross(dx, dy, dz, Fx, Fy, Fz)
        Nx, Ny, Nz = Nx + t[0], Ny + t[1], Nz + t[2]
        for i in range(j + 1):
            e = _cross(
                pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1], pos[j, 2] - pos[i, 2], Fx, Fy, Fz
            )
            v = rot[i, 0, 2] * (Nx + e[0]) + rot[i, 1, 2] * (Ny + e[1]) + rot[i, 2, 2] * (Nz + e[2])
            M[i, j] = v
            M[j, i] = v
    return M


@njit(cache=True)
def mass_matrix(model, q):
    """Joint-space inertia matrix :math:`M(q)` (7, 7), symmetric positive definite."""
    return mass_matrix_into(model, q, np.empty(work_size()), np.empty((7, 7)))


@njit(cache=True)
def cholesky_solve_into(A, b):
    """Solve :math:`A x = b` for symmetric positive definite ``A`` in place.

    ``A`` is overwritten by its Cholesky factor :math:`L` (lower, :math:`A = L L^T`) and
    ``b`` by :math:`x`. Returns False if ``A`` is not positive definite.
    """
    n = b.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        d = np.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= A[k, i] * b[k]
        b[i] = s / A[i, i]
    return True


@njit(cache=True)
def forward_dynamics_into(model, q, dq, tau, f_ext, work, ddq):
    r"""Joint accelerations :math:`\ddot q = M^{-1}(\tau - C \dot q - G + J_v^T f_{ext})`.

    Paper Eq. (1) solved for :math:`\ddot q`; written into ``ddq`` (7,). Returns False
    (``ddq`` undefined) if M is not positive definite, which a valid model never gives.
    """
    off = _RNEA_WORK + _CRBA_WORK + 7
    M = work[off : off + 49].reshape((7, 7))
    bias_into(model, q, dq, f_ext, work, ddq)
    for i in range(7):
        ddq[i] = tau[i] - ddq[i]
    mass_matrix_into(model, q, work, M)
    return cholesky_solve_into(M, ddq)


@njit(cache=True)
def forward_dynamics(model, q, dq, tau, f_ext):
    """Joint accelerations (7,) under torques ``tau`` and hand force ``f_ext`` (Eq. 1)."""
    ddq = np.empty(7)
    forward_dynamics_into(model, q, dq, tau, f_ext, np.empty(work_size()), ddq)
    return ddq


__all__ = [
    "bias_into",
    "cholesky_solve_into",
    "coriolis_matrix",
    "forward_dynamics",
    "forward_dynamics_into",
    "gravity",
    "inverse_dynamics",
    "inverse_dynamics_into",
    "mass_matrix",
    "mass_matrix_into",
    "rnea_into",
    "work_size",
]
