"""The MuJoCo world: the official iCub's two arms, two palm plates and a ball between them.

:func:`build_world` compiles it for a scenario and an engine table:

- the URDF of :mod:`bimanual.backends.mujoco.arm_urdf` (torso and the rest fixed; arms
  free), its root link fixed in the world, gravity along -z of the root frame;
- a motor on each of the 14 arm joints (joint torque, limited to the URDF's effort limits);
- a palm plate on each hand's DH frame (``*_hand_dh_frame``): a thin box whose outer face
  holds the frame's origin, the analytic model's hand point, facing out of the palm
  (``PALM_NORMAL_SIGN`` times the frame's z axis);
- a free ball of the scenario's radius and the engine table's mass, at the hands' midpoint,
  in contact with the two palms only (two explicit contact pairs, elliptic friction cones):
  the contacts' solref is computed from the compiled model's inverse inertia
  (:func:`bimanual.backends.mujoco.contact.direct_solref`) so that each palm's contact has twice the
  scenario's stiffness and damping (:data:`bimanual.backends.mujoco.contact.SERIES`);
- the follower's plant changes of the scenario (``follower.plant``): every right-arm link's
  mass and inertia scaled, and a payload at the follower's hand origin;
- the follower's rotors (``follower.motors``), as fixed tendons with armature
  (:mod:`bimanual.backends.mujoco.drives`).

Positions the rest of the project sees are in the iCub root frame (``root_link``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from bimanual.backends.mujoco.arm_urdf import ARM_JOINTS, ROOT_LINK, arm_urdf
from bimanual.backends.mujoco.contact import SERIES, direct_solref, impratio_for
from bimanual.backends.mujoco.drives import add_rotors
from bimanual.backends.mujoco.library import mujoco
from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.scenario.loading import PALM_NORMAL_SIGN, Scenario

SIDES = ("left", "right")


@dataclass
class World:
    """A compiled world and the indices the loop reads and writes.

    Attributes
    ----------
    mj : module
        The ``mujoco`` module.
    model, data : MjModel, MjData
    qpos, dof, actuator : dict of side -> ndarray (7,)
        Each arm's joint position addresses, velocity addresses and motor ids, in the
        project's joint order.
    hand_site : dict of side -> int
        A site at each ``*_hand_dh_frame`` (the DH hand frame; the static bodies are fused
        into their parents, so the frame is a site of the hand's link).
    palm_geom : tuple of int
        The leader's (left) and the follower's (right) palm geoms.
    ball_body : int
    ball_qpos, ball_dof : int
        First address of the ball's free joint in ``qpos`` (7 values) and ``qvel`` (6).
    root_rotation, root_position : ndarray
        ``root_link``'s pose in the world; root-frame vector = ``R^T (p - p_root)``.
    contact_stiffness, contact_damping : float
        Each palm contact's :math:`k_c` [N/m] and :math:`b_c` [N s/m].
    inverse_inertia : float
        The contacts' :math:`A` used for their solref [1/kg] (the two palms' agree).
    substeps : int
        Engine steps per control tick.
    """

    mj: Any
    model: Any
    data: Any
    qpos: dict[str, np.ndarray]
    dof: dict[str, np.ndarray]
    actuator: dict[str, np.ndarray]
    hand_site: dict[str, int]
    palm_geom: tuple[int, int]
    ball_body: int
    ball_qpos: int
    ball_dof: int
    root_rotation: np.ndarray
    root_position: np.ndarray
    contact_stiffness: float
    contact_damping: float
    inverse_inertia: float
    substeps: int

    def to_root(self, p_world: np.ndarray) -> np.ndarray:
        """A world point in the root frame."""
        return self.root_rotation.T @ (np.asarray(p_world) - self.root_position)

    def hand(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """The ``side`` hand's DH frame (position, rotation) in the root frame, as last computed."""
        site = self.hand_site[side]
        rot = self.root_rotation.T @ self.data.site_xmat[site].reshape(3, 3)
        return self.to_root(self.data.site_xpos[site]), rot

    def ball_position(self) -> np.ndarray:
        """The ball's centre in the root frame [m]."""
        return self.to_root(self.data.xpos[self.ball_body])

    def set_arms(self, q_leader: np.ndarray, q_follower: np.ndarray) -> None:
        """Both arms at these joints, at rest."""
        for side, q in (("left", q_leader), ("right", q_follower)):
            self.data.qpos[self.qpos[side]] = q
            self.data.qvel[self.dof[side]] = 0.0

    def place_ball(self, centre_root: np.ndarray) -> None:
        """The ball at ``centre_root`` (root frame), at rest, unrotated."""
        world = self.root_rotation @ np.asarray(centre_root) + self.root_position
        a = self.ball_qpos
        self.data.qpos[a : a + 3] = world
        self.data.qpos[a + 3 : a + 7] = (1.0, 0.0, 0.0, 0.0)
        self.data.qvel[self.ball_dof : self.ball_dof + 6] = 0.0


