"""Forward kinematics against the official iCub URDF (icub-models), loaded with Pinocchio."""

from __future__ import annotations

import icub_models
import numpy as np
import pinocchio as pin
import pytest
from robot_reference import URDF_ROBOT

from bimanual.robot import Arm, icub_arm

N_CONFIGS = 200
POSITION_TOL = 0.5e-3  # m, the criterion
ANGLE_TOL = 0.01  # deg, the criterion


@pytest.fixture(scope="module")
def urdf() -> tuple[pin.Model, pin.Data]:
    model = pin.buildModelFromUrdf(str(icub_models.get_model_file(URDF_ROBOT)))
    return model, model.createData()


def _urdf_frames(
    urdf: tuple[pin.Model, pin.Data], arm: Arm, q: np.ndarray, frames: tuple[str, ...]
) -> list[np.ndarray]:
    """Poses of the named URDF frames relative to ``root_link``; torso and others at 0."""
    model, data = urdf
    q_full = pin.neutral(model)
    for name, value in zip(arm.joint_names, q, strict=True):
        q_full[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q_full)
    root_inv = data.oMf[model.getFrameId("root_link")].inverse()
    return [(root_inv * data.oMf[model.getFrameId(f)]).homogeneous for f in frames]


def _angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    cos = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def test_urdf_is_a_v1_dh_model(urdf: tuple[pin.Model, pin.Data]) -> None:
    """The chosen URDF has the v1 forearm (0.1373 m) and hand (-0.016 m) DH lengths."""
    model, _ = urdf
    forearm = model.frames[model.getFrameId("l_forearm_dh_frame")].placement.translation
    hand = model.frames[model.getFrameId("l_hand_dh_frame")].placement.translation
    assert forearm[1] == pytest.approx(0.1373, abs=1e-9)
    assert hand[2] == pytest.approx(-0.016, abs=1e-9)


@pytest.mark.parametrize("side", ["left", "right"])
def test_hand_pose_matches_urdf(urdf: tuple[pin.Model, pin.Data], side: str) -> None:
    arm = icub_arm(side, "1")
    rng = np.random.default_rng(20240 + len(side))
    worst_pos, worst_angle = 0.0, 0.0
    for _ in range(N_CONFIGS):
        q = rng.uniform(arm.q_min, arm.q_max)
        (reference,) = _urdf_frames(urdf, arm, q, (f"{side[0]}_hand_dh_frame",))
        pose = arm.fk(q)
        worst_pos = max(worst_pos, float(np.linalg.norm(pose[:3, 3] - reference[:3, 3])))
        worst_angle = max(worst_angle, _angle_deg(pose[:3, :3], reference[:3, :3]))
    assert worst_pos <= POSITION_TOL, f"{side}: worst position error {worst_pos * 1e3:.4f} mm"
    assert worst_angle <= ANGLE_TOL, f"{side}: worst orientation error {worst_angle:.5f} deg"


@pytest.mark.parametrize("side", ["left", "right"])
def test_frame_positions_match_urdf_dh_frames(urdf: tuple[pin.Model, pin.Data], side: str) -> None:
    """DH frames 3, 5, 7 are the URDF's upper-arm, forearm and hand ``*_dh_frame`` links."""
    arm = icub_arm(side, "1")
    names = tuple(f"{side[0]}_{link}_dh_frame" for link in ("upper_arm", "forearm", "hand"))
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.uniform(arm.q_min, arm.q_max)
        positions = arm.frame_positions(q)
        for index, reference in zip((3, 5, 7), _urdf_frames(urdf, arm, q, names), strict=True):
            assert np.linalg.norm(positions[index] - reference[:3, 3]) <= POSITION_TOL
