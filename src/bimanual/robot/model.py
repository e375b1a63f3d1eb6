"""The arm model record that the compiled kernels take as one argument.

An :class:`ArmModel` is a tuple of float64 C-contiguous arrays, so numba can pass it into
``njit`` functions (it becomes a heterogeneous tuple type) and a compiled simulation tick can
call the kinematics and dynamics kernels without going back into Python.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from bimanual.robot import params

Array = NDArray[np.float64]


class ArmModel(NamedTuple):
    """Parameters of one 7-joint iCub arm, every array float64 and C-contiguous.

    Attributes
    ----------
    base : (4, 4)
        Root frame -> DH frame 0 of the arm: H0 and the three torso links at q = 0, folded.
    dh : (7, 4)
        Standard DH rows ``a [m], d [m], alpha [rad], offset [rad]``; ``theta = offset + q``.
    mass : (7,)
        Link masses [kg].
    com : (7, 3)
        Centre of mass of link i in DH frame i [m].
    inertia : (7, 3, 3)
        Inertia of link i about its centre of mass, axes of DH frame i [kg m^2].
    gravity : (3,)
        Gravity vector in the root frame [m/s^2].
    q_min, q_max : (7,)
        Joint limits [rad].
    tau_max : (7,)
        Joint torque limits [N m].
    sin_alpha, cos_alpha : (7,)
        ``sin(alpha)``, ``cos(alpha)``, precomputed for the kernels.
    r : (7, 3)
        Origin of DH frame i seen from origin i-1, in frame i: ``(a, d sin(alpha), d cos(alpha))``.
    axis : (7, 3)
        Joint i's axis (z of frame i-1) in frame i: ``(0, sin(alpha), cos(alpha))``.
    armature : (7, 7)
        Joint-space inertia of the drives, added to the links' :math:`M(q)` (Pinocchio's
        ``armature``, here a full matrix for the shoulder's cable coupling): the motors'
        rotors reflected through their gearboxes, :func:`bimanual.robot.drive.
        reflected_inertia` [kg m^2]. Zero for the paper's arm.
    """

    base: Array
    dh: Array
    mass: Array
    com: Array
    inertia: Array
    gravity: Array
    q_min: Array
    q_max: Array
    tau_max: Array
    sin_alpha: Array
    cos_alpha: Array
    r: Array
    axis: Array
    armature: Array


def dh_transform(a: float, d: float, alpha: float, theta: float) -> Array:
    """Standard DH link transform ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` (paper Eq. 3, erratum).

    The paper prints Eq. (3) in modified (Craig) form with typos; the iCub numbers are
    standard DH (docs/sources.md, 'DH parameters').
    """
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def base_transform(side: str) -> Array:
    """Root -> arm DH frame 0: ``H0 T_torso1(0) T_torso2(0) T_torso3(0)`` (torso blocked)."""
    base = np.array(params.H0, dtype=np.float64)
    for a, d, alpha, offset in params.torso_dh(side):
        base = base @ dh_transform(a, d, alpha, offset)
    return base


def _inertia_matrix(
    ixx: float, ixy: float, ixz: float, iyy: float, iyz: float, izz: float
) -> Array:
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def build_model(side: str, version: str) -> ArmModel:
    """Assemble the :class:`ArmModel` of the ``side`` arm at hardware ``version``.

    ``side`` and ``version`` must be valid keys (checked by :func:`bimanual.robot.icub_arm`).
    """
    dh = params.arm_dh(side, version)
    inertials = params.INERTIALS[side]
    alpha = dh[:, 2]
    sa, ca = np.sin(alpha), np.cos(alpha)
    q_range = np.deg2rad(np.array(params.JOINT_RANGE_DEG, dtype=np.float64))
    arrays = ArmModel(
        base=base_transform(side),
        dh=dh,
        mass=np.array([m for m, _, _ in inertials]),
        com=np.array([c for _, c, _ in inertials]),
        inertia=np.array([_inertia_matrix(*i) for _, _, i in inertials]),
        gravity=np.array(params.GRAVITY_ROOT, dtype=np.float64),
        q_min=q_range[:, 0].copy(),
        q_max=q_range[:, 1].copy(),
        tau_max=np.array(params.TORQUE_LIMITS, dtype=np.float64),
        sin_alpha=sa,
        cos_alpha=ca,
        r=np.column_stack((dh[:, 0], dh[:, 1] * sa, dh[:, 1] * ca)),
        axis=np.column_stack((np.zeros(params.N_JOINTS), sa, ca)),
        armature=np.zeros((params.N_JOINTS, params.N_JOINTS)),
    )
    return ArmModel(*(np.ascontiguousarray(x, dtype=np.float64) for x in arrays))


def plant_model(
    model: ArmModel,
    mass_scale: float = 1.0,
    payload_kg: float = 0.0,
    link_mass_scale: Array | None = None,
    com_offset: Array | None = None,
) -> ArmModel:
    r"""The arm as it really is, when it differs from the controller's model.

    Link i's mass and inertia scaled by ``mass_scale`` times ``link_mass_scale[i]`` (a model
    that under- or over-estimates the arm, as a whole or link by link), its centre of mass
    moved by ``com_offset[i]`` (DH frame i [m]), and a point mass ``payload_kg`` at the hand
    origin (an unmodelled object or hand). The payload joins the last link: with link mass
    :math:`m`, centre :math:`c` and the payload :math:`m_p` at the frame origin, the new
    centre is :math:`c' = m c / (m + m_p)` and the inertia about it gains the parallel-axis
    terms of both bodies, :math:`m\,S(c - c') + m_p\,S(c')` with
    :math:`S(d) = |d|^2 E - d d^T`. Kinematics and the armature are unchanged.
    """
    scale = mass_scale * (np.ones(7) if link_mass_scale is None else np.asarray(link_mass_scale))
    mass = model.mass * scale
    com = model.com + (0.0 if com_offset is None else np.asarray(com_offset))
    inertia = model.inertia * scale[:, None, None]
    if payload_kg > 0.0:
        m, c = mass[-1], com[-1].copy()
        c_new = m * c / (m + payload_kg)
        for body_mass, d in ((m, c - c_new), (payload_kg, c_new)):
            inertia[-1] += body_mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
        mass[-1] = m + payload_kg
        com[-1] = c_new
    return model._replace(
        mass=np.ascontiguousarray(mass),
        com=np.ascontiguousarray(com),
        inertia=np.ascontiguousarray(inertia),
    )


def with_armature(model: ArmModel, armature: Array) -> ArmModel:
    """``model`` with the drives' joint-space inertia ``armature`` (7, 7) [kg m^2]."""
    return model._replace(armature=np.ascontiguousarray(armature, dtype=np.float64))