def _palm(body: Any, mj: Any, side: str, half: tuple[float, float, float]) -> Any:
    """A palm plate on ``body`` (a hand DH frame): outer face through its origin."""
    sign = PALM_NORMAL_SIGN[side]
    return body.add_geom(
        name=f"{side}_palm",
        type=mj.mjtGeom.mjGEOM_BOX,
        size=list(half),
        # the plate lies behind the face, against the palm normal sign * z
        pos=[0.0, 0.0, -sign * half[2]],
        contype=0,
        conaffinity=0,
        mass=0.0,
        rgba=[0.8, 0.6, 0.4, 1.0],
    )


#: Armature [kg m^2] that makes an arm immovable for a squeeze rig (:func:`build_world`):
#: 1e6 against link inertias of 1e-3..1e-1, so a few newtons at the hand accelerate it by
#: ~1e-6 rad/s^2 and it moves only as its joint velocities are set.
RIGID_ARMATURE = 1e6


def build_world(scenario: Scenario, config: MujocoTable, *, rigid_arms: bool = False) -> World:
    """The world of ``scenario`` under ``config``, arms at their initial poses (module doc).

    ``rigid_arms`` gives every arm joint :data:`RIGID_ARMATURE`: the palms become plates that
    move only as the arms' joint velocities are set, the rig of a static or a constant-rate
    squeeze (:mod:`bimanual.backends.mujoco.squeeze`).
    """
    from bimanual.errors import InputError

    mj = mujoco()
    substeps = round(scenario.dt / config.timestep_s)
    if substeps < 1 or abs(substeps * config.timestep_s - scenario.dt) > 1e-12:
        raise InputError(
            f"mujoco.timestep_s: {config.timestep_s} s must divide the control period "
            f"{scenario.dt} s into whole steps"
        )
    spec = mj.MjSpec.from_string(
        arm_urdf(
            config.urdf_robot, config.massless_link_mass_kg, config.massless_link_inertia_kg_m2
        )
    )
    spec.option.timestep = config.timestep_s
    spec.option.integrator = getattr(mj.mjtIntegrator, f"mjINT_{config.integrator.upper()}")
    spec.option.cone = mj.mjtCone.mjCONE_ELLIPTIC
    ball_cfg = config.ball
    spec.option.impratio = impratio_for(ball_cfg.impedance, ball_cfg.friction_softness)
    limits = scenario.config.follower.torque_limit_nm
    for side in SIDES:
        for i, name in enumerate(ARM_JOINTS[side]):
            joint = spec.joint(name)
            # [linear, then the polynomial terms MuJoCo 4 adds]: linear viscous only
            joint.damping = [config.joint_damping_nm_s_per_rad, 0.0, 0.0]
            joint.frictionloss = 0.0
            joint.armature = RIGID_ARMATURE if rigid_arms else 0.0
            motor = spec.add_actuator(name=f"{name}_motor", target=name)
            motor.trntype = mj.mjtTrn.mjTRN_JOINT
            motor.set_to_motor()
            motor.ctrllimited = 1
            motor.ctrlrange = [-limits[i], limits[i]]
        hand = spec.body(f"{side[0]}_hand_dh_frame")
        _palm(hand, mj, side, config.palm.half_size_m)
        hand.add_site(name=f"{side}_hand")
    spec.body(ROOT_LINK).add_site(name=ROOT_LINK)
    plant = scenario.config.follower.plant
    if plant.payload_kg > 0.0:
        payload = spec.body("r_hand_dh_frame").add_body(name="payload")
        payload.explicitinertial = True
        payload.mass = plant.payload_kg
        payload.inertia = [config.massless_link_inertia_kg_m2] * 3
    hand_l = scenario.leader.fk(scenario.q0_leader)[:3, 3]
    hand_f = scenario.follower.fk(scenario.q0_follower)[:3, 3]
    radius = scenario.ball.radius
    ball = spec.worldbody.add_body(name="ball", pos=list(0.5 * (hand_l + hand_f)))
    ball.add_freejoint(name="ball")
    ball.add_geom(
        name="ball",
        type=mj.mjtGeom.mjGEOM_SPHERE,
        size=[radius, 0.0, 0.0],
        mass=ball_cfg.mass_kg,
        contype=0,
        conaffinity=0,
        rgba=[0.9, 0.3, 0.2, 1.0],
    )
    d = ball_cfg.impedance
    for side in SIDES:
        spec.add_pair(
            name=f"{side}_palm_ball",
            geomname1=f"{side}_palm",
            geomname2="ball",
            # sliding and torsional friction: a foam ball's contact is a patch, not a point
            condim=4 if ball_cfg.torsional_friction_m > 0.0 else 3,
            friction=[
                ball_cfg.friction,
                ball_cfg.friction,
                ball_cfg.torsional_friction_m,
                0.0,
                0.0,
            ],
            solimp=[d, d, 0.001, 0.5, 2.0],
            # the direct form's damping B_s = B d makes the slip rate B (contact module)
            solreffriction=[0.0, -ball_cfg.friction_damping_per_s * d],
        )
    if not rigid_arms:
        add_rotors(spec, scenario)  # the follower's drives' inertia (follower.motors)
    # Bodies without a joint (the fixed robot, the DH frames) are fused into their parents:
    # 60 bodies become 16, and an engine step costs about half.
    spec.fuse_static()
    model = spec.compile()
    data = mj.MjData(model)
    qpos = {
        s: np.array([model.jnt_qposadr[model.joint(n).id] for n in ARM_JOINTS[s]]) for s in SIDES
    }
    dof = {s: np.array([model.jnt_dofadr[model.joint(n).id] for n in ARM_JOINTS[s]]) for s in SIDES}
    actuator = {
        s: np.array([model.actuator(f"{n}_motor").id for n in ARM_JOINTS[s]]) for s in SIDES
    }
    right_bodies = {model.jnt_bodyid[model.joint(n).id] for n in ARM_JOINTS["right"]}
    if plant.mass_scale != 1.0:
        # every body the follower's joints move, the links the analytic plant scales
        moving = [b for b in range(model.nbody) if _ancestor_in(model, b, right_bodies)]
        model.body_mass[moving] *= plant.mass_scale
        model.body_inertia[moving] *= plant.mass_scale
    ball_body = model.body("ball").id
    # The constants MuJoCo derives at qpos0 (the contacts' inverse inertia among them) follow
    # a change of mass. (qpos0 itself stays the URDF's zero: MuJoCo measures a hinge's angle
    # from it.)
    mj.mj_setConst(model, data)
    mj.mj_resetData(model, data)
    _skip_empty_passive(mj, model)
    world = World(
        mj=mj,
        model=model,
        data=data,
        qpos=qpos,
        dof=dof,
        actuator=actuator,
        hand_site={s: model.site(f"{s}_hand").id for s in SIDES},
        palm_geom=(model.geom("left_palm").id, model.geom("right_palm").id),
        ball_body=ball_body,
        ball_qpos=int(model.jnt_qposadr[model.body_jntadr[ball_body]]),
        ball_dof=int(model.jnt_dofadr[model.body_jntadr[ball_body]]),
        root_rotation=np.eye(3),
        root_position=np.zeros(3),
        contact_stiffness=SERIES * scenario.ball.stiffness,
        contact_damping=SERIES * scenario.ball.damping,
        inverse_inertia=0.0,
        substeps=substeps,
    )
    world.set_arms(scenario.q0_leader, scenario.q0_follower)
    mj.mj_forward(model, data)
    root = model.site(ROOT_LINK).id
    world.root_rotation = data.site_xmat[root].reshape(3, 3).copy()
    world.root_position = data.site_xpos[root].copy()
    world.place_ball(0.5 * (hand_l + hand_f))
    _calibrate(world, d)
    mj.mj_forward(model, data)
    return world


