"""The plant's model errors against closed forms worked by hand.

A point mass m_p at the hand origin adds :math:`m_p J_v^T J_v` to the mass matrix and
:math:`-m_p J_v^T g` to the gravity torques; scaling every link's mass and inertia by s scales
M and G by s.
"""

from __future__ import annotations

import numpy as np
import pytest

from bimanual.robot import icub_arm
from bimanual.robot.model import plant_model


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_payload_at_the_hand_is_a_point_mass(side: str) -> None:
    arm = icub_arm(side)
    heavy = icub_arm(side)
    heavy.model = plant_model(arm.model, payload_kg=0.3)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.uniform(arm.q_min, arm.q_max)
        J_v = arm.jacobian(q)[:3]
        expected_m = arm.mass_matrix(q) + 0.3 * J_v.T @ J_v
        np.testing.assert_allclose(heavy.mass_matrix(q), expected_m, rtol=1e-12, atol=1e-14)
        expected_g = arm.gravity(q) - 0.3 * J_v.T @ arm.model.gravity
        np.testing.assert_allclose(heavy.gravity(q), expected_g, rtol=1e-12, atol=1e-14)


def test_a_mass_scale_scales_the_dynamics() -> None:
    arm = icub_arm("right")
    scaled = icub_arm("right")
    scaled.model = plant_model(arm.model, mass_scale=1.2)
    q = np.deg2rad([-40.0, 15.0, 20.0, 70.0, 10.0, -20.0, 5.0])
    np.testing.assert_allclose(scaled.mass_matrix(q), 1.2 * arm.mass_matrix(q), rtol=1e-13)
    np.testing.assert_allclose(scaled.gravity(q), 1.2 * arm.gravity(q), rtol=1e-13)
    np.testing.assert_array_equal(scaled.fk(q), arm.fk(q))  # kinematics untouched
