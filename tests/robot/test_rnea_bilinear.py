"""The passivity-based controllers' model torque M a + C(q, dq) v + G against Pinocchio.

Pinocchio's ``computeCoriolisMatrix`` is its Christoffel-consistent C (the one with
dM/dt - 2C skew-symmetric), an implementation independent of our Newton-Euler pass; the hand
regressor is checked against the plant model that merges a payload into the last link.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from robot_reference import pinocchio_from_tables, relative_error

from bimanual.robot import icub_arm
from bimanual.robot.dynamics import prepare, rnea_bilinear
from bimanual.robot.model import arm_data, plant_model

REL_TOL = 1e-9  # as the other dynamics kernels against Pinocchio
N_STATES = 10
PAYLOAD_KG = 0.3


def _model_torque(model, q, dq, v, a):
    data = arm_data()
    prepare(model, data, q)
    tau, hand_acc = np.zeros(7), np.zeros(3)
    rnea_bilinear(model, data, dq, v, a, tau, hand_acc)
    return tau, hand_acc


def test_bilinear_newton_euler_matches_pinocchio_christoffel_form() -> None:
    for side in ("left", "right"):
        arm = icub_arm(side, "2")
        pm, _ = pinocchio_from_tables(arm.model)
        pdata = pm.createData()
        for seed in range(N_STATES):
            rng = np.random.default_rng(seed)
            q = rng.uniform(arm.q_min, arm.q_max)
            dq, v, a = rng.normal(size=(3, 7))
            M = pin.crba(pm, pdata, q)
            M = np.triu(M) + np.triu(M, 1).T
            C = pin.computeCoriolisMatrix(pm, pdata, q, dq)
            G = pin.computeGeneralizedGravity(pm, pdata, q)
            tau, _ = _model_torque(arm.model, q, dq, v, a)
            assert relative_error(tau, M @ a + C @ v + G) <= REL_TOL


def test_hand_regressor_is_the_payload_torque_per_kilogram() -> None:
    """``J_v^T hand_acc`` times a mass = the torque a point mass at the hand adds."""
    arm = icub_arm("right", "2")
    loaded = plant_model(arm.model, payload_kg=PAYLOAD_KG)
    for seed in range(N_STATES):
        rng = np.random.default_rng(100 + seed)
        q = rng.uniform(arm.q_min, arm.q_max)
        dq, v, a = rng.normal(size=(3, 7))
        tau, hand_acc = _model_torque(arm.model, q, dq, v, a)
        tau_loaded, _ = _model_torque(loaded, q, dq, v, a)
        J = arm.jacobian(q)[:3]
        assert relative_error(PAYLOAD_KG * J.T @ hand_acc, tau_loaded - tau) <= REL_TOL


def test_equals_newton_euler_when_both_velocities_are_the_joint_rates() -> None:
    arm = icub_arm("left", "2")
    rng = np.random.default_rng(7)
    q = rng.uniform(arm.q_min, arm.q_max)
    dq, a = rng.normal(size=(2, 7))
    tau, _ = _model_torque(arm.model, q, dq, dq, a)
    assert relative_error(tau, arm.inverse_dynamics(q, dq, a)) <= REL_TOL


def _with_body(model, mass: float, first_moment: np.ndarray):
    """``model`` with a body of ``mass`` and ``first_moment`` (hand frame, about the hand's
    origin) and no rotational inertia about that origin merged into its last link."""
    m7, c7, i7 = model.mass[-1], model.com[-1], model.inertia[-1]

    def about_origin(m: float, c: np.ndarray) -> np.ndarray:
        return m * (c @ c * np.eye(3) - np.outer(c, c))

    h = m7 * c7 + first_moment
    m = m7 + mass
    c = h / m
    inertia_origin = i7 + about_origin(m7, c7)  # the body adds none about the origin
    mass_v, com, inertia = model.mass.copy(), model.com.copy(), model.inertia.copy()
    mass_v[-1], com[-1], inertia[-1] = m, c, inertia_origin - about_origin(m, c)
    return model._replace(mass=mass_v, com=com, inertia=inertia)


def test_payload_regressor_is_the_torque_per_unit_mass_and_first_moment() -> None:
    """Y theta = the torque a body (m, h, no inertia about the hand) merged into link 7 adds."""
    from bimanual.control import view as slots
    from bimanual.control.model_terms import payload_regressor

    arm = icub_arm("right", "2")
    theta = np.array([0.3, 0.012, -0.02, 0.007])  # kg, kg m
    body = _with_body(arm.model, theta[0], theta[1:])
    for seed in range(N_STATES):
        rng = np.random.default_rng(200 + seed)
        q = rng.uniform(arm.q_min, arm.q_max)
        dq, v, a = rng.normal(size=(3, 7))
        data = arm_data()
        prepare(arm.model, data, q)
        tau, hand_acc = np.zeros(7), np.zeros(3)
        rnea_bilinear(arm.model, data, dq, v, a, tau, hand_acc)
        view = np.zeros(slots.SIZE)
        view[slots.JAC : slots.JAC + 21] = arm.jacobian(q)[:3].ravel()
        payload_regressor(data, hand_acc, np.zeros((4, 3)), view)
        Y = view[slots.REGRESSOR : slots.REGRESSOR + 28].reshape(7, 4)
        tau_body, _ = _model_torque(body, q, dq, v, a)
        assert relative_error(Y @ theta, tau_body - tau) <= REL_TOL
