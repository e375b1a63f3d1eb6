"""The MuJoCo backend's own settings: the ``[mujoco]`` tables of an engine file.

A scenario file says what the experiment is (arms, ball, operator, controller); an engine
file (``configs/engine/mujoco.toml``) says how the physics engine models what the analytic model
leaves out: the ball's mass and friction, the palms' shape, the engine's step and the
leader's joint servo. Every value has its unit in its key's name and its reason in the file's
comment and in the field's description; the defaults here are the file's values, so a
missing file or key means "as shipped".
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field

from bimanual.scenario.overrides import CONFIGS
from bimanual.validation import (
    Finite,
    NonNegative,
    Positive,
    StrictModel,
    Text,
    read_toml,
    validate,
)

#: The engine file shipped in the package (``configs/engine/mujoco.toml`` in a checkout).
DEFAULT_ENGINE = CONFIGS / "engine" / "mujoco.toml"

#: MuJoCo's integrators that this backend allows (``mjtIntegrator`` names).
Integrator = Literal["Euler", "RK4", "implicitfast"]


class BallTable(StrictModel):
    """``[mujoco.ball]``: what the 1-D spring-damper of the scenario's ``[ball]`` lacks."""

    owner = "MuJoCo ball"

    mass_kg: Positive = Field(
        0.05, description="ball mass [kg]: the 50 g foam ball of configs/paper.toml's comment"
    )
    friction: Positive = Field(
        0.58,
        description="Coulomb friction coefficient palm-ball [-]: tan(30 deg), the wedge "
        "friction limit behind the analytic model's 30 deg palm-tilt rule",
    )
    impedance: Finite = Field(
        0.01,
        gt=0.0,
        lt=1.0,
        description="MuJoCo's constraint impedance d of the palm contacts, held constant "
        "(solimp dmin = dmax) [-]: small d makes the contact a force spring-damper "
        "(virtual mass d / ((1 - d) A) of the solver ~1e-4 kg)",
    )
    friction_softness: Positive = Field(
        0.001,
        description="friction regulariser R_t over the contact's inverse inertia A [-] "
        "(sets impratio): small is stiff static friction",
    )
    friction_damping_per_s: Positive = Field(
        2000.0,
        description="rate [1/s] at which a slip velocity inside the friction cone is "
        "removed (solreffriction, direct form): half the stability limit 2 / timestep_s",
    )
    torsional_friction_m: NonNegative = Field(
        0.0124,
        description="torsional friction [m] (torque limit over normal force): (2/3) mu a of "
        "a contact patch of radius a = sqrt(2 r p) = 3.2 cm at the initial 7.7 mm squeeze; "
        "0 makes point contacts, about which a ball pinched in a wedge rolls out",
    )
    contact_loss_s: Positive = Field(
        0.05,
        description="the ball counts as dropped after touching fewer than two palms for "
        "this long [s]: a bounce shorter than that is not a drop",
    )


class PalmTable(StrictModel):
    """``[mujoco.palm]``: the palm as a flat plate whose face holds the hand's DH origin."""

    owner = "MuJoCo palm"

    half_size_m: tuple[Positive, Positive, Positive] = Field(
        (0.03, 0.025, 0.004),
        description="half-extents [m] of the palm plate along the hand frame's x (fingers), "
        "y and z (thickness, along the palm normal)",
    )


class LeaderTable(StrictModel):
    """``[mujoco.leader]``: the leader's joint servo (the analytic model moves it exactly)."""

    owner = "MuJoCo leader"

    servo_hz: Positive = Field(
        10.0,
        description="bandwidth [Hz] of the leader's PD + feed-forward servo on its IK "
        "joints, critically damped on the arm's inertia matrix M(q0) (Kp = w^2 M, Kd = 2 w M)",
    )


class MujocoTable(StrictModel):
    """``[mujoco]``: the model and the engine's step."""

    owner = "MuJoCo backend"

    urdf_robot: Text = Field(
        "iCubLisboa01",
        description="icub-models robot whose URDF is loaded: a v1 model generated from the "
        "DH tables (the one the FK tests use)",
    )
    timestep_s: Positive = Field(
        0.0005,
        description="MuJoCo's step [s]; a whole number of them makes one control tick "
        "(converged: scripts/mujoco_engine_study.py)",
    )
    integrator: Integrator = Field("Euler", description="MuJoCo's integrator")
    joint_damping_nm_s_per_rad: NonNegative = Field(
        0.0,
        description="viscous damping of every arm joint [N m s/rad]; the URDF's 1.0 is a "
        "Gazebo default, larger than the wrist's whole Kd0",
    )
    massless_link_mass_kg: Positive = Field(
        1e-6, description="mass given to a moving link the URDF leaves massless [kg]"
    )
    massless_link_inertia_kg_m2: Positive = Field(
        1e-10, description="principal inertia given to such a link [kg m^2]"
    )
    ball: BallTable = Field(BallTable.model_validate({}), description="the ball")
    palm: PalmTable = Field(PalmTable.model_validate({}), description="the palm plates")
    leader: LeaderTable = Field(
        LeaderTable.model_validate({}), description="the leader's joint servo"
    )


class EngineFile(StrictModel):
    """An engine file: one ``[mujoco]`` table."""

    mujoco: MujocoTable = Field(
        MujocoTable.model_validate({}), description="the MuJoCo backend's settings"
    )


def engine_from_mapping(raw: Any, where: str = "engine") -> MujocoTable:
    """The ``[mujoco]`` table of a parsed engine file, validated (one-line InputError)."""
    config: EngineFile = validate(EngineFile, raw, where)
    return config.mujoco


def load_engine_config(path: str | Path | None = None) -> MujocoTable:
    """Read an engine file (:data:`DEFAULT_ENGINE` if None; defaults if that is absent)."""
    if path is None:
        if not DEFAULT_ENGINE.is_file():
            return engine_from_mapping({}, "defaults")
        path = DEFAULT_ENGINE
    return engine_from_mapping(read_toml(path, "engine"), Path(path).name)
