"""Scenario files: the whole experiment's configuration in one validated TOML file.

Every physical and tuning value of a run lives in its scenario file, with its unit in the key
name and the reason for its value in a comment (``configs/paper.toml`` is the paper's
experiment). :func:`load_scenario` reads and checks a file; :meth:`Scenario.with_overrides`
makes variants (another controller, another ball) that are checked again the same way.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bimanual.control import ControllerConfig, controller_names, get_controller
from bimanual.control.registry import known_tables
from bimanual.errors import InputError
from bimanual.operator import DeviceMap, DeviceSampler, Source
from bimanual.operator import from_mapping as operator_from_mapping
from bimanual.robot import VERSIONS, Arm, icub_arm
from bimanual.sim.config import Table
from bimanual.task import Ball

#: Leader IK forms (see :mod:`bimanual.ik`).
IK_MODES = ("paper", "clik")

#: Follower servo forms (see :mod:`bimanual.sim.plant`).
SERVO_MODES = ("digital", "implicit")

#: Sign of the hand frame's z axis that points out of the palm. The last DH link shifts the
#: hand origin by d = -16 mm (left) / +16 mm (right) along z, from the wrist axis to the palm
#: (SPEC section 2), so the palm's outward normal is -z on the left hand and +z on the right.
PALM_NORMAL_SIGN = {"left": -1.0, "right": 1.0}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``raw`` is the TOML content it was read from."""

    raw: Mapping[str, Any]
    source: str
    name: str
    seed: int
    control_rate_hz: float
    plant_substeps: int
    duration_s: float
    leader: Arm
    follower: Arm
    q0_leader: np.ndarray
    q0_follower: np.ndarray
    ik_mode: str
    clik: Mapping[str, Any]
    torque_limit: np.ndarray
    servo: str
    plant_mass_scale: float
    plant_payload_kg: float
    pinv_damping_max: float
    pinv_sigma_threshold_m: float
    accel_filter_hz: float
    max_joint_speed: float
    ball: Ball
    max_palm_tilt_deg: float
    distance0: float
    device: DeviceMap
    device_anchored: bool
    force_feedback_gain: float
    sampler: DeviceSampler
    operator: Source
    controller: ControllerConfig

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate_hz

    @property
    def n_ticks(self) -> int:
        """Control ticks in the run."""
        return round(self.duration_s * self.control_rate_hz)

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A copy with dotted keys replaced (``{"ball.stiffness_n_per_m": 800.0}``), re-checked."""
        raw = copy.deepcopy(dict(self.raw))
        for dotted, value in overrides.items():
            node = raw
            *path, last = dotted.split(".")
            for part in path:
                node = node.setdefault(part, {})
                if not isinstance(node, dict):
                    raise InputError(f"{self.source}: {dotted}: {part} is a value, not a table")
            node[last] = value
        return scenario_from_mapping(raw, self.source)

    def with_controller(self, name: str) -> Scenario:
        """The same scenario run by another registered controller."""
        return self.with_overrides({"controller.name": name})


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; InputError names the file and the key at fault."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise InputError(f"{p}: no such scenario file") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{p.name}: not valid TOML: {exc}") from None
    return scenario_from_mapping(raw, p.name)


def scenario_from_mapping(raw: Mapping[str, Any], where: str = "scenario") -> Scenario:
    """Validate a scenario given as a mapping (the parsed TOML)."""
    top = Table(raw, where)
    name = top.string("name")
    seed = top.integer("seed", ge=0)
    top.string("description", "")

    time = top.table("time")
    rate = time.number("control_rate_hz", gt=0.0)
    substeps = time.integer("plant_substeps", ge=1)
    duration = time.number("duration_s", gt=0.0)
    time.finish()

    robot = top.table("robot")
    version = robot.choice("version", VERSIONS)
    robot.finish()
    leader_arm, follower_arm = icub_arm("left", version), icub_arm("right", version)

    leader = top.table("leader")
    q0_l = _pose(leader, "q0_deg", leader_arm)
    ik_mode = leader.choice("ik", IK_MODES)
    clik = leader.mapping("clik", required=False)
    leader.finish()

    follower = top.table("follower")
    q0_f = _pose(follower, "q0_deg", follower_arm)
    tau_lim = follower.vector("torque_limit_nm", 7)
    if np.any(tau_lim <= 0.0):
        raise follower.error("torque_limit_nm", f"every limit must be > 0, got {tau_lim.tolist()}")
    servo = follower.choice("servo", SERVO_MODES)
    damping = follower.number("reference_damping_max", ge=0.0)
    sigma = follower.number("reference_sigma_threshold_m", gt=0.0)
    accel_hz = follower.number("accel_filter_hz", ge=0.0)
    max_speed = follower.number("max_joint_speed_rad_s", gt=0.0)
    plant = follower.table("plant")
    mass_scale = plant.number("mass_scale", gt=0.0)
    payload = plant.number("payload_kg", ge=0.0)
    plant.finish()
    follower.finish()

    ball, tilt, distance0 = _ball(top.table("ball"), leader_arm, follower_arm, q0_l, q0_f)

    device_tab = top.table("device")
    sampler = _sampler(device_tab.table("sampling"), rate, seed)
    feedback = device_tab.number("force_feedback_gain", ge=0.0)
    device = _device_map(device_tab, leader_arm, q0_l)
    device_tab.finish()

    operator = _component(top, "operator", operator_from_mapping)
    controller = _controller(top.table("controller"))
    top.finish()

    return Scenario(
        raw=copy.deepcopy(dict(raw)),
        source=where,
        name=name,
        seed=seed,
        control_rate_hz=rate,
        plant_substeps=substeps,
        duration_s=duration,
        leader=leader_arm,
        follower=follower_arm,
        q0_leader=q0_l,
        q0_follower=q0_f,
        ik_mode=ik_mode,
        clik=clik,
        torque_limit=tau_lim,
        servo=servo,
        plant_mass_scale=mass_scale,
        plant_payload_kg=payload,
        pinv_damping_max=damping,
        pinv_sigma_threshold_m=sigma,
        accel_filter_hz=accel_hz,
        max_joint_speed=max_speed,
        ball=ball,
        max_palm_tilt_deg=tilt,
        distance0=distance0,
        device=device,
        device_anchored=device_tab.raw("translation_m") == "leader-start",
        force_feedback_gain=feedback,
        sampler=sampler,
        operator=operator,
        controller=controller,
    )


def _pose(table: Table, key: str, arm: Arm) -> np.ndarray:
    """A joint configuration given in degrees, inside the arm's joint limits."""
    q = np.deg2rad(table.vector(key, 7))
    outside = [
        f"{arm.joint_names[i]} = {np.rad2deg(q[i]):.2f} deg not in "
        f"[{np.rad2deg(arm.q_min[i]):.1f}, {np.rad2deg(arm.q_max[i]):.1f}]"
        for i in range(7)
        if not arm.q_min[i] <= q[i] <= arm.q_max[i]
    ]
    if outside:
        raise table.error(key, "pose out of the joint limits: " + "; ".join(outside))
    return q


