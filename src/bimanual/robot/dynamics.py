r"""Rigid-body dynamics of a 7-joint DH arm (paper Eq. 1/14), as numba kernels.

.. math:: M(q) \ddot q + C(q, \dot q) \dot q + G(q) - J_v(q)^T f_{ext} = \tau

``f_ext`` (3,) is the force the environment applies at the hand origin, in the root frame
(the paper's :math:`\tau_{ext} = J^T F` with :math:`F = -f_{ext}` the force the hand exerts
on the object). Gravity is the model's root-frame vector (0, 0, -9.81) m/s^2.

Every algorithm has one name and takes the arm's :class:`~bimanual.robot.model.ArmModel`
and an :class:`~bimanual.robot.model.ArmData` (``arm_data()``), after Pinocchio's model /
data split: :func:`prepare` evaluates the chain of a state ``q`` (link sines and cosines,
frames) into ``data``, and the algorithms then run at that state: :func:`rnea` (inverse
dynamics, the recursive Newton-Euler algorithm in DH link frames over scalars),
:func:`gravity`, :func:`mass_matrix` (composite rigid bodies in the root frame) and
:func:`forward_dynamics` (:math:`M \ddot q = \tau - h` by Cholesky). A state
that needs the hand, its Jacobian and the dynamics pays for its chain once. Newton-Euler and
gravity need only the link trig (:func:`~bimanual.robot.kinematics.link_trig`), the mass
matrix the frames too.

The kernels write into their caller's arrays and are compiled without reference counting
(:mod:`bimanual._jit`), so they return nothing but scalars; the allocating forms are the
methods of :class:`bimanual.robot.Arm`.

References
----------
.. [1] J. J. Craig, *Introduction to Robotics*, ch. 6 (Newton-Euler in link frames).
.. [2] R. Featherstone, *Rigid Body Dynamics Algorithms*, ch. 6 (composite rigid bodies).
"""

from __future__ import annotations

import numpy as np

from bimanual._jit import inline_kernel, kernel
from bimanual.robot.kinematics import frames, link_trig


@inline_kernel
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@inline_kernel
def _rot_t(ct, st, ca, sa, x, y, z):
    """``R^T v`` for the DH link rotation ``R = Rz(theta) Rx(alpha)``: frame i-1 -> frame i."""
    return ct * x + st * y, -st * ca * x + ct * ca * y + sa * z, st * sa * x - ct * sa * y + ca * z


@inline_kernel
def _rot(ct, st, ca, sa, x, y, z):
    """``R v`` for the DH link rotation ``R = Rz(theta) Rx(alpha)``: frame i -> frame i-1."""
    return ct * x - st * ca * y + st * sa * z, st * x + ct * ca * y - ct * sa * z, sa * y + ca * z


@inline_kernel
def _inertia_times(inertia, i, x, y, z):
    """``inertia[i] @ (x, y, z)`` without making a view of ``inertia[i]``."""
    return (
        inertia[i, 0, 0] * x + inertia[i, 0, 1] * y + inertia[i, 0, 2] * z,
        inertia[i, 1, 0] * x + inertia[i, 1, 1] * y + inertia[i, 1, 2] * z,
        inertia[i, 2, 0] * x + inertia[i, 2, 1] * y + inertia[i, 2, 2] * z,
    )


