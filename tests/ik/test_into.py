"""The IK steps with caller-owned scratch agree bit for bit with the allocating forms."""

import numpy as np
from kinematics_helpers import fk, jacobian

from bimanual.ik import ClikParams, clik_step, pinv_step
from bimanual.ik.clik import clik_scratch, clik_step_into
from bimanual.ik.paper import pinv_scratch, pinv_step_into
from bimanual.robot import ArmModel

XDOT = np.array([0.02, 0.08, -0.05])  # m/s


def test_pinv_step_into_matches_pinv_step(model: ArmModel, q0: np.ndarray) -> None:
    scr = pinv_scratch()
    q_a, q_b = q0.copy(), q0.copy()
    for _ in range(50):
        pinv_step(model, q_a, XDOT, 1e-3, q_a)
        J0 = np.ascontiguousarray(jacobian(model, q_b)[:3])
        pinv_step_into(model, q_b, J0, XDOT, 1e-3, scr, q_b)
    np.testing.assert_array_equal(q_a, q_b)


def test_clik_step_into_matches_clik_step(model: ArmModel, q0: np.ndarray) -> None:
    prm = ClikParams.from_mapping({})
    scr = clik_scratch()
    x = fk(model, q0)[:3, 3].copy()
    q_a, q_b = q0.copy(), q0.copy()
    for k in range(50):
        x_d = x + XDOT * (k + 1) * 1e-3
        lam_a = clik_step(model, q_a, x_d, XDOT, 1e-3, prm, q_a)
        lam_b = clik_step_into(model, q_b, x_d, XDOT, 1e-3, prm, scr, q_b)
        assert lam_a == lam_b
    np.testing.assert_array_equal(q_a, q_b)
