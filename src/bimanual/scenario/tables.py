"""The scenario file's typed tables: one model per TOML table, one field per key.

:func:`scenario_model` is the model of a whole file (``configs/paper.toml``): its nested
models mirror the file's tables one to one and their field names are the file's keys, so a
value has one name from the file to the compiled tick's parameters (there the unit suffix
drops: ``follower.reference_sigma_threshold_m`` is ``TickParams.reference_sigma_threshold``).
Every constraint is declared on its field; the checks that involve several tables (the
initial poses inside the joint limits, the ball held between palms facing each other) are
the model's validators, so a file is checked entirely when it is loaded.

The ``[controller]`` table has a sub-table for each registered controller that declares one
(:attr:`bimanual.control.ControllerSpec.tables`); the model is rebuilt when the registry
changes, and its JSON Schema (:func:`scenario_schema`, ``bimanual scenario schema``)
includes them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Literal, NamedTuple, get_args

import numpy as np
from pydantic import Field, PrivateAttr, create_model, model_validator

from bimanual.control.registry import (
    ControllerConfig,
    controller_model,
    get_controller,
    registry_state,
)
from bimanual.ik.clik import ClikConfig
from bimanual.operator.device_map import DeviceMapConfig, Vector3
from bimanual.operator.spec import OperatorTable
from bimanual.robot import VERSIONS, Arm, icub_arm
from bimanual.robot.drive import FrictionConfig, MotorsConfig
from bimanual.robot.params import GRAVITY_ROOT
from bimanual.tick.board import TorqueLoopConfig
from bimanual.tick.hardware import TimingConfig, check_follower, schedule
from bimanual.tick.sensors import SensingConfig
from bimanual.validation import (
    Finite,
    Flag,
    Integer,
    KeyedError,
    NonNegative,
    Positive,
    StrictModel,
    Text,
    joints,
)

#: Sign of the hand frame's z axis that points out of the palm. The last DH link shifts the
#: hand origin by d = -16 mm (left) / +16 mm (right) along z, from the wrist axis to the palm
#: (docs/sources.md, 'DH parameters'), so the palm's outward normal is -z on the left hand
#: and +z on the right.
PALM_NORMAL_SIGN = {"left": -1.0, "right": 1.0}

#: Largest ball stiffness a file may give [N/m]: against a hand of ~1 kg the contact's
#: period 2 pi sqrt(m / k) is then 20 ms, 20 ticks at 1 kHz; a stiffer one is no foam ball, and
#: an absurd one (1e308) asked a haptic device for 1e306 N (issue 35).
MAX_BALL_STIFFNESS_N_PER_M = 1e5
#: Largest device force per newton on the hand [-].
MAX_FORCE_FEEDBACK_GAIN = 10.0
#: Largest rated force of a desktop haptic device a file may give [N] (the Falcon's is ~9 N,
#: docs/sources.md, 'Haptic device'; larger grounded devices render a few tens).
MAX_DEVICE_FORCE_N = 100.0

#: Leader IK forms (see :mod:`bimanual.ik`).
IkMode = Literal["paper", "clik"]

#: Follower servo forms (see :mod:`bimanual.tick.plant`).
ServoMode = Literal["digital", "implicit"]

#: Follower reference forms, Eqs. (16)-(17) (see :func:`bimanual.tick.step._reference_step`):
#: the paper as printed (J at the measured joints, explicit Euler), the paper's integral
#: taken as the leader's Eq. (9) (RK4, J at the reference joints), CLIK of X^l + p n, and one
#: Euler step closed on X^l + p n (J at the reference joints).
ReferenceMode = Literal["paper-euler", "paper-rk4", "clik", "closed-euler"]

#: A joint configuration [deg], one angle per joint.
Pose = joints(Finite)


#: A hardware version of the iCub arm (:data:`bimanual.robot.VERSIONS`).
Version = Literal["1", "1.7", "2"]
assert get_args(Version) == VERSIONS, "Version must list bimanual.robot.VERSIONS"


class TimeTable(StrictModel):
    """``[time]``: the control rate, the plant's steps, the run's length."""

    control_rate_hz: Positive = Field(description="[Hz] control (and device) rate")
    plant_substeps: Integer = Field(ge=1, description="[-] plant steps per control period")
    duration_s: Positive = Field(description="[s] length of the run")


class RobotTable(StrictModel):
    """``[robot]``: which iCub arm."""

    version: Version = Field(description="[-] hardware version of the DH table")


class LeaderTable(StrictModel):
    """``[leader]``: the left arm, driven by the operator through its IK."""

    q0_deg: Pose = Field(description="[deg] initial joints, inside the joint limits")  # type: ignore[valid-type]
    ik: IkMode = Field(description='[-] the paper\'s open-loop IK ("paper") or CLIK ("clik")')
    clik: ClikConfig = Field(
        ClikConfig.model_validate({}), description='CLIK\'s gains and limits (ik = "clik")'
    )


#: A centre-of-mass offset [m] in its link's DH frame.
Offset3 = tuple[Finite, Finite, Finite]


class PlantTable(StrictModel):
    """``[follower.plant]``: the real arm against the controller's model."""

    mass_scale: Positive = Field(description="[-] link masses and inertias over the model's")
    payload_kg: NonNegative = Field(description="[kg] unmodelled point mass at the hand")
    link_mass_scale: joints(Positive) = Field(  # type: ignore[valid-type]
        (1.0,) * 7,
        description="[-] per link, times mass_scale: masses and inertias over the model's",
    )
    com_offset_m: joints(Offset3) = Field(  # type: ignore[valid-type]
        ((0.0, 0.0, 0.0),) * 7,
        description="[m] per link: the real centre of mass minus the model's, in its DH frame",
    )


