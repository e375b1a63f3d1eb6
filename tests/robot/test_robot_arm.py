"""The Arm wrapper's input checks and the ``bimanual arm`` command."""

from __future__ import annotations

import numpy as np
import pytest

from bimanual.cli import main
from bimanual.errors import InputError
from bimanual.robot import NAMED_POSES, Arm, icub_arm


@pytest.mark.parametrize(("side", "version"), [("middle", "1"), ("left", "3"), ("Left", "1")])
def test_unknown_side_or_version_raise_value_error(side: str, version: str) -> None:
    bad = side if side not in ("left", "right") else version
    with pytest.raises(ValueError, match=repr(bad)):
        icub_arm(side, version)


def test_input_error_is_a_value_error() -> None:
    assert issubclass(InputError, ValueError)


CALLS = {
    "fk": lambda arm, v: arm.fk(v),
    "jacobian": lambda arm, v: arm.jacobian(v),
    "frame_positions": lambda arm, v: arm.frame_positions(v),
    "mass_matrix": lambda arm, v: arm.mass_matrix(v),
    "gravity": lambda arm, v: arm.gravity(v),
    "coriolis_matrix": lambda arm, v: arm.coriolis_matrix(v, np.zeros(7)),
    "inverse_dynamics": lambda arm, v: arm.inverse_dynamics(v, np.zeros(7), np.zeros(7)),
    "forward_dynamics": lambda arm, v: arm.forward_dynamics(v, np.zeros(7), np.zeros(7)),
}


@pytest.mark.parametrize("call", sorted(CALLS))
def test_wrong_shape_and_nan_in_q_are_named(arms: dict[str, Arm], call: str) -> None:
    arm = arms["left"]
    with pytest.raises(ValueError, match=r"q must have shape \(7,\), got \(6,\)"):
        CALLS[call](arm, np.zeros(6))
    with pytest.raises(ValueError, match=r"q must have shape \(7,\), got \(7, 1\)"):
        CALLS[call](arm, np.zeros((7, 1)))
    q = np.full(7, 0.1)
    q[3] = np.nan
    with pytest.raises(ValueError, match="q must be finite"):
        CALLS[call](arm, q)
    with pytest.raises(ValueError, match="q must be an array of 7 numbers"):
        CALLS[call](arm, ["a"] * 7)


def test_other_arguments_are_named(arms: dict[str, Arm]) -> None:
    arm, q, z = arms["right"], NAMED_POSES["facing"], np.zeros(7)
    with pytest.raises(ValueError, match="dq must"):
        arm.inverse_dynamics(q, z[:5], z)
    with pytest.raises(ValueError, match="ddq must be finite"):
        arm.inverse_dynamics(q, z, np.full(7, np.inf))
    with pytest.raises(ValueError, match=r"f_ext must have shape \(3,\)"):
        arm.inverse_dynamics(q, z, z, f_ext=np.zeros(6))
    with pytest.raises(ValueError, match="tau must be finite"):
        arm.forward_dynamics(q, z, np.full(7, np.nan))
    with pytest.raises(ValueError, match="dq must"):
        arm.coriolis_matrix(q, z[:3])


def test_arm_attributes(arms: dict[str, Arm]) -> None:
    for side, arm in arms.items():
        assert arm.side == side and arm.version == "1" and arm.n_joints == 7
        assert arm.joint_names[0] == f"{side[0]}_shoulder_pitch"
        assert np.all(arm.q_min < arm.q_max)
        np.testing.assert_allclose(arm.tau_max, [84, 84, 34, 20, 0.45, 0.65, 0.65])
        np.testing.assert_allclose(np.degrees(arm.q_min[0]), -95.5)  # Table II erratum fixed
    np.testing.assert_allclose(np.degrees(NAMED_POSES["facing"]), [-40, 15, 20, 70, 0, 0, 0])


def test_arm_command_prints_both_arms(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["arm", "--pose", "facing"]) == 0
    out = capsys.readouterr().out
    left = icub_arm("left").fk(NAMED_POSES["facing"])[:3, 3]
    assert f"left arm: hand at ({left[0]:+.4f}, {left[1]:+.4f}, {left[2]:+.4f}) m" in out
    assert "right arm: hand at" in out and "r_wrist_yaw" in out


def test_arm_command_rejects_an_unknown_pose(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["arm", "--pose", "nope"]) == 2
    assert "unknown pose 'nope'" in capsys.readouterr().err