@inline_kernel
def _forward_pass(model, data, dq, ddq, f_ext):
    r"""Newton-Euler outward pass: link velocities and accelerations in link frames.

    For link i (frame i, :math:`u_i` = joint axis, :math:`r_i` = origin i from origin i-1,
    :math:`R_i` = rotation of frame i in frame i-1):

    .. math::
        \omega_i = R_i^T \omega_{i-1} + u_i \dot q_i, \quad
        \dot\omega_i = R_i^T \dot\omega_{i-1} + u_i \ddot q_i
            + (R_i^T \omega_{i-1}) \times u_i \dot q_i,

        a_i = R_i^T a_{i-1} + \dot\omega_i \times r_i + \omega_i \times (\omega_i \times r_i),
        \quad a_{c,i} = a_i + \dot\omega_i \times c_i + \omega_i \times (\omega_i \times c_i),

    with :math:`a_0 = -g` (gravity as a base acceleration). Reads ``data.trig``, writes
    ``data.omega``, ``data.domega`` and ``data.acc_com`` (:math:`a_{c,i}`), and returns
    ``f_ext`` in frame 7.
    """
    trig, omega, domega, acc_com = data.trig, data.omega, data.domega, data.acc_com
    B = model.base
    gx = -model.gravity[0]
    gy = -model.gravity[1]
    gz = -model.gravity[2]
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
        ct = trig[i, 0]
        st = trig[i, 1]
        ca = model.cos_alpha[i]
        sa = model.sin_alpha[i]
        uy = sa
        uz = ca
        # Scalars, not row views: a view costs a reference-count update in numba.
        rx, ry, rz = model.r[i, 0], model.r[i, 1], model.r[i, 2]
        cx_, cy_, cz_ = model.com[i, 0], model.com[i, 1], model.com[i, 2]
        pwx, pwy, pwz = _rot_t(ct, st, ca, sa, wx, wy, wz)
        wx, wy, wz = pwx, pwy + uy * dq[i], pwz + uz * dq[i]
        dwx, dwy, dwz = _rot_t(ct, st, ca, sa, dwx, dwy, dwz)
        cx, cy, cz = _cross(pwx, pwy, pwz, 0.0, uy * dq[i], uz * dq[i])
        dwx += cx
        dwy += uy * ddq[i] + cy
        dwz += uz * ddq[i] + cz
        ax, ay, az = _rot_t(ct, st, ca, sa, ax, ay, az)
        t1 = _cross(dwx, dwy, dwz, rx, ry, rz)
        t2 = _cross(wx, wy, wz, rx, ry, rz)
        t3 = _cross(wx, wy, wz, t2[0], t2[1], t2[2])
        ax += t1[0] + t3[0]
        ay += t1[1] + t3[1]
        az += t1[2] + t3[2]
        t1 = _cross(dwx, dwy, dwz, cx_, cy_, cz_)
        t2 = _cross(wx, wy, wz, cx_, cy_, cz_)
        t3 = _cross(wx, wy, wz, t2[0], t2[1], t2[2])
        fx, fy, fz = _rot_t(ct, st, ca, sa, fx, fy, fz)
        omega[i, 0] = wx
        omega[i, 1] = wy
        omega[i, 2] = wz
        domega[i, 0] = dwx
        domega[i, 1] = dwy
        domega[i, 2] = dwz
        acc_com[i, 0] = ax + t1[0] + t3[0]
        acc_com[i, 1] = ay + t1[1] + t3[1]
        acc_com[i, 2] = az + t1[2] + t3[2]
    return fx, fy, fz


