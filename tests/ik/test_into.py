"""The IK steps with a scratch reused across steps agree bit for bit with a fresh scratch."""

import numpy as np
from kinematics_helpers import fk

from bimanual.ik import ClikParams, clik_scratch, clik_step, pinv_scratch, pinv_start, pinv_step
from bimanual.robot import ArmModel

XDOT = np.array([0.02, 0.08, -0.05])  # m/s


def test_pinv_step_with_reused_scratch_matches_a_fresh_one(model: ArmModel, q0: np.ndarray) -> None:
    scr = pinv_scratch()
    q_a, q_b = q0.copy(), q0.copy()
    pinv_start(model, q_b, scr)
    for _ in range(50):
        fresh = pinv_scratch()
        pinv_start(model, q_a, fresh)
        pinv_step(model, q_a, XDOT, 1e-3, fresh, q_a)
        # as the tick does: the start of the next step is prepared at the end of this one
        pinv_step(model, q_b, XDOT, 1e-3, scr, q_b)
        pinv_start(model, q_b, scr)
    np.testing.assert_array_equal(q_a, q_b)


def test_clik_step_with_reused_scratch_matches_a_fresh_one(model: ArmModel, q0: np.ndarray) -> None:
    prm = ClikParams.from_mapping({})
    scr = clik_scratch()
    x = fk(model, q0)[:3, 3].copy()
    q_a, q_b = q0.copy(), q0.copy()
    for k in range(50):
        x_d = x + XDOT * (k + 1) * 1e-3
        lam_a = clik_step(model, q_a, x_d, XDOT, 1e-3, prm, clik_scratch(), q_a)
        lam_b = clik_step(model, q_b, x_d, XDOT, 1e-3, prm, scr, q_b)
        assert lam_a == lam_b
    np.testing.assert_array_equal(q_a, q_b)
