"""iCub arm models: parameters with sources, DH kinematics and rigid-body dynamics.

``icub_arm(side, version)`` returns a validated :class:`Arm` for Python callers; a compiled
simulation tick calls the numba kernels in :mod:`bimanual.robot.kinematics` and
:mod:`bimanual.robot.dynamics` directly with ``arm.model`` and an :class:`ArmData`
(:func:`arm_data`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bimanual.robot.params import JOINT_NAMES, NAMED_POSES_DEG, SIDES, VERSIONS, named_pose

if TYPE_CHECKING:
    from bimanual.robot.arm import Arm, icub_arm
    from bimanual.robot.model import ArmData, ArmModel, arm_data

#: The names of the compiled models, imported on first use (numba and the kernels: a second
#: of imports that ``bimanual --help`` and the parameter tables do not need).
_COMPILED = {"Arm": "arm", "icub_arm": "arm", "ArmData": "model", "ArmModel": "model",
             "arm_data": "model"}  # fmt: skip

#: Named arm poses [rad], from :data:`bimanual.robot.params.NAMED_POSES_DEG`.
NAMED_POSES: dict[str, NDArray[np.float64]] = {name: named_pose(name) for name in NAMED_POSES_DEG}
for _pose in NAMED_POSES.values():
    _pose.setflags(write=False)  # shared module-level values: callers copy, never mutate

__all__ = [
    "JOINT_NAMES",
    "NAMED_POSES",
    "NAMED_POSES_DEG",
    "SIDES",
    "VERSIONS",
    "Arm",
    "ArmData",
    "ArmModel",
    "arm_data",
    "icub_arm",
    "named_pose",
]


def __getattr__(name: str) -> Any:
    """:data:`_COMPILED`'s names, from their modules on first use."""
    if name in _COMPILED:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_COMPILED[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
