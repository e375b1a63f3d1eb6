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
- the follower's plant changes of the scenario (``follower.plant``), as the analytic plant
  has them (:func:`bimanual.robot.model.plant_model`, :func:`apply_plant`): link i's mass
  and its inertia about its centre of mass times ``mass_scale * link_mass_scale[i]``, its
  centre of mass moved by ``com_offset_m[i]`` (DH frame i), then a payload at the
  follower's hand origin;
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
from bimanual.robot.model import dh_transform
from bimanual.scenario.loading import PALM_NORMAL_SIGN, Scenario
from bimanual.scenario.tables import PlantTable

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
    apply_plant(spec, scenario, config)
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
    ball_body = model.body("ball").id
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


#: The ``follower.plant`` keys that :func:`apply_plant` gives a meaning in the engine; a key
#: of the table not listed here is refused on MuJoCo when it differs from its default.
PLANT_KEYS = frozenset({"mass_scale", "payload_kg", "link_mass_scale", "com_offset_m"})


def check_plant_keys(plant: PlantTable, handled: frozenset[str] = PLANT_KEYS) -> None:
    """InputError naming the first ``follower.plant`` key set away from its default that
    the engine has no meaning for (it would otherwise be silently ignored on MuJoCo)."""
    from bimanual.errors import InputError

    for key, field in type(plant).model_fields.items():
        if key not in handled and getattr(plant, key) != field.default:
            raise InputError(
                f"follower.plant.{key}: not modelled by the MuJoCo backend "
                "(use --backend analytic, or leave it at its default)"
            )


def _probe(spec: Any, scenario: Scenario) -> tuple[Any, Any]:
    """A probe compile of ``spec`` with its follower at its initial pose, kinematics done."""
    mj = mujoco()
    probe = spec.compile()
    data = mj.MjData(probe)
    for i, name in enumerate(ARM_JOINTS["right"]):
        data.qpos[probe.jnt_qposadr[probe.joint(name).id]] = scenario.q0_follower[i]
    mj.mj_kinematics(probe, data)
    return probe, data


def follower_links(probe: Any) -> dict[int, int]:
    """Body id -> follower link i for every body of ``probe`` that joint i moves and no later
    joint does (the link's own body and its static children: DH frames, sensors)."""
    index = {probe.joint(name).id: i for i, name in enumerate(ARM_JOINTS["right"])}
    links: dict[int, int] = {}
    for body in range(1, probe.nbody):
        b = body
        while b > 0 and probe.body_jntnum[b] == 0:
            b = int(probe.body_parentid[b])
        joint = int(probe.body_jntadr[b]) if b > 0 else -1
        if joint in index:
            links[body] = index[joint]
    return links


def dh_rotations(scenario: Scenario) -> np.ndarray:
    r"""Rotations (7, 3, 3) of the follower's DH frames 1..7 in the root frame at its initial
    pose: :math:`R_i = R_0 \prod_{k \le i} R_z(\theta_k) R_x(\alpha_k)`
    (:func:`bimanual.robot.model.dh_transform`)."""
    model = scenario.follower.model
    T = model.base.copy()
    out = np.empty((7, 3, 3))
    for i in range(7):
        a, d, alpha, offset = model.dh[i]
        T = T @ dh_transform(a, d, alpha, offset + scenario.q0_follower[i])
        out[i] = T[:3, :3]
    return out


def apply_plant(spec: Any, scenario: Scenario, config: MujocoTable) -> None:
    r"""The follower's ``[follower.plant]`` in ``spec`` (module doc), before its fusion.

    As :func:`bimanual.robot.model.plant_model`, with :math:`s_i` = ``mass_scale *
    link_mass_scale[i]`` and :math:`\delta_i` = ``com_offset_m[i]`` (DH frame i): every body
    :math:`b` of link i (:func:`follower_links`: the URDF splits a link into bodies that the
    fusion joins) gets mass :math:`s_i m_b`, inertia about its centre of mass
    :math:`s_i I_b`, and its centre of mass moved by :math:`R_b^T R_i \delta_i` (the same
    vector in the root frame for all of them; :math:`R_b` from a probe compile,
    :math:`R_i` from :func:`dh_rotations`, both fixed on the link, so the pose does not
    matter). Scaling and moving all of a link's parts alike scales the joined link's mass
    and inertia about its centre by :math:`s_i` and moves that centre by :math:`\delta_i`.
    Then the payload: a body of ``payload_kg`` at the hand's DH origin, which the fusion
    joins to the hand with the parallel-axis terms of the analytic plant.
    """
    plant = scenario.config.follower.plant
    check_plant_keys(plant)
    scale = plant.mass_scale * np.asarray(plant.link_mass_scale, dtype=float)
    offset = np.asarray(plant.com_offset_m, dtype=float)
    if np.any(scale != 1.0) or np.any(offset):
        probe, data = _probe(spec, scenario)
        root = data.site_xmat[probe.site(ROOT_LINK).id].reshape(3, 3)
        dh = dh_rotations(scenario)
        for body_id, i in follower_links(probe).items():
            body = spec.body(probe.body(body_id).name)
            if not body.explicitinertial:
                continue  # a frame without an inertial (a sensor's): nothing to scale
            body.mass = body.mass * scale[i]
            if np.isnan(body.fullinertia[0]):  # given as principal moments and axes
                body.inertia = np.asarray(body.inertia) * scale[i]
            else:
                body.fullinertia = np.asarray(body.fullinertia) * scale[i]
            body_in_root = root.T @ data.xmat[body_id].reshape(3, 3)
            body.ipos = np.asarray(body.ipos) + body_in_root.T @ dh[i] @ offset[i]
    if plant.payload_kg > 0.0:
        payload = spec.body("r_hand_dh_frame").add_body(name="payload")
        payload.explicitinertial = True
        payload.mass = plant.payload_kg
        payload.inertia = [config.massless_link_inertia_kg_m2] * 3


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
