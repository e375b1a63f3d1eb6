"""Every iCub arm parameter, once, with its unit and source.

Units: lengths in metres, angles in radians (tables written in degrees are converted here,
once), masses in kilograms, inertias in kg m^2, torques in N m, accelerations in m/s^2.

Sources
-------
- DH tables, H0 and torso links: iKin ``iKinFwd.cpp`` (``iCubTorso``/``iCubArm::allocate``)
  and the iCub documentation page on arm forward kinematics; the paper's Table II is iKin's
  left arm, hardware v1.0-1.6 (its row-0 range "5 -> 95" is an erratum for -95.5 .. 5).
  Convention: standard DH, ``Rz(offset + q) Tz(d) Tx(a) Rx(alpha)`` (docs/sources.md,
  'DH parameters').
- Link inertials: iDyn ``iDyn.cpp`` (``iCubArmDyn::allocate``), expressed in DH frame i
  (docs/sources.md, 'Link inertias').
- Joint torque limits: the ``effort`` of the DH-generated official URDFs in ``icub-models``
  (e.g. ``iCubLisboa01``), docs/sources.md, 'Joint torque limits'.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

SIDES = ("left", "right")
VERSIONS = ("1", "1.7", "2")
N_JOINTS = 7

#: Joint names without the side prefix (``l_``/``r_`` in the official URDFs).
JOINT_NAMES = (
    "shoulder_pitch",
    "shoulder_roll",
    "shoulder_yaw",
    "elbow",
    "wrist_prosup",
    "wrist_pitch",
    "wrist_yaw",
)

_DEG = math.pi / 180.0

#: Gravity in the root frame [m/s^2]: 9.81 along -z (docs/sources.md, 'Frames'; root z up).
GRAVITY_ROOT = (0.0, 0.0, -9.81)

#: Root frame -> torso chain [-], iKin ``iCubTorso`` H0 (root x backward, y right, z up).
H0 = (
    (0.0, -1.0, 0.0, 0.0),
    (0.0, 0.0, -1.0, 0.0),
    (1.0, 0.0, 0.0, 0.0),
    (0.0, 0.0, 0.0, 1.0),
)

# DH rows: (a [m], d [m], alpha [rad], offset [rad]).
_Row = tuple[float, float, float, float]

#: Torso links shared by both arms (iKin, versions < 3), blocked at q = 0 in this work.
TORSO_COMMON: tuple[_Row, ...] = (
    (0.032, 0.0, math.pi / 2, 0.0),
    (0.0, -0.0055, math.pi / 2, -math.pi / 2),
)
#: Third torso link, which differs per side (iKin ``iCubArm::allocate``).
TORSO_LAST: dict[str, _Row] = {
    "left": (0.0233647, -0.1433, -math.pi / 2, 105.0 * _DEG),
    "right": (-0.0233647, -0.1433, math.pi / 2, -105.0 * _DEG),
}

#: Arm links, hardware v1.0-1.6 (Table II for the left arm; iKin for the mirrored right arm).
ARM_DH_V1: dict[str, tuple[_Row, ...]] = {
    "left": (
        (0.0, 0.10774, -math.pi / 2, 90.0 * _DEG),
        (0.0, 0.0, math.pi / 2, -90.0 * _DEG),
        (0.015, 0.15228, -math.pi / 2, 75.0 * _DEG),
        (-0.015, 0.0, math.pi / 2, 0.0),
        (0.0, 0.1373, math.pi / 2, -90.0 * _DEG),
        (0.0, 0.0, math.pi / 2, 90.0 * _DEG),
        (0.0625, -0.016, 0.0, 0.0),
    ),
    "right": (
        (0.0, -0.10774, math.pi / 2, -90.0 * _DEG),
        (0.0, 0.0, -math.pi / 2, -90.0 * _DEG),
        (-0.015, -0.15228, -math.pi / 2, -105.0 * _DEG),
        (0.015, 0.0, math.pi / 2, 0.0),
        (0.0, -0.1373, math.pi / 2, -90.0 * _DEG),
        (0.0, 0.0, math.pi / 2, 90.0 * _DEG),
        (0.0625, 0.016, 0.0, math.pi),
    ),
}

#: Per-version changes of ``d`` [m], (joint index, left, right), applied cumulatively
#: (iKin ``iCubArm::allocate``): v1.7 lengthens the forearm, v2 changes the hand link.
VERSION_D_CHANGES: dict[str, tuple[tuple[int, float, float], ...]] = {
    "1": (),
    "1.7": ((4, 0.1413, -0.1413),),
    "2": ((4, 0.1413, -0.1413), (6, -0.02598, 0.02598)),
}

#: Joint ranges [deg], both sides, iKin (Table II with its row-0 erratum fixed).
JOINT_RANGE_DEG = (
    (-95.5, 5.0),
    (0.0, 160.8),
    (-37.0, 100.0),
    (5.5, 106.0),
    (-50.0, 50.0),
    (-65.0, 10.0),
    (-25.0, 25.0),
)

#: Joint torque limits [N m], both sides, ``effort`` of the DH-generated official URDFs.
TORQUE_LIMITS = (84.0, 84.0, 34.0, 20.0, 0.45, 0.65, 0.65)

# iDyn inertials per link: (m [kg], rC [m] in DH frame i, (Ixx, Ixy, Ixz, Iyy, Iyz, Izz)
# [kg m^2] about the centre of mass, axes of DH frame i). The wrist-pitch link is massless
# in iDyn (its mass is lumped into the hand link).
_Inertial = tuple[
    float, tuple[float, float, float], tuple[float, float, float, float, float, float]
]

INERTIALS: dict[str, tuple[_Inertial, ...]] = {
    "left": (
        (
            0.13,
            (-0.004e-3, 14.915e-3, -0.019e-3),
            (54.421e-6, 0.009e-6, 0.0, 9.331e-6, -0.017e-6, 54.862e-6),
        ),
        (
            0.178,
            (0.097e-3, -6.271e-3, 16.622e-3),
            (137.2e-6, 0.466e-6, 0.365e-6, 82.927e-6, -20.524e-6, 99.274e-6),
        ),
        (
            0.894,
            (-1.769e-3, 63.302e-3, -0.084e-3),
            (748.531e-6, 63.340e-6, -0.903e-6, 338.109e-6, -4.031e-6, 741.022e-6),
        ),
        (
            0.074,
            (13.718e-3, 3.712e-3, -1.046e-3),
            (28.389e-6, -0.515e-6, -0.408e-6, 9.244e-6, -0.371e-6, 29.968e-6),
        ),
        (
            0.525,
            (0.264e-3, -71.327e-3, 4.672e-3),
            (765.393e-6, 4.337e-6, 0.239e-6, 164.578e-6, 19.381e-6, 698.060e-6),
        ),
        (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
        (
            0.214,
            (7.851e-3, -8.319e-3, 9.284e-3),
            (157.143e-6, 12.780e-6, 4.823e-6, 247.995e-6, -18.188e-6, 380.535e-6),
        ),
    ),
    "right": (
        (
            0.189,
            (0.005e-3, 18.7e-3, 1.19e-3),
            (123.0e-6, 0.021e-6, -0.001e-6, 24.4e-6, 4.22e-6, 113.0e-6),
        ),
        (
            0.179,
            (-0.094e-3, -6.27e-3, -16.6e-3),
            (137.0e-6, -0.453e-6, 0.203e-6, 83.0e-6, 20.7e-6, 99.3e-6),
        ),
        (
            0.884,
            (1.79e-3, -62.9e-3, 0.064e-3),
            (743.0e-6, 63.9e-6, 0.851e-6, 336.0e-6, -3.61e-6, 735.0e-6),
        ),
        (
            0.074,
            (-13.7e-3, -3.71e-3, 1.05e-3),
            (28.4e-6, -0.502e-6, -0.399e-6, 9.24e-6, -0.371e-6, 29.9e-6),
        ),
        (
            0.525,
            (-0.347e-3, 71.3e-3, -4.76e-3),
            (766.0e-6, 5.66e-6, 1.40e-6, 164.0e-6, 18.2e-6, 699.0e-6),
        ),
        (0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
        (
            0.213,
            (7.73e-3, -8.05e-3, -9.00e-3),
            (154.0e-6, 12.6e-6, -6.08e-6, 250.0e-6, 17.6e-6, 378.0e-6),
        ),
    ),
}

#: Named arm poses [deg]. "facing" is the sanity pose (docs/sources.md, 'Sanity pose'): the
#: hands face each other 12 cm apart in front of the chest. "zero" is all joints at 0 (outside
#: the elbow's 5.5 deg lower limit, kept because it is iKin's reference configuration).
NAMED_POSES_DEG: dict[str, tuple[float, ...]] = {
    "zero": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "facing": (-40.0, 15.0, 20.0, 70.0, 0.0, 0.0, 0.0),
}


def arm_dh(side: str, version: str) -> NDArray[np.float64]:
    """Arm DH table for ``side`` and hardware ``version``: (7, 4) rows ``a, d, alpha, offset``."""
    dh = np.array(ARM_DH_V1[side], dtype=np.float64)
    for joint, d_left, d_right in VERSION_D_CHANGES[version]:
        dh[joint, 1] = d_left if side == "left" else d_right
    return dh


def torso_dh(side: str) -> NDArray[np.float64]:
    """Torso DH table for ``side``: (3, 4) rows ``a, d, alpha, offset``, blocked at q = 0."""
    return np.array((*TORSO_COMMON, TORSO_LAST[side]), dtype=np.float64)


def named_pose(name: str) -> NDArray[np.float64]:
    """Joint angles [rad] of the named pose ``name`` (a key of :data:`NAMED_POSES_DEG`)."""
    return np.deg2rad(np.array(NAMED_POSES_DEG[name], dtype=np.float64))
