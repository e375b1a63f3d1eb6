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
def passivity_torque(model, data, q, dq, dq_d, ddq_d, e, de, lam, v_r, a_r, hand_acc, view, tau):
    r"""``"passivity"``: :math:`M(q)\ddot q_r + C(q, \dot q)\dot q_r + G(q)` and the hand regressor.

    .. math:: \dot q_r = \dot q_d + \Lambda e, \qquad \ddot q_r = \ddot q_d + \Lambda \dot e,
              \qquad Y = J_v(q)^T (J_v \ddot q_r + \dot J_v \dot q_r - g)

    (:func:`~bimanual.robot.dynamics.rnea_bilinear`); :math:`Y` [N m/kg], the torque per kg
    of a point mass at the hand, goes into ``view[REGRESSOR]``, computed with the Jacobian in
    ``view[JAC]``. ``lam`` is :math:`\Lambda` (7,) [1/s].
    """
    for i in range(7):
        v_r[i] = dq_d[i] + lam[i] * e[i]
        a_r[i] = ddq_d[i] + lam[i] * de[i]
    prepare(model, data, q)
    rnea_bilinear(model, data, dq, v_r, a_r, tau, hand_acc)
    for j in range(7):
        y = 0.0
        for r in range(3):
            y += view[slots.JAC + 7 * r + j] * hand_acc[r]
        view[slots.REGRESSOR + j] = y


@kernel
def cartesian_terms(model, data, q, view, tau):
    """``"cartesian"``: :math:`G(q)` into ``tau`` and :math:`M(q)` into ``view[MASS]``."""
    prepare(model, data, q)
    M = data.mass
    mass_matrix(model, data, M)
    for i in range(7):
        for j in range(7):
            view[slots.MASS + 7 * i + j] = M[i, j]
    gravity(model, data, tau)