class FollowerTable(StrictModel):
    """``[follower]``: the right arm, under the registered controller."""

    renamed: ClassVar[Mapping[str, str]] = {
        "reference_damping_max": "reference_damping_max_m",
        "max_joint_speed_rad_s": "max_joint_speed_rad_per_s",
    }

    q0_deg: Pose = Field(description="[deg] initial joints, inside the joint limits")  # type: ignore[valid-type]
    torque_limit_nm: joints(Positive) = Field(  # type: ignore[valid-type]
        description="[N m] per joint, the motors' saturation"
    )
    servo: ServoMode = Field(
        description='[-] torque held over each tick ("digital") or PD taken implicitly ("implicit")'
    )
    reference: ReferenceMode = Field(
        description='[-] the reference of Eqs. (16)-(17): the paper as printed ("paper-euler": '
        "J_v at the measured joints, explicit Euler), its integral taken as the leader's Eq. (9) "
        '("paper-rk4": RK4, J_v at the reference joints) or closed loop on the leader\'s hand '
        'plus the initial offset p n ("clik": the leader\'s CLIK; "closed-euler": one Euler step '
        "with J_v at the reference joints)"
    )
    reference_gain_per_s: Positive = Field(
        description='[1/s] "closed-euler": gain K_r of the feedback on X^l + p n (stable for '
        "K_r < 2 x the control rate)"
    )
    reference_damping_max_m: NonNegative = Field(
        description='[m] reference IK ("paper-euler", "closed-euler"): DLS damping cap (0 = the '
        "exact pseudo-inverse)"
    )
    reference_sigma_threshold_m: Positive = Field(
        description='[m] reference IK ("paper-euler", "closed-euler"): singular value of J_v where '
        "damping starts"
    )
    reference_clik: ClikConfig = Field(
        ClikConfig.model_validate({}),
        description='CLIK\'s gains and limits for the reference (reference = "clik")',
    )
    accel_filter_hz: NonNegative = Field(
        description="[Hz] low-pass cutoff of the differenced reference velocity"
    )
    max_joint_speed_rad_per_s: Positive = Field(description="[rad/s] |dq| beyond is a runaway")
    plant: PlantTable = Field(description="the real arm against the controller's model")
    motors: MotorsConfig | None = Field(
        None, description="the drives' reflected rotor inertia (absent: none)"
    )
    friction: FrictionConfig | None = Field(
        None, description="the drives' friction and its compensation (absent: none)"
    )
    torque_loop: TorqueLoopConfig | None = Field(
        None, description="the boards' joint torque loop (absent: torques appear at once)"
    )
    sensing: SensingConfig | None = Field(
        None, description="encoders, F/T sensor and torque estimate (absent: exact, instant)"
    )
    timing: TimingConfig | None = Field(
        None, description="the controller's own rate and latency (absent: every tick, fresh)"
    )


