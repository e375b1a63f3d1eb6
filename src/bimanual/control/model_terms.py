r"""The model terms of the controllers' torque structures, evaluated at what the controller sees.

Small kernels the tick calls (not inlines) around a law, one per structure that needs the
model at the measured state (:mod:`bimanual.control.registry`). Each takes the controller's
:class:`~bimanual.robot.model.ArmModel` and an :class:`~bimanual.robot.model.ArmData` of its
own, and writes into its caller's arrays.
"""

from __future__ import annotations

from bimanual._jit import kernel
from bimanual.control import view as slots
from bimanual.robot.dynamics import gravity, mass_matrix, prepare, rnea, rnea_bilinear
from bimanual.robot.kinematics import link_trig


@kernel
def inverse_dynamics_torque(model, data, q, dq, ddq_d, e, de, kp, kd, acc, zero3, tau):
    r"""``"inverse-dynamics"``: the model torque at the seen state for a commanded acceleration.

    .. math:: \tau = M(q)\,(\ddot q_d + K_p e + K_d \dot e) + C(q, \dot q)\dot q + G(q)

    One Newton-Euler pass with ``acc`` (7,, written) the commanded acceleration; ``zero3``
    (3,) zeros (no hand force: the tick adds its compensation).
    """
    for i in range(7):
        acc[i] = ddq_d[i] + kp[i] * e[i] + kd[i] * de[i]
    link_trig(model, data, q)
    rnea(model, data, dq, acc, zero3, tau)


@kernel
def inverse_dynamics_feedforward(model, data, dq, ddq_d, zero3, tau):
    r"""``"inverse-dynamics"``'s feed-forward, after :func:`inverse_dynamics_torque`.

    .. math:: \tau = M(q)\ddot q_d + C(q, \dot q)\dot q + G(q)

    One Newton-Euler pass on the frames of :math:`q` that :func:`inverse_dynamics_torque`
    left in ``data``: the structure's torque without its gains.
    """
    rnea(model, data, dq, ddq_d, zero3, tau)


@kernel
def passivity_feedforward(model, data, dq, dq_d, ddq_d, tau, hand_acc):
    r"""``"passivity"``'s feed-forward, after :func:`passivity_torque`.

    .. math:: \tau = M(q)\ddot q_d + C(q, \dot q)\dot q_d + G(q)

    :func:`~bimanual.robot.dynamics.rnea_bilinear` with :math:`\dot q_r = \dot q_d`,
    :math:`\ddot q_r = \ddot q_d`, on the frames :func:`passivity_torque` prepared in
    ``data`` (``hand_acc`` (3,) written: the hand's acceleration of that pass).
    """
    rnea_bilinear(model, data, dq, dq_d, ddq_d, tau, hand_acc)


@kernel
def passivity_torque(
    model, data, q, dq, dq_d, ddq_d, e, de, lam, v_r, a_r, hand_acc, terms, view, tau
):
    r"""``"passivity"``: :math:`M(q)\ddot q_r + C(q, \dot q)\dot q_r + G(q)` and the regressor.

    .. math:: \dot q_r = \dot q_d + \Lambda e, \qquad \ddot q_r = \ddot q_d + \Lambda \dot e

    (:func:`~bimanual.robot.dynamics.rnea_bilinear`; ``lam`` is :math:`\Lambda` (7,) [1/s]).
    The regressor (:func:`payload_regressor`) goes into ``view[REGRESSOR]``; ``terms`` (4, 3)
    is its scratch.
    """
    for i in range(7):
        v_r[i] = dq_d[i] + lam[i] * e[i]
        a_r[i] = ddq_d[i] + lam[i] * de[i]
    prepare(model, data, q)
    rnea_bilinear(model, data, dq, v_r, a_r, tau, hand_acc)
    payload_regressor(data, hand_acc, terms, view)


