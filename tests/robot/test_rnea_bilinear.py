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