class ArmData(NamedTuple):
    """Scratch of the robot algorithms for one arm: what they compute, never the model.

    After Pinocchio's model / data split: an :class:`ArmModel` holds what never changes, an
    :class:`ArmData` (from :func:`arm_data`) what an evaluation writes, and every algorithm
    of :mod:`bimanual.robot.kinematics` and :mod:`bimanual.robot.dynamics` takes both,
    ``algorithm(model, data, ...)``. Each field names who writes it; an algorithm reads
    only what its docstring says an earlier one (usually :func:`~bimanual.robot.dynamics.
    prepare`) left there. One record is one arm's state at a time: not to be shared between
    threads.

    Attributes
    ----------
    trig : (7, 2)
        ``cos(theta_i), sin(theta_i)`` of the link angles (``link_trig``).
    rot : (8, 3, 3)
        Rotations of DH frames 0..7 in the root frame (``frames``).
    pos : (8, 3)
        Origins of DH frames 0..7 in the root frame [m] (``frames``).
    omega, domega : (7, 3)
        Angular velocity and acceleration of link i in frame i (Newton-Euler's outward pass).
    acc_com : (7, 3)
        Linear acceleration of link i's centre of mass in frame i (same pass).
    zero : (7,)
        Zeros: the acceleration and hand force of the gravity and bias passes.
    mass : (7, 7)
        The joint-space inertia of forward dynamics, overwritten by its Cholesky factor.
    """

    trig: Array
    rot: Array
    pos: Array
    omega: Array
    domega: Array
    acc_com: Array
    zero: Array
    mass: Array


def arm_data() -> ArmData:
    """A fresh :class:`ArmData` for one 7-joint arm (``zero`` zeroed, the rest undefined)."""
    n = params.N_JOINTS
    return ArmData(
        trig=np.empty((n, 2)),
        rot=np.empty((n + 1, 3, 3)),
        pos=np.empty((n + 1, 3)),
        omega=np.empty((n, 3)),
        domega=np.empty((n, 3)),
        acc_com=np.empty((n, 3)),
        zero=np.zeros(n),
        mass=np.empty((n, n)),
    )