@kernel
def payload_regressor(data, hand_acc, terms, view):
    r"""The torque per unit of a payload's mass and first moment, held at the hand.

    A body of mass :math:`m` and first moment :math:`h = m c` about the hand's origin (its
    rotational inertia there neglected) adds the wrench

    .. math:: f = m\,a_7 + \alpha \times h + \nu \times (\omega \times h), \qquad
              n_7 = h \times a_7, \qquad \tau = J_v^T f + J_\omega^T n_7,

    linear in :math:`(m, h)`: :math:`\tau = Y (m, h_x, h_y, h_z)` with :math:`h` in the hand
    frame. :math:`\omega, \nu, \alpha, a_7` are the last link's velocities and accelerations
    of :func:`~bimanual.robot.dynamics.rnea_bilinear` (left in ``data``; ``hand_acc`` is
    :math:`a_7` in the root frame), so that :math:`Y` carries the same Christoffel form.
    Writes ``view[REGRESSOR + 4 j + p]``; ``terms`` (4, 3) holds the root-frame
    :math:`\omega, \nu, \alpha, a_7`.
    """
    R = data.rot
    for k in range(3):
        terms[0, k] = (
            R[7, k, 0] * data.omega[6, 0]
            + R[7, k, 1] * data.omega[6, 1]
            + R[7, k, 2] * data.omega[6, 2]
        )
        terms[1, k] = (
            R[7, k, 0] * data.mass[6, 0]
            + R[7, k, 1] * data.mass[6, 1]
            + R[7, k, 2] * data.mass[6, 2]
        )
        terms[2, k] = (
            R[7, k, 0] * data.domega[6, 0]
            + R[7, k, 1] * data.domega[6, 1]
            + R[7, k, 2] * data.domega[6, 2]
        )
        terms[3, k] = hand_acc[k]
    for j in range(7):
        y = 0.0
        for r in range(3):
            y += view[slots.JAC + 7 * r + j] * hand_acc[r]
        view[slots.REGRESSOR + 4 * j] = y
    for p in range(3):  # h along the hand frame's axis p: R[7][:, p] in the root frame
        hx, hy, hz = R[7, 0, p], R[7, 1, p], R[7, 2, p]
        w, nu, al, a = terms[0], terms[1], terms[2], terms[3]
        wx = w[1] * hz - w[2] * hy  # omega x h
        wy = w[2] * hx - w[0] * hz
        wz = w[0] * hy - w[1] * hx
        fx = al[1] * hz - al[2] * hy + nu[1] * wz - nu[2] * wy
        fy = al[2] * hx - al[0] * hz + nu[2] * wx - nu[0] * wz
        fz = al[0] * hy - al[1] * hx + nu[0] * wy - nu[1] * wx
        nx = hy * a[2] - hz * a[1]  # h x a_7
        ny = hz * a[0] - hx * a[2]
        nz = hx * a[1] - hy * a[0]
        for j in range(7):
            y = view[slots.JAC + j] * fx + view[slots.JAC + 7 + j] * fy
            y += view[slots.JAC + 14 + j] * fz
            y += R[j, 0, 2] * nx + R[j, 1, 2] * ny + R[j, 2, 2] * nz  # J_w column j: z_j
            view[slots.REGRESSOR + 4 * j + 1 + p] = y


@kernel
def cartesian_terms(model, data, q, view, tau):
    r"""``"cartesian"``: :math:`G(q)` into ``tau``, :math:`M(q)` into ``view[MASS]``, the
    hand's rotation into ``view[ROT]`` and its angular Jacobian :math:`J_\omega(q)` (column
    :math:`j` the axis :math:`z_j` of joint :math:`j + 1`) into ``view[JAC_W]``."""
    prepare(model, data, q)
    R = data.rot
    for r in range(3):
        for c in range(3):
            view[slots.ROT + 3 * r + c] = R[7, r, c]
        for j in range(7):
            view[slots.JAC_W + 7 * r + j] = R[j, r, 2]
    M = data.mass
    mass_matrix(model, data, M)
    for i in range(7):
        for j in range(7):
            view[slots.MASS + 7 * i + j] = M[i, j]
    gravity(model, data, tau)
