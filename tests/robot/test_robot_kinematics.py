"""Kinematics: Jacobian against finite differences, the sanity pose, hardware versions.

The sanity pose's values: docs/sources.md, 'Sanity pose'.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from bimanual.robot import NAMED_POSES, icub_arm
from bimanual.robot.kinematics import fk, jacobian

FD_STEP = 1e-6  # rad, central differences: truncation ~1e-12, round-off ~1e-10
JACOBIAN_TOL = 1e-6


def _numeric_jacobian(fk: Callable[[np.ndarray], np.ndarray], q: np.ndarray) -> np.ndarray:
    """Central differences of the hand pose: linear rows from p, angular from dR R^T."""
    J = np.empty((6, 7))
    for k in range(7):
        step = np.zeros(7)
        step[k] = FD_STEP
        plus, minus = fk(q + step), fk(q - step)
        J[:3, k] = (plus[:3, 3] - minus[:3, 3]) / (2 * FD_STEP)
        W = (plus[:3, :3] - minus[:3, :3]) / (2 * FD_STEP) @ fk(q)[:3, :3].T
        J[3:, k] = (W[2, 1], W[0, 2], W[1, 0])
    return J


@pytest.mark.parametrize("version", ["1", "1.7", "2"])
@pytest.mark.parametrize("side", ["left", "right"])
def test_jacobian_matches_finite_differences(side: str, version: str) -> None:
    arm = icub_arm(side, version)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = rng.uniform(arm.q_min, arm.q_max)
        np.testing.assert_allclose(arm.jacobian(q), _numeric_jacobian(arm.fk, q), atol=JACOBIAN_TOL)


def test_facing_pose_matches_spec_sanity_values() -> None:
    """docs/sources.md, 'Sanity pose': hands at about (-0.309, -/+0.060, 0.121) m, 12 cm apart."""
    q = NAMED_POSES["facing"]
    left = icub_arm("left").fk(q)[:3, 3]
    right = icub_arm("right").fk(q)[:3, 3]
    np.testing.assert_allclose(left, [-0.309, -0.060, 0.121], atol=1e-3)
    np.testing.assert_allclose(right, [-0.309, 0.060, 0.121], atol=1e-3)
    assert right[1] - left[1] == pytest.approx(0.12, abs=1e-3)


@pytest.mark.parametrize("side", ["left", "right"])
def test_poses_are_rigid_and_frames_consistent(side: str) -> None:
    arm = icub_arm(side)
    q = np.random.default_rng(3).uniform(arm.q_min, arm.q_max)
    T = arm.fk(q)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(T[:3, :3]), 1.0, atol=1e-12)
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])
    np.testing.assert_allclose(arm.frame_positions(q)[7], T[:3, 3], atol=1e-15)
    np.testing.assert_allclose(arm.frame_positions(q)[0], arm.model.base[:3, 3], atol=1e-15)


@pytest.mark.parametrize("side", ["left", "right"])
def test_into_variants_write_the_same_values(side: str) -> None:
    arm = icub_arm(side)
    q = np.random.default_rng(5).uniform(arm.q_min, arm.q_max)
    pose, J = np.full((4, 4), np.nan), np.full((6, 7), np.nan)
    fk(arm.model, q, pose)
    jacobian(arm.model, q, np.empty((3, 4)), J)
    np.testing.assert_array_equal(pose, arm.fk(q))
    np.testing.assert_array_equal(J, arm.jacobian(q))


@pytest.mark.parametrize(
    ("version", "d_prosup", "d_hand"),
    [("1", 0.1373, -0.016), ("1.7", 0.1413, -0.016), ("2", 0.1413, -0.02598)],
)
def test_hardware_versions_change_only_the_documented_lengths(
    version: str, d_prosup: float, d_hand: float
) -> None:
    for side, sign in (("left", 1.0), ("right", -1.0)):
        dh, dh_v1 = icub_arm(side, version).model.dh, icub_arm(side, "1").model.dh
        assert dh[4, 1] == pytest.approx(sign * d_prosup)
        assert dh[6, 1] == pytest.approx(sign * d_hand)
        changed = np.argwhere(dh != dh_v1)
        assert {tuple(x) for x in changed} <= {(4, 1), (6, 1)}


def test_right_arm_mirrors_left_arm_across_the_sagittal_plane() -> None:
    """The right arm's own DH table gives the mirror image (y -> -y) of the left hand."""
    rng = np.random.default_rng(9)
    left, right = icub_arm("left"), icub_arm("right")
    for _ in range(20):
        q = rng.uniform(left.q_min, left.q_max)
        p_left, p_right = left.fk(q)[:3, 3], right.fk(q)[:3, 3]
        np.testing.assert_allclose(p_right, p_left * [1, -1, 1], atol=1e-12)