@inline_kernel
def _backward_pass(model, data, fx, fy, fz, tau):
    r"""Newton-Euler inward pass: joint torques from link forces and moments.

    With :math:`f_i, n_i` the force and moment (about origin i-1) that link i-1 exerts on
    link i, in frame i:

    .. math::
        f_i = R_{i+1} f_{i+1} + m_i a_{c,i}, \quad
        n_i = R_{i+1} n_{i+1} + (r_i + c_i) \times f_i - c_i \times R_{i+1} f_{i+1}
            + I_i \dot\omega_i + \omega_i \times I_i \omega_i,
        \quad \tau_i = u_i \cdot n_i,

    starting from :math:`f_8 = -f_{ext}` (in frame 7) and :math:`n_8 = 0`. Reads
    ``data.trig`` and what :func:`_forward_pass` left in ``data``; writes ``tau``.
    """
    trig, omega, domega, acc_com = data.trig, data.omega, data.domega, data.acc_com
    fx, fy, fz = -fx, -fy, -fz
    nx = ny = nz = 0.0
    for i in range(6, -1, -1):
        if i < 6:
            # Bring link i+1's force and moment into frame i.
            ct = trig[i + 1, 0]
            st = trig[i + 1, 1]
            ca = model.cos_alpha[i + 1]
            sa = model.sin_alpha[i + 1]
            fx, fy, fz = _rot(ct, st, ca, sa, fx, fy, fz)
            nx, ny, nz = _rot(ct, st, ca, sa, nx, ny, nz)
        m = model.mass[i]
        cx_, cy_, cz_ = model.com[i, 0], model.com[i, 1], model.com[i, 2]
        wx, wy, wz = omega[i, 0], omega[i, 1], omega[i, 2]
        gx = fx + m * acc_com[i, 0]
        gy = fy + m * acc_com[i, 1]
        gz = fz + m * acc_com[i, 2]
        t1 = _cross(model.r[i, 0] + cx_, model.r[i, 1] + cy_, model.r[i, 2] + cz_, gx, gy, gz)
        t2 = _cross(cx_, cy_, cz_, fx, fy, fz)
        t3 = _inertia_times(model.inertia, i, domega[i, 0], domega[i, 1], domega[i, 2])
        iw = _inertia_times(model.inertia, i, wx, wy, wz)
        t4 = _cross(wx, wy, wz, iw[0], iw[1], iw[2])
        nx += t1[0] - t2[0] + t3[0] + t4[0]
        ny += t1[1] - t2[1] + t3[1] + t4[1]
        nz += t1[2] - t2[2] + t3[2] + t4[2]
        fx, fy, fz = gx, gy, gz
        tau[i] = model.sin_alpha[i] * ny + model.cos_alpha[i] * nz


@inline_kernel
def prepare(model, data, q):
    """Evaluate the chain at ``q`` into ``data``: link trig, then the frames 0..7.

    Writes ``data.trig`` (:func:`~bimanual.robot.kinematics.link_trig`), ``data.rot`` and
    ``data.pos`` (:func:`~bimanual.robot.kinematics.frames`): everything :func:`rnea`,
    :func:`gravity`, :func:`mass_matrix`, :func:`forward_dynamics` and
    :func:`~bimanual.robot.kinematics.hand_and_jacobian` read.
    """
    link_trig(model, data, q)
    frames(model, data)


@inline_kernel
def rnea(model, data, dq, ddq, f_ext, tau):
    r"""Inverse dynamics by recursive Newton-Euler (paper Eq. 1), into ``tau`` (7,).

    .. math:: \tau = M(q) \ddot q + C(q, \dot q) \dot q + G(q) - J_v(q)^T f_{ext}

    :math:`M` includes the drives' ``model.armature`` :math:`M_r` (Pinocchio's convention):
    the links' Newton-Euler torque plus :math:`M_r \ddot q`, the torque the motors spend on
    their own rotors.

    at the state whose link trig is in ``data.trig`` (:func:`prepare`, or
    :func:`~bimanual.robot.kinematics.link_trig` alone: no frames needed); the outward pass
    of :func:`_forward_pass` then the inward pass of :func:`_backward_pass`. Writes
    ``data.omega``, ``data.domega``, ``data.acc_com`` and ``tau``.
    """
    fx, fy, fz = _forward_pass(model, data, dq, ddq, f_ext)
    _backward_pass(model, data, fx, fy, fz, tau)
    for i in range(7):
        s = 0.0
        for j in range(7):
            s += model.armature[i, j] * ddq[j]
        tau[i] += s


@kernel
def gravity(model, data, tau):
    r"""Gravity torques :math:`G(q)` into ``tau`` (7,): :func:`rnea` at rest, no hand force.

    .. math:: G(q) = \tau(q, \dot q = 0, \ddot q = 0, f_{ext} = 0)

    Reads ``data.trig`` (as :func:`rnea`); zeroes and reads ``data.zero``.
    """
    zero = data.zero
    zero[:] = 0.0
    rnea(model, data, zero, zero, zero[:3], tau)


