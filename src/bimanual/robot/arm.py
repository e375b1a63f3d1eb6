"""The iCub arm for Python callers: validated inputs around the compiled kernels.

A compiled tick calls the kernels in :mod:`bimanual.robot.kinematics` and
:mod:`bimanual.robot.dynamics` directly with :attr:`Arm.model` and an
:class:`~bimanual.robot.model.ArmData` of its own; this class is the checked front door for
everything else, and the only place where the algorithms have allocating forms (each call
takes a fresh :func:`~bimanual.robot.model.arm_data` and returns new arrays).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bimanual.errors import InputError
from bimanual.robot import dynamics, kinematics, params
from bimanual.robot.coriolis import coriolis_matrix
from bimanual.robot.model import ArmData, ArmModel, arm_data, build_model

Array = NDArray[np.float64]


def _vector(value: ArrayLike, name: str, size: int) -> Array:
    """``value`` as a finite float64 C-contiguous vector of length ``size``, else InputError."""
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be an array of {size} numbers: {exc}") from None
    if arr.shape != (size,):
        raise InputError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be finite, got {arr.tolist()}")
    return arr


class Arm:
    """One 7-joint iCub arm (torso blocked at zero), every pose in the iCub root frame.

    Parameters
    ----------
    side : {"left", "right"}
    version : {"1", "1.7", "2"}
        Hardware version of the DH table (docs/sources.md, 'Hardware versions'); "1" is the
        paper's Table II.
    """

    def __init__(self, side: str, version: str = "1") -> None:
        if side not in params.SIDES:
            raise InputError(f"unknown arm side {side!r}; expected one of {params.SIDES}")
        if version not in params.VERSIONS:
            raise InputError(
                f"unknown iCub hardware version {version!r}; expected one of {params.VERSIONS}"
            )
        self.side = side
        self.version = version
        self.model: ArmModel = build_model(side, version)
        self.n_joints = params.N_JOINTS
        self.joint_names = tuple(f"{side[0]}_{name}" for name in params.JOINT_NAMES)
        self.q_min: Array = self.model.q_min
        self.q_max: Array = self.model.q_max
        self.tau_max: Array = self.model.tau_max

    def __repr__(self) -> str:
        return f"Arm(side={self.side!r}, version={self.version!r})"

    def _q(self, q: ArrayLike, name: str = "q") -> Array:
        return _vector(q, name, self.n_joints)

    def _data_at(self, q: ArrayLike) -> ArmData:
        """A fresh :class:`ArmData` holding the chain at the checked ``q``."""
        data = arm_data()
        dynamics.prepare(self.model, data, self._q(q))
        return data

    def fk(self, q: ArrayLike) -> Array:
        """Hand pose (4, 4), root frame (paper Eqs. 4-5)."""
        out = np.empty((4, 4))
        kinematics.fk(self.model, self._q(q), out)
        return out

    def jacobian(self, q: ArrayLike) -> Array:
        """Geometric Jacobian (6, 7) of the hand origin, root frame, linear rows first."""
        out = np.empty((6, 7))
        kinematics.jacobian(self.model, self._q(q), np.empty((3, 4)), out)
        return out

    def frame_positions(self, q: ArrayLike) -> Array:
        """Origins (8, 3) of the base frame and DH frames 1..7, root frame [m]."""
        return self._data_at(q).pos

    def mass_matrix(self, q: ArrayLike) -> Array:
        """Joint-space inertia :math:`M(q)` (7, 7) [kg m^2]."""
        out = np.empty((7, 7))
        dynamics.mass_matrix(self.model, self._data_at(q), out)
        return out

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> Array:
        r"""Christoffel-form Coriolis matrix :math:`C(q, \dot q)` (7, 7) [N m s]."""
        data = self._data_at(q)
        return _array(coriolis_matrix(self.model, data, self._q(dq, "dq")))

    def gravity(self, q: ArrayLike) -> Array:
        """Gravity torques :math:`G(q)` (7,) [N m]."""
        data = arm_data()
        kinematics.link_trig(self.model, data, self._q(q))
        out = np.empty(7)
        dynamics.gravity(self.model, data, out)
        return out

    def inverse_dynamics(
        self, q: ArrayLike, dq: ArrayLike, ddq: ArrayLike, f_ext: ArrayLike | None = None
    ) -> Array:
        r"""Torques :math:`M \ddot q + C \dot q + G - J_v^T f_{ext}` (7,) [N m], Eq. (1).

        ``f_ext`` (3,) [N] is the force the environment applies at the hand, root frame.
        """
        q_, dq_, ddq_, f = self._q(q), self._q(dq, "dq"), self._q(ddq, "ddq"), _force(f_ext)
        data = arm_data()
        kinematics.link_trig(self.model, data, q_)
        out = np.empty(7)
        dynamics.rnea(self.model, data, dq_, ddq_, f, out)
        return out

    def forward_dynamics(
        self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike, f_ext: ArrayLike | None = None
    ) -> Array:
        r"""Accelerations :math:`M^{-1}(\tau - C \dot q - G + J_v^T f_{ext})` (7,) [rad/s^2]."""
        q_, dq_, tau_, f = self._q(q), self._q(dq, "dq"), self._q(tau, "tau"), _force(f_ext)
        data = self._data_at(q_)
        out = np.empty(7)
        dynamics.forward_dynamics(self.model, data, dq_, tau_, f, out)
        return out


def _force(f_ext: ArrayLike | None) -> Array:
    return np.zeros(3) if f_ext is None else _vector(f_ext, "f_ext", 3)


def _array(value: Any) -> Array:
    """The kernels' result, typed for mypy (numba is untyped)."""
    return np.asarray(value, dtype=np.float64)


def icub_arm(side: str, version: str = "1") -> Arm:
    """The iCub ``side`` arm ("left" or "right") of hardware ``version`` ("1", "1.7", "2")."""
    return Arm(side, version)
