"""Allocating forms of the kinematics kernels on a bare ArmModel, for the IK tests."""

from __future__ import annotations

import numpy as np

from bimanual.robot import ArmModel, arm_data
from bimanual.robot import dynamics as dyn
from bimanual.robot import kinematics as kin


def fk(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Hand pose (4, 4) at ``q``."""
    out = np.empty((4, 4))
    kin.fk(model, q, out)
    return out


def jacobian(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Geometric Jacobian (6, 7) at ``q``."""
    out = np.empty((6, 7))
    kin.jacobian(model, q, np.empty((3, 4)), out)
    return out


def frame_positions(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Origins (8, 3) of frames 0..7 at ``q``."""
    data = arm_data()
    dyn.prepare(model, data, q)
    return data.pos