def _skip_empty_passive(mj: Any, model: Any) -> None:
    """Disable the passive-force stage (``mjDSBL_SPRING | mjDSBL_DAMPER``) if it computes
    nothing: no joint stiffness or damping, no tendon or flex, no gravity compensation, no
    fluid. Its forces are then exactly zero and the trace is the same to the bit
    (``scripts/mujoco_engine_study.py``); it saves ~1 us of an engine step's ~10.
    """
    used = (
        np.any(model.jnt_stiffness)
        or np.any(model.dof_damping)
        or model.ntendon > 0
        or model.nflex > 0
        or np.any(model.body_gravcomp)
        or model.opt.density > 0.0
        or model.opt.viscosity > 0.0
    )
    if not used:
        bits = mj.mjtDisableBit
        model.opt.disableflags |= int(bits.mjDSBL_SPRING) | int(bits.mjDSBL_DAMPER)


def _ancestor_in(model: Any, body: int, roots: set[int]) -> bool:
    """Whether ``body`` is one of ``roots`` or below one."""
    while body > 0:
        if body in roots:
            return True
        body = int(model.body_parentid[body])
    return False


def _calibrate(world: World, impedance: float) -> None:
    """Set the pairs' solref so that each palm's contact is :math:`k_c p + b_c \\dot p`.

    :math:`A` is what MuJoCo's ``mj_diagApprox`` uses for a contact's normal row: the sum of
    the two bodies' translational ``body_invweight0``. The two palms' values differ a little
    (left and right URDF inertials), so each pair gets its own.
    """
    model = world.model
    ball_weight = float(model.body_invweight0[world.ball_body, 0])
    weights = []
    for pair, geom in enumerate(world.palm_geom):
        body = int(model.geom_bodyid[geom])
        inverse_inertia = float(model.body_invweight0[body, 0]) + ball_weight
        weights.append(inverse_inertia)
        model.pair_solref[pair] = direct_solref(
            world.contact_stiffness, world.contact_damping, impedance, inverse_inertia
        )
    world.inverse_inertia = float(np.mean(weights))