def _ball(
    table: Table, leader: Arm, follower: Arm, q0_l: np.ndarray, q0_f: np.ndarray
) -> tuple[Ball, float, float]:
    """The ball, checked against the initial grasp: p < 2r, palms facing each other."""
    radius = table.number("radius_m", gt=0.0)
    ball = Ball(
        radius=radius,
        stiffness=table.number("stiffness_n_per_m", gt=0.0),
        damping=table.number("damping_n_s_per_m", ge=0.0),
        damage_compression=table.number("damage_compression_m", gt=0.0, lt=2.0 * radius),
    )
    tilt = table.number("max_palm_tilt_deg", gt=0.0, lt=90.0)
    table.finish()
    T_l, T_f = leader.fk(q0_l), follower.fk(q0_f)
    line = T_f[:3, 3] - T_l[:3, 3]
    p = float(np.linalg.norm(line))
    if p >= 2.0 * radius:
        raise table.error(
            "radius_m",
            f"the initial hand distance p = {p:.4f} m (from leader.q0_deg, follower.q0_deg) "
            f"must be < 2r = {2 * radius:.4f} m, or the ball is not held",
        )
    if 2.0 * radius - p > ball.damage_compression:
        raise table.error(
            "damage_compression_m",
            f"the initial compression 2r - p = {2 * radius - p:.4f} m already damages the ball",
        )
    n = line / p
    for arm, T, toward in ((leader, T_l, n), (follower, T_f, -n)):
        palm = PALM_NORMAL_SIGN[arm.side] * T[:3, 2]
        angle = float(np.degrees(np.arccos(np.clip(palm @ toward, -1.0, 1.0))))
        if angle > tilt:
            raise table.error(
                "max_palm_tilt_deg",
                f"hands not facing each other: the {arm.side} palm is {angle:.1f} deg off the "
                f"line to the other hand (limit {tilt} deg)",
            )
    return ball, tilt, p


def _sampler(table: Table, rate_hz: float, seed: int) -> DeviceSampler:
    """The device's sampling realism (noise, quantisation) at the control rate."""
    sampler = DeviceSampler(
        rate_hz=rate_hz,
        noise_std_m=table.number("noise_std_m", ge=0.0),
        quantum_m=table.number("quantum_m", ge=0.0),
        seed=seed,
    )
    table.finish()
    return sampler


def _device_map(table: Table, leader: Arm, q0_l: np.ndarray) -> DeviceMap:
    """The device map; ``translation_m = "leader-start"`` puts the device origin on the hand."""
    entries = {k: v for k, v in table.data.items() if k not in table.used}
    translation = entries.pop("translation_m", None)
    table.used.update(entries.keys() | {"translation_m"})
    if translation == "leader-start":
        translation = leader.fk(q0_l)[:3, 3]
    elif translation is None:
        raise table.error("translation_m", 'missing (a 3-list in metres, or "leader-start")')
    entries["translation"] = translation
    try:
        return DeviceMap.from_mapping(entries)
    except InputError as exc:
        raise InputError(f"{table.where}: device: {exc}") from None


def _component(top: Table, key: str, build: Callable[[dict[str, Any]], Any]) -> Any:
    """A sub-table that a component validates itself; its errors get the file's name."""
    table = top.mapping(key)
    try:
        return build(table)
    except InputError as exc:
        raise InputError(f"{top.where}: {key}: {exc}") from None


def _controller(table: Table) -> ControllerConfig:
    """The ``[controller]`` table: which controller, its base gains, controller sub-tables."""
    name = table.choice("name", controller_names())
    config = ControllerConfig(
        name=name,
        kp0=table.vector("kp0_nm_per_rad", 7, ge=0.0),
        kd0=table.vector("kd0_nm_s_per_rad", 7, ge=0.0),
        extra={k: table.mapping(k) for k in sorted(known_tables()) if table.has(k)},
    )
    table.finish()
    try:
        get_controller(name).build_params(config)  # each controller checks what it reads
    except InputError as exc:
        raise InputError(f"{table.where}: controller: {exc}") from None
    return config
