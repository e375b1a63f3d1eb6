"""References for the arm tests and benchmark: the official URDF, Pinocchio models of our tables.

A uniquely named module (not conftest.py) so that tests and ``benchmarks/robot.py`` can
import it without clashing with other test directories' conftest modules.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from bimanual.robot.model import ArmModel, dh_transform

#: A model of ``icub-models`` generated from the v1 DH tables: its ``*_forearm_dh_frame`` and
#: ``*_hand_dh_frame`` joints carry d = 0.1373 m and d = -0.016 m (iCubGenova03 and
#: iCubNancy01 are the same chain); the CAD-based models (iCubGenova02, ...) are not DH.
URDF_ROBOT = "iCubLisboa01"


def _se3(T: np.ndarray) -> pin.SE3:
    return pin.SE3(np.array(T[:3, :3]), np.array(T[:3, 3]))


def pinocchio_from_tables(model: ArmModel) -> tuple[pin.Model, int]:
    """A 7-joint Pinocchio model of ``model``'s DH chain and inertials: (model, hand frame id).

    Pinocchio's joint i frame is DH frame i-1 turned by the offset (revolute about z); DH
    frame i is that frame times ``Tz(d) Tx(a) Rx(alpha)``, which is where link i's inertia
    is given, so the inertia is moved into the joint frame by that transform.
    """
    pm = pin.Model()
    pm.gravity = pin.Motion(np.array(model.gravity), np.zeros(3))
    parent, placement = 0, np.array(model.base)
    for i, (a, d, alpha, offset) in enumerate(model.dh):
        placement = placement @ dh_transform(0.0, 0.0, 0.0, offset)
        joint = pm.addJoint(parent, pin.JointModelRZ(), _se3(placement), f"joint{i + 1}")
        link = _se3(dh_transform(a, d, alpha, 0.0))
        inertia = pin.Inertia(
            float(model.mass[i]), np.array(model.com[i]), np.array(model.inertia[i])
        )
        pm.appendBodyToJoint(joint, link.act(inertia), pin.SE3.Identity())
        parent, placement = joint, link.homogeneous
    hand = pm.addFrame(pin.Frame("hand", parent, 0, _se3(placement), pin.FrameType.OP_FRAME))
    return pm, hand


def hand_force(pm: pin.Model, data: pin.Data, hand: int, f_root: np.ndarray) -> list[pin.Force]:
    """Pinocchio's per-joint external forces for a root-frame force ``f_root`` at the hand.

    Pinocchio wants each force in its joint's local frame, moment about the joint origin;
    ``data`` must hold the joint placements of the current q.
    """
    forces = [pin.Force.Zero() for _ in range(pm.njoints)]
    joint = pm.frames[hand].parentJoint
    linear = data.oMi[joint].rotation.T @ f_root
    arm_to_hand = pm.frames[hand].placement.translation
    forces[joint] = pin.Force(linear, np.cross(arm_to_hand, linear))
    return forces


def relative_error(value: np.ndarray, reference: np.ndarray) -> float:
    """max |value - reference| / max |reference|, the measure of the 1e-9 criterion."""
    scale = float(np.max(np.abs(reference)))
    return float(np.max(np.abs(np.asarray(value) - reference))) / max(scale, 1e-300)
