r"""The realistic follower's drives in the engine: the rotors' inertia and the motors' friction.

The analytic plant (:mod:`bimanual.tick.plant`) adds to the follower's links what its
drives bring (:mod:`bimanual.robot.drive`): the rotors' inertia reflected through the
gearboxes :math:`N` and the shoulder's and wrist's couplings :math:`T = K^{-1}`,

.. math:: M_r = T^T \mathrm{diag}(N^2 J_m)\, T = \sum_k N_k^2 J_{m,k}\; t_k^T t_k,

(:math:`t_k` the row :math:`k` of :math:`T`: rotor :math:`k` turns at
:math:`\dot\theta_k = N_k\, t_k \dot q`), and the motors' friction :math:`\tau_f(\dot q)`
through the same gears. Here, with the same switches (``follower.motors.enabled``,
``follower.friction.enabled``):

- **the rotors** (:func:`add_rotors`): one fixed tendon a motor, of length
  :math:`t_k q` and armature :math:`N_k^2 J_{m,k}`; MuJoCo adds a tendon's armature
  :math:`a\,J_{ten}^T J_{ten}` to the joint-space inertia, here
  :math:`N_k^2 J_{m,k}\, t_k^T t_k`, so the tendons add :math:`M_r` itself, off-diagonal
  terms included, inside the mass matrix that MuJoCo factors each step. Joint armature
  alone is diagonal and cannot carry the shoulder's coupling (-0.45 kg m^2 off the diagonal
  against 0.53 on it); the coupling as a torque :math:`-M_{r,off}\ddot q` would need the
  step's own acceleration, and taken from the last step it is an explicit loop of gain
  :math:`\rho((M + M_{r,diag})^{-1} M_{r,off})`, 1.47 at the initial pose with
  ``configs/icub-realistic.toml``'s drives: unstable. The tendons are exact (MuJoCo's mass
  matrix less the rotor-free one is :math:`M_r` to 1e-18 kg m^2,
  ``tests/mujoco/test_mujoco_realistic.py``) and implicit;
- **the friction** (:func:`apply_friction`): the analytic tick's own kernel
  (:func:`bimanual.robot.drive.friction_torque`) at the follower's velocity at the start of
  each engine step, into ``qfrc_applied`` (not ``ctrl``: the motors' torque limit is the
  boards', :func:`bimanual.tick.board.board_torque`, and friction acts behind it). The
  analytic plant evaluates it at every RK4 stage; here it is held over an engine step
  (0.25 ms), explicit in the velocity: stable while :math:`h\,\lambda_{max}(M^{-1}
  \partial\tau_f/\partial\dot q)` stays below 2; it is 0.19 at the initial pose with the
  file's values (the tanh's steepest slope, rotors included in :math:`M`).

The boards' torque loop, the friction compensation, the sensors and the controller's rate
and latency are the controller's side, and :func:`bimanual.tick.step.controller_step` runs
them on the engine's measured state as on the analytic plant's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bimanual._jit import kernel
from bimanual.backends.mujoco.arm_urdf import ARM_JOINTS
from bimanual.robot.drive import Friction, friction_torque, joint_friction
from bimanual.scenario.loading import Scenario

#: The side whose arm is the follower in the world (:mod:`bimanual.backends.mujoco.world`).
FOLLOWER = "right"

#: Couplings smaller than this in :math:`T` are zeros of the matrix, not a tendon's joint.
COUPLING_ZERO = 1e-15


def add_rotors(spec: Any, scenario: Scenario) -> int:
    """Add the follower's rotors to ``spec`` (an MjSpec) as fixed tendons; return how many.

    None when ``follower.motors`` is missing or disabled (the ideal plant).
    """
    motors = scenario.config.follower.motors
    if motors is None or not motors.enabled:
        return 0
    T = motors.joint_from_motor()
    N = np.asarray(motors.gear_ratio, dtype=float)
    Jm = np.asarray(motors.rotor_inertia_kg_m2, dtype=float)
    joints = ARM_JOINTS[FOLLOWER]
    added = 0
    for k in range(7):
        armature = float(N[k] ** 2 * Jm[k])
        if armature == 0.0:
            continue
        tendon = spec.add_tendon(name=f"{FOLLOWER}_rotor_{k}")
        tendon.armature = armature
        for j in range(7):
            if abs(T[k, j]) > COUPLING_ZERO:
                tendon.wrap_joint(joints[j], float(T[k, j]))
        added += 1
    return added


def plant_friction(scenario: Scenario) -> Friction:
    """The follower's motor friction at the joints, as the analytic plant has it
    (:func:`bimanual.robot.drive.joint_friction` of the scenario's tables)."""
    follower = scenario.config.follower
    return joint_friction(follower.friction, follower.motors)


@kernel
def apply_friction(fr, qvel, dof, qfrc_applied, v, tau):
    r"""``qfrc_applied[dof] = -`` :math:`\tau_f(\dot q)`, :math:`\dot q` = ``qvel[dof]``.

    ``fr``: a :class:`~bimanual.robot.drive.Friction`; ``dof``: the follower's seven velocity
    addresses (int64); ``v``, ``tau``: (7,) scratch. Both MuJoCo loops call this one
    compiled kernel, so their forces are the same bits.
    """
    for i in range(7):
        v[i] = qvel[dof[i]]
    friction_torque(fr, v, tau)
    for i in range(7):
        qfrc_applied[dof[i]] = -tau[i]


__all__ = ["FOLLOWER", "add_rotors", "apply_friction", "plant_friction"]