class BallTable(StrictModel):
    """``[ball]``: the compliant ball between the hands (Eqs. 10-12)."""

    radius_m: Positive = Field(description="[m] radius r: held while the hands are < 2r apart")
    stiffness_n_per_m: Positive = Field(
        le=MAX_BALL_STIFFNESS_N_PER_M,
        description="[N/m] contact stiffness, at most 1e5 (a ball, not a steel block)",
    )
    damping_n_s_per_m: NonNegative = Field(description="[N s/m] contact damping")
    damage_compression_m: Positive = Field(
        description="[m] compression beyond which the ball is damaged, < 2r"
    )
    max_palm_tilt_deg: Annotated[Positive, Field(lt=90.0)] = Field(
        description="[deg] largest angle of a palm off the line to the other hand"
    )
    drop_on_palm_tilt: Flag = Field(
        description="[-] true: the grip is checked every tick by loss_criterion (ball_dropped, "
        "cause friction_cone or palm_tilt); false: only the hands parting loses the ball (the "
        "tilt is checked at t = 0 only)"
    )
    loss_criterion: Literal["friction-cone", "palm-tilt"] = Field(
        description='[-] "friction-cone": the ball slips when a palm\'s contact force (squeeze, '
        'weight, acceleration) leaves its Coulomb cone; "palm-tilt": when a palm tilts beyond '
        "max_palm_tilt_deg"
    )
    palm_friction_coefficient: Positive = Field(
        description="[-] mu, Coulomb friction of the palms on the ball (> 0)"
    )
    mass_kg: NonNegative = Field(
        description="[kg] the ball's mass in the grip criterion (>= 0; the contact stays massless)"
    )

    @model_validator(mode="after")
    def _damage_below_diameter(self) -> BallTable:
        if self.damage_compression_m >= 2.0 * self.radius_m:
            raise KeyedError(
                "damage_compression_m",
                f"must be < 2 radius_m = {2.0 * self.radius_m:g}, got {self.damage_compression_m}",
            )
        return self


class SamplingTable(StrictModel):
    """``[device.sampling]``: what a real device adds to its positions."""

    noise_std_m: NonNegative = Field(description="[m] white noise per axis, standard deviation")
    quantum_m: NonNegative = Field(description="[m] encoder quantum (0 = none)")


class PassivityTable(StrictModel):
    """``[device.passivity]``: the time-domain passivity controller on the force port."""

    owner: ClassVar[str | None] = "passivity controller"

    enabled: Flag = Field(
        description="[-] the variable damper that dissipates what the passivity observer "
        "finds generated (the observer's energy is recorded either way)"
    )
    min_speed_m_per_s: NonNegative = Field(
        description="[m/s] below this handle speed the controller adds no damping (its "
        "damping -E / (dt |v|^2) grows without bound as |v| -> 0)"
    )
    max_damping_n_s_per_m: Positive = Field(
        description="[N s/m] the controller's largest damping (held over a tick, a larger "
        "one than the hand's mass / dt reverses the hand within the tick)"
    )


