r"""Forward kinematics and the geometric Jacobian of a 7-joint DH arm, as numba kernels.

Every function takes an :class:`~bimanual.robot.model.ArmModel` first and works in the iCub
root frame: the model's ``base`` already folds H0 and the torso links at q = 0. The chain
that the dynamics share is computed into an :class:`~bimanual.robot.model.ArmData`
(:func:`link_trig`, then :func:`frames`; :func:`bimanual.robot.dynamics.prepare` does both);
:func:`fk` and :func:`jacobian` make their own pass for the IK. Every kernel writes into its
caller's arrays and allocates nothing (compiled without reference counting, see
:mod:`bimanual._jit`, so it returns nothing); the allocating forms are the methods of
:class:`bimanual.robot.Arm`.

The link transform is standard DH (paper Eq. 3, erratum in docs/sources.md, 'Errata in the paper'):

.. math:: T_i^{i-1} = R_z(\theta_i) T_z(d_i) T_x(a_i) R_x(\alpha_i), \quad
          \theta_i = \mathrm{offset}_i + q_i,

and the hand pose is :math:`T_7^{root} = T_{base} T_1^0 \cdots T_7^6` (paper Eq. 4).
"""

from __future__ import annotations

import numpy as np

from bimanual._jit import inline_kernel, kernel


@inline_kernel
def apply_link(T, ct, st, ca, sa, a, d):
    """Right-multiply the 3x4 (or 4x4) top of ``T`` by one DH link transform, in place.

    Row by row, ``T[r, :3] <- T[r, :3] R`` and ``T[r, 3] <- T[r, 3] + T[r, :3] p`` with
    ``R = Rz(theta) Rx(alpha)`` and ``p = (a cos(theta), a sin(theta), d)``.
    """
    for row in range(3):
        x0 = T[row, 0]
        x1 = T[row, 1]
        x2 = T[row, 2]
        T[row, 0] = x0 * ct + x1 * st
        T[row, 1] = -x0 * st * ca + x1 * ct * ca + x2 * sa
        T[row, 2] = x0 * st * sa - x1 * ct * sa + x2 * ca
        T[row, 3] += a * (x0 * ct + x1 * st) + d * x2


@kernel
def fk(model, q, out):
    """Hand pose :math:`T_7^{root}(q)` (paper Eqs. 4-5) written into ``out`` (4, 4)."""
    for r in range(4):
        for c in range(4):
            out[r, c] = model.base[r, c]
    dh = model.dh
    for i in range(7):
        theta = dh[i, 3] + q[i]
        apply_link(
            out,
            np.cos(theta),
            np.sin(theta),
            model.cos_alpha[i],
            model.sin_alpha[i],
            dh[i, 0],
            dh[i, 1],
        )


@inline_kernel
def link_trig(model, data, q):
    """``data.trig[i] = cos(theta_i), sin(theta_i)`` with ``theta_i = offset_i + q_i``.

    Computed once per state and shared by the dynamics passes (the 14 libm calls are a
    good part of a Newton-Euler pass). Writes ``data.trig``.
    """
    trig = data.trig
    for i in range(7):
        theta = model.dh[i, 3] + q[i]
        trig[i, 0] = np.cos(theta)
        trig[i, 1] = np.sin(theta)


@inline_kernel
def frames(model, data):
    """Rotations ``data.rot`` (8, 3, 3) and origins ``data.pos`` (8, 3) of DH frames 0..7.

    Root frame; frame 0 is the base (H0 and torso at zero), frame i the frame after link i:
    :math:`R_i = R_{i-1} R_z(\\theta_i) R_x(\\alpha_i)`,
    :math:`o_i = o_{i-1} + R_{i-1} (a_i \\cos\\theta_i, a_i \\sin\\theta_i, d_i)`.
    Reads ``data.trig`` (:func:`link_trig`).
    """
    trig, rot, pos = data.trig, data.rot, data.pos
    B = model.base
    for k in range(3):
        pos[0, k] = B[k, 3]
        for c in range(3):
            rot[0, k, c] = B[k, c]
    dh = model.dh
    for i in range(7):
        ct = trig[i, 0]
        st = trig[i, 1]
        ca = model.cos_alpha[i]
        sa = model.sin_alpha[i]
        a = dh[i, 0]
        d = dh[i, 1]
        for row in range(3):
            x0 = rot[i, row, 0]
            x1 = rot[i, row, 1]
            x2 = rot[i, row, 2]
            rot[i + 1, row, 0] = x0 * ct + x1 * st
            rot[i + 1, row, 1] = -x0 * st * ca + x1 * ct * ca + x2 * sa
            rot[i + 1, row, 2] = x0 * st * sa - x1 * ct * sa + x2 * ca
            pos[i + 1, row] = pos[i, row] + a * (x0 * ct + x1 * st) + d * x2