@inline_kernel
def _com_in_root(rot, pos, k, x, y, z):
    """``rot[k] @ (x, y, z) + pos[k]``: a point of link frame k in the root frame."""
    return (
        rot[k, 0, 0] * x + rot[k, 0, 1] * y + rot[k, 0, 2] * z + pos[k, 0],
        rot[k, 1, 0] * x + rot[k, 1, 1] * y + rot[k, 1, 2] * z + pos[k, 1],
        rot[k, 2, 0] * x + rot[k, 2, 1] * y + rot[k, 2, 2] * z + pos[k, 2],
    )


@inline_kernel
def _shifted(c, m, dx, dy, dz):
    r"""The 3x3 inertia ``c`` (9 scalars, row-major) plus :math:`m (|d|^2 E - d d^T)`.

    The parallel-axis term of a mass ``m`` at ``d`` from the new centre.
    """
    d2 = dx * dx + dy * dy + dz * dz
    xy, xz, yz = m * dx * dy, m * dx * dz, m * dy * dz
    return (
        c[0] + m * (d2 - dx * dx),
        c[1] - xy,
        c[2] - xz,
        c[3] - xy,
        c[4] + m * (d2 - dy * dy),
        c[5] - yz,
        c[6] - xz,
        c[7] - yz,
        c[8] + m * (d2 - dz * dz),
    )


@inline_kernel
def _rotated_added(c, rot, k, inertia, j):
    r"""The 3x3 inertia ``c`` (9 scalars) plus :math:`R I_b R^T` (body inertia, root frame).

    ``R = rot[k]``, ``I_b = inertia[j]``: :math:`T = R I_b` first, then :math:`T R^T`, each
    entry summed in index order.
    """
    r00, r01, r02 = rot[k, 0, 0], rot[k, 0, 1], rot[k, 0, 2]
    r10, r11, r12 = rot[k, 1, 0], rot[k, 1, 1], rot[k, 1, 2]
    r20, r21, r22 = rot[k, 2, 0], rot[k, 2, 1], rot[k, 2, 2]
    i00, i01, i02 = inertia[j, 0, 0], inertia[j, 0, 1], inertia[j, 0, 2]
    i10, i11, i12 = inertia[j, 1, 0], inertia[j, 1, 1], inertia[j, 1, 2]
    i20, i21, i22 = inertia[j, 2, 0], inertia[j, 2, 1], inertia[j, 2, 2]
    t00 = r00 * i00 + r01 * i10 + r02 * i20
    t01 = r00 * i01 + r01 * i11 + r02 * i21
    t02 = r00 * i02 + r01 * i12 + r02 * i22
    t10 = r10 * i00 + r11 * i10 + r12 * i20
    t11 = r10 * i01 + r11 * i11 + r12 * i21
    t12 = r10 * i02 + r11 * i12 + r12 * i22
    t20 = r20 * i00 + r21 * i10 + r22 * i20
    t21 = r20 * i01 + r21 * i11 + r22 * i21
    t22 = r20 * i02 + r21 * i12 + r22 * i22
    return (
        c[0] + (t00 * r00 + t01 * r01 + t02 * r02),
        c[1] + (t00 * r10 + t01 * r11 + t02 * r12),
        c[2] + (t00 * r20 + t01 * r21 + t02 * r22),
        c[3] + (t10 * r00 + t11 * r01 + t12 * r02),
        c[4] + (t10 * r10 + t11 * r11 + t12 * r12),
        c[5] + (t10 * r20 + t11 * r21 + t12 * r22),
        c[6] + (t20 * r00 + t21 * r01 + t22 * r02),
        c[7] + (t20 * r10 + t21 * r11 + t22 * r12),
        c[8] + (t20 * r20 + t21 * r21 + t22 * r22),
    )