class HumanArmTable(StrictModel):
    """``[human_arm]``: the ranges a reactive operator's endpoint impedance is drawn from."""

    owner: ClassVar[str | None] = "human arm"

    stiffness_min_n_per_m: Positive = Field(description="[N/m] lowest endpoint stiffness")
    stiffness_max_n_per_m: Positive = Field(description="[N/m] highest endpoint stiffness")
    damping_min_n_s_per_m: NonNegative = Field(description="[N s/m] lowest endpoint damping")
    damping_max_n_s_per_m: NonNegative = Field(description="[N s/m] highest endpoint damping")
    mass_min_kg: Positive = Field(description="[kg] lowest endpoint mass")
    mass_max_kg: Positive = Field(description="[kg] highest endpoint mass")
    correction: Flag = Field(
        description="[-] the slower corrective loop on what the operator sees (the plan "
        "shifted by the seen error between where the leader should carry the ball and where "
        "it is)"
    )
    reaction_delay_s: NonNegative = Field(
        description="[s] the corrective loop's visual reaction delay (the channel's delay "
        "is added to it)"
    )
    correction_gain_per_s: NonNegative = Field(
        description="[1/s] K_c: the plan's shift per second per metre of seen error"
    )

    @model_validator(mode="after")
    def _ranges(self) -> HumanArmTable:
        for name in ("stiffness", "damping", "mass"):
            unit = {"stiffness": "n_per_m", "damping": "n_s_per_m", "mass": "kg"}[name]
            lo, hi = getattr(self, f"{name}_min_{unit}"), getattr(self, f"{name}_max_{unit}")
            if lo > hi:
                raise KeyedError(f"{name}_max_{unit}", f"must be >= {name}_min_{unit} = {lo:g}")
        return self


class ChannelTable(StrictModel):
    """``[channel]``: the link between device and simulation, both ways (seeded)."""

    owner: ClassVar[str | None] = "channel"

    delay_s: NonNegative = Field(description="[s] one-way delay of every packet, each way")
    jitter_s: NonNegative = Field(description="[s] extra delay of a packet, uniform in [0, jitter]")
    loss_probability: NonNegative = Field(
        le=1.0, description="[-] probability that a packet is lost, each independently"
    )
    seed: Integer = Field(ge=0, description="[-] seed of the jitter and the losses")
    jitter_buffer: Flag = Field(
        description="[-] the receiver plays the packets out at the fixed delay "
        "ceil((delay + jitter) / dt) ticks, one period a tick (false: the newest arrived, "
        "whose jitter jumps several periods at once)"
    )


class DeviceTable(DeviceMapConfig):
    """``[device]``: the haptic device's map onto the left hand, its sampling, its feedback."""

    owner: ClassVar[str | None] = "haptic device"

    translation_m: Literal["leader-start"] | Vector3 = Field(
        description='[m] root-frame position of the device origin, or "leader-start": the '
        "leader's starting hand (the paper's Eq. 8)",
    )
    force_feedback_gain: NonNegative = Field(
        le=MAX_FORCE_FEEDBACK_GAIN,
        description="[-] device force per newton on the leader's hand, at most 10",
    )
    force_limit_n: Positive = Field(
        le=MAX_DEVICE_FORCE_N,
        description="[N] largest force the device is asked to render (its rated maximum), "
        "at most 100",
    )
    force_feedback_rendered: Literal["force", "force-error"] = Field(
        "force",
        description="what a reactive operator's device renders: \"force\", the ball's force "
        'on the hand (as the live loop does), or "force-error", its change from the run\'s '
        "start (the grasp's squeeze taken out)",
    )
    sampling: SamplingTable = Field(description="the device's noise and quantisation")
    passivity: PassivityTable | None = Field(
        None, description="the passivity controller on the force-feedback port"
    )


class Grasp(NamedTuple):
    """The arms and the initial grasp a scenario's tables describe (SI)."""

    leader: Arm
    follower: Arm
    q0_leader: np.ndarray  # [rad]
    q0_follower: np.ndarray  # [rad]
    distance0: float  # initial hand distance p [m]