@inline_kernel
def hand_and_jacobian(data, hand, J_v):
    r"""Hand origin ``hand`` (3,) and linear Jacobian ``J_v`` (3, 7) from ``data``'s frames.

    Column i is :math:`z_{i-1} \times (o_7 - o_{i-1})` (the linear rows of the geometric
    Jacobian, paper Eq. 6). Reads ``data.rot`` and ``data.pos`` (:func:`frames`).
    """
    rot, pos = data.rot, data.pos
    for k in range(3):
        hand[k] = pos[7, k]
    for i in range(7):
        zx, zy, zz = rot[i, 0, 2], rot[i, 1, 2], rot[i, 2, 2]
        rx, ry, rz = pos[7, 0] - pos[i, 0], pos[7, 1] - pos[i, 1], pos[7, 2] - pos[i, 2]
        J_v[0, i] = zy * rz - zz * ry
        J_v[1, i] = zz * rx - zx * rz
        J_v[2, i] = zx * ry - zy * rx


@kernel
def hand_jacobian_at(model, data, q, hand, J_v):
    """``hand`` and the linear hand Jacobian ``J_v`` at ``q``: :func:`link_trig`,
    :func:`frames`, then :func:`hand_and_jacobian` (writes ``data``'s trig and frames).

    Called, not inlined: the tick evaluates it only on a delayed or sensed view of the
    joints, and an inlined chain would add to its compilation.
    """
    link_trig(model, data, q)
    frames(model, data)
    hand_and_jacobian(data, hand, J_v)


@inline_kernel
def _jacobian_link(model, T, out, i, ct, st):
    """Step ``i`` of :func:`jacobian`: keep :math:`z_{i-1}`, :math:`o_{i-1}`, apply link ``i``.

    :math:`z_{i-1}` goes into the angular rows of column ``i`` and :math:`o_{i-1}` into its
    linear rows, for :func:`_jacobian_columns`.
    """
    for k in range(3):
        out[3 + k, i] = T[k, 2]
        out[k, i] = T[k, 3]
    apply_link(T, ct, st, model.cos_alpha[i], model.sin_alpha[i], model.dh[i, 0], model.dh[i, 1])


@inline_kernel
def _jacobian_columns(T, out):
    """The linear rows of :func:`jacobian`: :math:`z_{i-1} \\times (o_7 - o_{i-1})`."""
    for i in range(7):
        rx = T[0, 3] - out[0, i]
        ry = T[1, 3] - out[1, i]
        rz = T[2, 3] - out[2, i]
        zx = out[3, i]
        zy = out[4, i]
        zz = out[5, i]
        out[0, i] = zy * rz - zz * ry
        out[1, i] = zz * rx - zx * rz
        out[2, i] = zx * ry - zy * rx


@inline_kernel
def _jacobian_start(model, T):
    """``T`` <- the top rows of the base transform, the chain's start."""
    for r in range(3):
        for c in range(4):
            T[r, c] = model.base[r, c]


@inline_kernel
def jacobian(model, q, T, out):
    r"""Geometric Jacobian of the hand origin into ``out`` (6, 7), and the hand pose into ``T``.

    Column i (joint i rotates about :math:`z_{i-1}` through :math:`o_{i-1}`):

    .. math:: J_i = \begin{bmatrix} z_{i-1} \times (o_7 - o_{i-1}) \\ z_{i-1}
              \end{bmatrix},

    linear rows first, so :math:`J_v = I_{3 \times 6} J` (paper Eq. 6). ``T`` (3, 4) or
    (4, 4) receives the top rows of :math:`T_7^{root}(q)`, the same numbers as
    :func:`fk`: an IK step that needs both pays for one pass over the chain.
    """
    _jacobian_start(model, T)
    for i in range(7):
        theta = model.dh[i, 3] + q[i]
        _jacobian_link(model, T, out, i, np.cos(theta), np.sin(theta))
    _jacobian_columns(T, out)


@kernel
def jacobian_from_trig(model, data, T, out):
    """:func:`jacobian` at the state whose link trig is in ``data.trig`` (:func:`link_trig`).

    The same numbers as :func:`jacobian` at that ``q`` (the same operations in the same
    order; :func:`frames` and :func:`hand_and_jacobian` sum the origins in another order and
    differ in the last bits), for a caller that needs the link trig of ``q`` for the
    dynamics too. Called, not inlined: it has one caller, the tick's follower reference.
    """
    _jacobian_start(model, T)
    for i in range(7):
        _jacobian_link(model, T, out, i, data.trig[i, 0], data.trig[i, 1])
    _jacobian_columns(T, out)