@inline_kernel
def mass_matrix(model, data, M):
    r"""Joint-space inertia :math:`M(q)` (paper Eq. 1) by composite rigid bodies, into ``M``.

    Going from the hand inwards, the composite body :math:`j..7` (mass :math:`m^c_j`, centre
    :math:`c^c_j`, inertia :math:`I^c_j` about it, root frame) gets, for a unit acceleration
    of joint j about :math:`z_{j-1}` through :math:`o_{j-1}`, the force and moment

    .. math:: F_j = m^c_j \, z_{j-1} \times (c^c_j - o_{j-1}), \quad
              N_j = I^c_j z_{j-1} + (c^c_j - o_{j-1}) \times F_j,

    and :math:`M_{ij} = z_{i-1} \cdot (N_j + (o_{j-1} - o_{i-1}) \times F_j)` for i <= j,
    plus the drives' ``model.armature``.
    Reads the frames ``data.rot``, ``data.pos`` (:func:`prepare`) and writes ``M`` (7, 7).

    :math:`I^c_j` is kept in nine scalars, not an array: a store into scratch memory makes
    the compiler reload every frame entry read after it (it cannot prove they do not
    alias), and that cost a third of the kernel. The arithmetic, and so every rounding, is
    the array form's.
    """
    rot, pos = data.rot, data.pos
    c = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    mc = 0.0
    ccx = ccy = ccz = 0.0
    for j in range(6, -1, -1):
        m = model.mass[j]
        # Link j's centre of mass in the root frame (index, no row views: see _forward_pass).
        cx, cy, cz = model.com[j, 0], model.com[j, 1], model.com[j, 2]
        px, py, pz = _com_in_root(rot, pos, j + 1, cx, cy, cz)
        m_new = mc + m
        if m > 0.0:
            nx = (mc * ccx + m * px) / m_new
            ny = (mc * ccy + m * py) / m_new
            nz = (mc * ccz + m * pz) / m_new
            if mc > 0.0:
                c = _shifted(c, mc, ccx - nx, ccy - ny, ccz - nz)
            c = _shifted(c, m, px - nx, py - ny, pz - nz)
            c = _rotated_added(c, rot, j + 1, model.inertia, j)
            mc, ccx, ccy, ccz = m_new, nx, ny, nz
        zx, zy, zz = rot[j, 0, 2], rot[j, 1, 2], rot[j, 2, 2]
        ox, oy, oz = pos[j, 0], pos[j, 1], pos[j, 2]
        dx, dy, dz = ccx - ox, ccy - oy, ccz - oz
        Fx, Fy, Fz = _cross(zx, zy, zz, dx, dy, dz)
        Fx, Fy, Fz = mc * Fx, mc * Fy, mc * Fz
        t = _cross(dx, dy, dz, Fx, Fy, Fz)
        Nx = c[0] * zx + c[1] * zy + c[2] * zz + t[0]
        Ny = c[3] * zx + c[4] * zy + c[5] * zz + t[1]
        Nz = c[6] * zx + c[7] * zy + c[8] * zz + t[2]
        for i in range(j + 1):
            e = _cross(ox - pos[i, 0], oy - pos[i, 1], oz - pos[i, 2], Fx, Fy, Fz)
            v = rot[i, 0, 2] * (Nx + e[0]) + rot[i, 1, 2] * (Ny + e[1]) + rot[i, 2, 2] * (Nz + e[2])
            M[i, j] = v + model.armature[i, j]
            M[j, i] = v + model.armature[j, i]