class ScenarioTables(StrictModel):
    """A scenario file; :func:`scenario_model` fits ``[controller]`` to the registry."""

    name: Text = Field(description="[-] the scenario's name")
    description: Text = Field("", description="[-] what the scenario is")
    seed: Integer = Field(ge=0, description="[-] seeds the device noise and random operators")
    time: TimeTable
    robot: RobotTable
    leader: LeaderTable
    follower: FollowerTable
    ball: BallTable
    device: DeviceTable
    operator: OperatorTable = Field(description="the operator's motion, by kind")
    human_arm: HumanArmTable | None = Field(
        None, description="a reactive operator's arm at the handle (reactive-human)"
    )
    channel: ChannelTable | None = Field(
        None, description="the delayed, jittered, lossy link of a reactive operator's runs"
    )
    controller: ControllerConfig = Field(description="the follower's controller")

    _grasp: Grasp | None = PrivateAttr(None)

    @property
    def grasp(self) -> Grasp:
        """The arms and the initial grasp (computed once, by the validation)."""
        assert self._grasp is not None
        return self._grasp

    @model_validator(mode="after")
    def _held(self) -> ScenarioTables:
        """The poses are inside the joint limits; the ball is held between facing palms."""
        leader = icub_arm("left", self.robot.version)
        follower = icub_arm("right", self.robot.version)
        q0_l = _pose("leader.q0_deg", self.leader.q0_deg, leader)
        q0_f = _pose("follower.q0_deg", self.follower.q0_deg, follower)
        distance = _check_grasp(self.ball, leader, follower, q0_l, q0_f)
        plan = schedule(self.follower.timing, self.time.control_rate_hz)
        rate = self.time.control_rate_hz / plan.every  # the controller's, where q_d is stepped
        if self.follower.reference_gain_per_s / rate >= 2.0:
            raise KeyedError(
                "follower.reference_gain_per_s",
                f"must be < 2 x the controller's rate = {2 * rate:g} /s (the Euler step's "
                f"stability), got {self.follower.reference_gain_per_s:g}",
            )
        f = self.follower
        check = get_controller(self.controller.name).check_delay
        if check is not None:  # the state's age plus the period the torque is held over
            check(self.controller, (plan.latency + plan.every) / self.time.control_rate_hz)
        problem = servo_problem(f.servo, self.controller.name)
        if problem:
            raise KeyedError("follower.servo", problem)
        check_follower(
            f.servo, f.motors, f.friction, f.sensing, f.torque_loop, f.timing,
            self.time.control_rate_hz,
        )  # fmt: skip
        self._grasp = Grasp(leader, follower, q0_l, q0_f, distance)
        return self


def servo_problem(servo: str, controller: str) -> str | None:
    """Why ``servo`` cannot run ``controller``, or None: the implicit servo takes Eq. (15)'s
    PD into the plant step, which only the feed-forward structure's gains are."""
    structure = get_controller(controller).structure
    if servo == "implicit" and structure != "feedforward":
        return (
            f"'implicit' takes the PD of Eq. (15) into the plant step; {controller} "
            f"({structure} structure) needs 'digital'"
        )
    return None


def _pose(key: str, q0_deg: tuple[float, ...], arm: Arm) -> np.ndarray:
    """A joint configuration given in degrees, inside the arm's joint limits [rad]."""
    q = np.deg2rad(np.array(q0_deg, dtype=np.float64))
    outside = [
        f"{arm.joint_names[i]} = {np.rad2deg(q[i]):.2f} deg not in "
        f"[{np.rad2deg(arm.q_min[i]):.1f}, {np.rad2deg(arm.q_max[i]):.1f}]"
        for i in range(7)
        if not arm.q_min[i] <= q[i] <= arm.q_max[i]
    ]
    if outside:
        raise KeyedError(key, "pose out of the joint limits: " + "; ".join(outside))
    return q


def _check_grasp(
    ball: BallTable, leader: Arm, follower: Arm, q0_l: np.ndarray, q0_f: np.ndarray
) -> float:
    """The initial hand distance p [m], checked: p < 2r, palms facing each other."""
    radius = ball.radius_m
    T_l, T_f = leader.fk(q0_l), follower.fk(q0_f)
    line = T_f[:3, 3] - T_l[:3, 3]
    p = float(np.linalg.norm(line))
    if p >= 2.0 * radius:
        raise KeyedError(
            "ball.radius_m",
            f"the initial hand distance p = {p:.4f} m (from leader.q0_deg, follower.q0_deg) "
            f"must be < 2r = {2 * radius:.4f} m, or the ball is not held",
        )
    if 2.0 * radius - p > ball.damage_compression_m:
        raise KeyedError(
            "ball.damage_compression_m",
            f"the initial compression 2r - p = {2 * radius - p:.4f} m already damages the ball",
        )
    n = line / p
    tilt = ball.max_palm_tilt_deg
    for arm, T, toward in ((leader, T_l, n), (follower, T_f, -n)):
        palm = PALM_NORMAL_SIGN[arm.side] * T[:3, 2]
        angle = float(np.degrees(np.arccos(np.clip(palm @ toward, -1.0, 1.0))))
        if angle > tilt:
            raise KeyedError(
                "ball.max_palm_tilt_deg",
                f"hands not facing each other: the {arm.side} palm is {angle:.1f} deg off the "
                f"line to the other hand (limit {tilt} deg)",
            )
    if ball.loss_criterion == "friction-cone":
        _check_start_grip(ball, n, ball.stiffness_n_per_m * (2.0 * radius - p), T_l, T_f)
    return p


def start_friction_needed(
    ball: BallTable, n: np.ndarray, squeeze: float, palm: np.ndarray
) -> float:
    r"""The least :math:`\mu` that holds the ball at rest on one palm at the start [-].

    The static case of :func:`bimanual.tick.step._grip` (:math:`a = 0`): the palm's force
    :math:`F = \pm N n - \tfrac12 m g` (``squeeze`` :math:`\pm N`), normal :math:`\nu`
    (``palm``), held iff :math:`\mu \ge f_t / f_n`; infinite if :math:`f_n \le 0`.
    """
    force = squeeze * n - 0.5 * ball.mass_kg * np.asarray(GRAVITY_ROOT)
    f_n = float(force @ palm)
    f_t = float(np.linalg.norm(force - f_n * palm))
    return f_t / f_n if f_n > 0.0 else math.inf


def _check_start_grip(
    ball: BallTable, n: np.ndarray, squeeze: float, T_l: np.ndarray, T_f: np.ndarray
) -> None:
    """At rest at the start, each palm's contact force is inside its friction cone."""
    for side, T, signed in (("left", T_l, squeeze), ("right", T_f, -squeeze)):
        need = start_friction_needed(ball, n, signed, PALM_NORMAL_SIGN[side] * T[:3, 2])
        if need > ball.palm_friction_coefficient:
            raise KeyedError(
                "ball.palm_friction_coefficient",
                f"the grasp does not hold the ball at the start: the {side} palm needs "
                f"mu >= {need:.3f} (squeeze {squeeze:.3g} N, weight "
                f"{ball.mass_kg * float(np.linalg.norm(GRAVITY_ROOT)):.3g} N), got "
                f"{ball.palm_friction_coefficient:g}",
            )


_MODELS: dict[Any, type[ScenarioTables]] = {}


def scenario_model() -> type[ScenarioTables]:
    """The model of a scenario file with the registered controllers' ``[controller]`` table.

    Built once per state of the controller registry.
    """
    state = registry_state()
    model = _MODELS.get(state)
    if model is None:
        model = create_model(
            "ScenarioConfig",
            __base__=ScenarioTables,
            __doc__="A scenario file: the whole experiment's configuration.",
            controller=(controller_model(), Field(description="the follower's controller")),
        )
        _MODELS.clear()
        _MODELS[state] = model
    return model


#: The key by which a scenario file names the file it extends (its base).
EXTENDS = "extends"
#: The schema of a file's ``extends`` key (resolved on load, so not a field of the model).
EXTENDS_SCHEMA = {
    "type": "string",
    "minLength": 1,
    "title": "Extends",
    "description": "[-] the scenario file this one extends, by a path relative to it: its "
    "tables are deep-merged under this file's (this file's keys win, arrays are replaced "
    "whole), so this file holds only its differences; the schema's other keys apply to the "
    "resolved file (`bimanual scenario show FILE`)",
}


def scenario_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a scenario file, for editors and checkers.

    The model's schema, plus the ``extends`` key (:data:`EXTENDS_SCHEMA`).
    """
    schema = scenario_model().model_json_schema()
    schema["properties"] = {EXTENDS: EXTENDS_SCHEMA, **schema["properties"]}
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}


__all__ = [
    "EXTENDS",
    "EXTENDS_SCHEMA",
    "PALM_NORMAL_SIGN",
    "BallTable",
    "DeviceTable",
    "FollowerTable",
    "Grasp",
    "LeaderTable",
    "PlantTable",
    "ReferenceMode",
    "RobotTable",
    "SamplingTable",
    "ScenarioTables",
    "TimeTable",
    "scenario_model",
    "scenario_schema",
]