@inline_kernel
def forward_dynamics(model, data, dq, tau, f_ext, ddq):
    r"""Joint accelerations :math:`\ddot q = M^{-1}(\tau - h)` into ``ddq`` (7,).

    .. math:: \ddot q = M(q)^{-1} \left(\tau - h\right), \quad
              h = C(q, \dot q) \dot q + G(q) - J_v(q)^T f_{ext}

    Paper Eq. (1) solved for :math:`\ddot q`, at the state prepared in ``data``
    (:func:`prepare`): the bias ``h`` by Newton-Euler at :math:`\ddot q = 0` (``data.zero``;
    :func:`rnea` without its drives' term :math:`M_r \ddot q`, which is zero here), M from
    :func:`mass_matrix` into ``data.mass``, then Cholesky (``data.mass`` left holding the
    factor; :func:`cholesky_solve` with the size fixed at 7, so that the compiler unrolls
    it). Returns False (``ddq`` undefined) if M is not positive definite, which a valid model
    never gives.
    """
    zero = data.zero
    zero[:] = 0.0
    fx, fy, fz = _forward_pass(model, data, dq, zero, f_ext)
    _backward_pass(model, data, fx, fy, fz, ddq)
    for i in range(7):
        ddq[i] = tau[i] - ddq[i]
    M = data.mass
    mass_matrix(model, data, M)
    if not _factor(M, 7):
        return False
    _substitute(M, ddq, 7)
    return True


@inline_kernel
def cholesky_solve(A, b):
    r"""Solve :math:`A x = b` for symmetric positive definite ``A`` in place, by Cholesky.

    .. math:: A = L L^T, \quad L y = b, \quad L^T x = y

    ``A`` is overwritten by its Cholesky factor :math:`L` (lower, :math:`A = L L^T`,
    :func:`cholesky_factor`) and ``b`` by :math:`x` (:func:`cholesky_substitute`). Returns
    False if ``A`` is not positive definite.
    """
    if not cholesky_factor(A):
        return False
    cholesky_substitute(A, b)
    return True


@inline_kernel
def cholesky_factor(A):
    """``A`` (n, n) overwritten by its lower Cholesky factor; False if not positive definite."""
    return _factor(A, A.shape[0])


@inline_kernel
def cholesky_substitute(L, b):
    """``b`` <- :math:`(L L^T)^{-1} b` with ``L`` from :func:`cholesky_factor`: one factor
    serves any number of right-hand sides."""
    _substitute(L, b, b.shape[0])


@inline_kernel
def _factor(A, n):
    r""":func:`cholesky_factor` of the leading ``n`` x ``n`` block of ``A``.

    .. math:: L_{jj} = \sqrt{A_{jj} - \textstyle\sum_{k<j} L_{jk}^2}, \quad
              L_{ij} = (A_{ij} - \textstyle\sum_{k<j} L_{ik} L_{jk}) / L_{jj}, \; i > j

    ``n`` is an argument so that a caller that knows it (:func:`forward_dynamics`, 7) lets
    the compiler unroll the loops (measured 30% faster than with the array's shape).
    """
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
    return True


@inline_kernel
def _substitute(L, b, n):
    r""":func:`cholesky_substitute` for ``n`` unknowns: :math:`L y = b`, then :math:`L^T x = y`."""
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * b[k]
        b[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= L[k, i] * b[k]
        b[i] = s / L[i, i]


@inline_kernel
def _bilinear_forward(model, data, dq, v, a, hand_acc):
    r"""The outward pass of :func:`rnea_bilinear`: Newton-Euler with a second velocity ``v``.

    Link i's angular velocity :math:`\omega_i` comes from :math:`\dot q` as in
    :func:`_forward_pass`, a second one :math:`\nu_i` from ``v``, and the products that
    Newton-Euler takes of :math:`\omega` with itself take one of each:

    .. math::
        \nu_i = R_i^T \nu_{i-1} + u_i v_i, \quad
        \alpha_i = R_i^T \alpha_{i-1} + u_i a_i + (R_i^T \omega_{i-1}) \times u_i v_i,

        a_i = R_i^T a_{i-1} + \alpha_i \times r_i + \nu_i \times (\omega_i \times r_i),

    so that :math:`a_i` is :math:`J a + \dot J v` of origin i, less gravity. Writes
    ``data.omega`` (:math:`\omega_i`), ``data.domega`` (:math:`\alpha_i`), ``data.acc_com``
    and, into the first three columns of ``data.mass``, the :math:`\nu_i` (row i; scratch
    that :func:`_bilinear_backward` reads). ``hand_acc`` (3,) receives :math:`a_7` (frame 7).
    """
    trig, omega, domega, acc_com = data.trig, data.omega, data.domega, data.acc_com
    nu = data.mass  # (7, 7) scratch: row i, columns 0..2 hold nu_i
    B = model.base
    gx, gy, gz = -model.gravity[0], -model.gravity[1], -model.gravity[2]
    ax = B[0, 0] * gx + B[1, 0] * gy + B[2, 0] * gz
    ay = B[0, 1] * gx + B[1, 1] * gy + B[2, 1] * gz
    az = B[0, 2] * gx + B[1, 2] * gy + B[2, 2] * gz
    wx = wy = wz = 0.0
    nx = ny = nz = 0.0
    dwx = dwy = dwz = 0.0
    for i in range(7):
        ct, st = trig[i, 0], trig[i, 1]
        ca, sa = model.cos_alpha[i], model.sin_alpha[i]
        rx, ry, rz = model.r[i, 0], model.r[i, 1], model.r[i, 2]
        cx_, cy_, cz_ = model.com[i, 0], model.com[i, 1], model.com[i, 2]
        pwx, pwy, pwz = _rot_t(ct, st, ca, sa, wx, wy, wz)
        wx, wy, wz = pwx, pwy + sa * dq[i], pwz + ca * dq[i]
        nx, ny, nz = _rot_t(ct, st, ca, sa, nx, ny, nz)
        ny += sa * v[i]
        nz += ca * v[i]
        dwx, dwy, dwz = _rot_t(ct, st, ca, sa, dwx, dwy, dwz)
        cx, cy, cz = _cross(pwx, pwy, pwz, 0.0, sa * v[i], ca * v[i])
        dwx += cx
        dwy += sa * a[i] + cy
        dwz += ca * a[i] + cz
        ax, ay, az = _rot_t(ct, st, ca, sa, ax, ay, az)
        t1 = _cross(dwx, dwy, dwz, rx, ry, rz)
        t2 = _cross(wx, wy, wz, rx, ry, rz)
        t3 = _cross(nx, ny, nz, t2[0], t2[1], t2[2])
        ax += t1[0] + t3[0]
        ay += t1[1] + t3[1]
        az += t1[2] + t3[2]
        t1 = _cross(dwx, dwy, dwz, cx_, cy_, cz_)
        t2 = _cross(wx, wy, wz, cx_, cy_, cz_)
        t3 = _cross(nx, ny, nz, t2[0], t2[1], t2[2])
        omega[i, 0], omega[i, 1], omega[i, 2] = wx, wy, wz
        nu[i, 0], nu[i, 1], nu[i, 2] = nx, ny, nz
        domega[i, 0], domega[i, 1], domega[i, 2] = dwx, dwy, dwz
        acc_com[i, 0] = ax + t1[0] + t3[0]
        acc_com[i, 1] = ay + t1[1] + t3[1]
        acc_com[i, 2] = az + t1[2] + t3[2]
    hand_acc[0], hand_acc[1], hand_acc[2] = ax, ay, az


@inline_kernel
def _bilinear_backward(model, data, tau):
    r"""The inward pass of :func:`rnea_bilinear`, no hand force.

    As :func:`_backward_pass`, with the gyroscopic moment :math:`\omega \times I \omega`
    replaced by its symmetric bilinear form in :math:`\omega` and :math:`\nu`, the one
    that keeps :math:`\dot M - 2C` skew-symmetric:

    .. math:: \tfrac12 \left(\omega \times I \nu + \nu \times I \omega
              - I (\omega \times \nu)\right)
    """
    trig, omega, domega, acc_com, nu = data.trig, data.omega, data.domega, data.acc_com, data.mass
    fx = fy = fz = 0.0
    mx = my = mz = 0.0
    for i in range(6, -1, -1):
        if i < 6:
            ct, st = trig[i + 1, 0], trig[i + 1, 1]
            ca, sa = model.cos_alpha[i + 1], model.sin_alpha[i + 1]
            fx, fy, fz = _rot(ct, st, ca, sa, fx, fy, fz)
            mx, my, mz = _rot(ct, st, ca, sa, mx, my, mz)
        m = model.mass[i]
        cx_, cy_, cz_ = model.com[i, 0], model.com[i, 1], model.com[i, 2]
        wx, wy, wz = omega[i, 0], omega[i, 1], omega[i, 2]
        vx, vy, vz = nu[i, 0], nu[i, 1], nu[i, 2]
        gx = fx + m * acc_com[i, 0]
        gy = fy + m * acc_com[i, 1]
        gz = fz + m * acc_com[i, 2]
        t1 = _cross(model.r[i, 0] + cx_, model.r[i, 1] + cy_, model.r[i, 2] + cz_, gx, gy, gz)
        t2 = _cross(cx_, cy_, cz_, fx, fy, fz)
        t3 = _inertia_times(model.inertia, i, domega[i, 0], domega[i, 1], domega[i, 2])
        iw = _inertia_times(model.inertia, i, wx, wy, wz)
        iv = _inertia_times(model.inertia, i, vx, vy, vz)
        wv = _cross(wx, wy, wz, vx, vy, vz)
        iwv = _inertia_times(model.inertia, i, wv[0], wv[1], wv[2])
        g1 = _cross(wx, wy, wz, iv[0], iv[1], iv[2])
        g2 = _cross(vx, vy, vz, iw[0], iw[1], iw[2])
        mx += t1[0] - t2[0] + t3[0] + 0.5 * (g1[0] + g2[0] - iwv[0])
        my += t1[1] - t2[1] + t3[1] + 0.5 * (g1[1] + g2[1] - iwv[1])
        mz += t1[2] - t2[2] + t3[2] + 0.5 * (g1[2] + g2[2] - iwv[2])
        fx, fy, fz = gx, gy, gz
        tau[i] = model.sin_alpha[i] * my + model.cos_alpha[i] * mz


@kernel
def rnea_bilinear(model, data, dq, v, a, tau, hand_acc):
    r"""The passivity-based controllers' model torque, :math:`M(q) a + C(q, \dot q) v + G(q)`.

    .. math:: \tau = M(q)\,a + C(q, \dot q)\,v + G(q)

    with :math:`C` the Christoffel-form Coriolis matrix (:mod:`bimanual.robot.coriolis`), so
    that :math:`\dot M - 2C` is skew-symmetric: what the Slotine-Li and sliding-mode
    controllers' stability proofs need of the term :math:`C(q, \dot q)\,\dot q_r` (a
    Newton-Euler pass of :math:`v = \dot q` gives :math:`C \dot q` with any factorisation
    of it, and no other). One outward and one inward pass, after the modified Newton-Euler
    method of [3]_: :func:`_bilinear_forward`, :func:`_bilinear_backward`, plus the drives'
    :math:`M_r a`.

    ``hand_acc`` (3,) receives :math:`J_v a + \dot J_v v - g` of the hand origin, in the root
    frame: the regressor of a point mass held at the hand (:math:`Y = J_v^T` ``hand_acc``).
    Reads ``data.trig`` and the frames (:func:`prepare`); uses ``data.mass`` as scratch.

    References
    ----------
    .. [3] A. De Luca and L. Ferrajoli, "A modified Newton-Euler method for dynamic
       computations in robot fault detection and control", ICRA 2009.
    """
    _bilinear_forward(model, data, dq, v, a, hand_acc)
    _bilinear_backward(model, data, tau)
    for i in range(7):
        s = 0.0
        for j in range(7):
            s += model.armature[i, j] * a[j]
        tau[i] += s
    R = data.rot
    x, y, z = hand_acc[0], hand_acc[1], hand_acc[2]
    for k in range(3):
        hand_acc[k] = R[7, k, 0] * x + R[7, k, 1] * y + R[7, k, 2] * z
