"""Units in every key name (issue 30): the rule on the shipped files, and former names refused.

A numeric key ends in a unit suffix of :data:`bimanual.validation.UNIT_SUFFIXES` or is on
:data:`DIMENSIONLESS`, each with the reason it has no unit; a key's former name (its unit
only in a comment, or an ambiguous ``_rad_s``) is refused in every entry point by one line
that names the new key: a file, ``--set``, ``Scenario.with_overrides``, an ``--operator``
spec, a sweep's or a tuning space's parameter, the environment's keyword arguments.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any, get_args

import pytest
from pydantic import BaseModel

from bimanual.backends.mujoco.settings import EngineFile, load_engine_config
from bimanual.cli import main
from bimanual.errors import InputError
from bimanual.operator import parse_operator_spec
from bimanual.scenario.loading import Scenario, load_scenario
from bimanual.scenario.tables import scenario_model
from bimanual.validation import UNIT_SUFFIXES, StrictModel, without_unit

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"
SCENARIOS = sorted((ROOT / "configs").glob("*.toml"))
WHY = "(the unit is in the name)"

#: Numeric keys without a unit suffix (by their last part): why each has no unit.
DIMENSIONLESS = {
    "seed": "a random generator's seed",
    "plant_substeps": "a count: plant steps per control period",
    "substeps": "a count: RK4 substeps per control step",
    "tremor_components": "a count: sinusoids per axis",
    "joint_encoder_ticks_per_rev": "a count: encoder ticks per turn",
    "motor_encoder_ticks_per_rev": "a count: encoder ticks per turn",
    "mass_scale": "a ratio: real over modelled masses and inertias",
    "link_mass_scale": "a ratio: real over modelled masses and inertias, per link",
    "gear_ratio": "a ratio: motor turns per gearbox-output turn",
    "motor_to_joint": "a ratio: joint radians per gearbox-output radian (coupling matrix)",
    "compensation_viscous_scale": "a ratio: compensated over true viscous friction",
    "compensation_coulomb_scale": "a ratio: compensated over true Coulomb friction",
    "feedforward_gain": "a ratio: N m passed to the motors per N m of reference",
    "palm_friction_coefficient": "Coulomb's mu: tangential over normal force",
    "friction": "Coulomb's mu (the engine file's palm-ball contact)",
    "impedance": "MuJoCo's constraint impedance d, in (0, 1)",
    "friction_softness": "a ratio: MuJoCo's regulariser R_t over the contact's inverse inertia",
    "scale": "a ratio: root-frame metres per device metre",
    "rotation": "a rotation matrix's entries",
    "force_feedback_gain": "a ratio: device newtons per newton on the hand",
    "damping_ratio": "zeta of the error dynamics",
    "force_gain": "k_f: newtons of push per newton of force error",
    "loss_probability": "a probability: a channel's packets lost, in [0, 1]",
    "stiffness_scale_min": "a ratio: fuzzy-grasp's least stiffness over grasp-impedance's",
    "stiffness_scale_max": "a ratio: fuzzy-grasp's largest stiffness over grasp-impedance's",
    "damping_scale_min": "a ratio: fuzzy-grasp's least damping over grasp-impedance's",
    "damping_scale_max": "a ratio: fuzzy-grasp's largest damping over grasp-impedance's",
}
#: EnvConfig's numeric fields without a unit suffix: the reward's weights and ratios.
ENV_DIMENSIONLESS = {
    "gain_range": "a ratio: the gains' span K_0 / g .. K_0 g",
    "residual_fraction": "a ratio: residual torque over the joint's limit",
    "distance_weight": "a reward weight on errors already divided by their units",
    "force_weight": "a reward weight, likewise",
    "effort_weight": "a reward weight, likewise",
    "max_step_cost": "a cost, in the reward's own (dimensionless) units",
}


def _numeric(value: Any) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, int | float):
        return True
    return isinstance(value, tuple | list) and bool(value) and all(_numeric(v) for v in value)


def _numeric_keys(model: BaseModel, prefix: str = "") -> Iterator[str]:
    """The dotted key of every numeric value of a validated table, its sub-tables included."""
    for name in type(model).model_fields:
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            yield from _numeric_keys(value, f"{prefix}{name}.")
        elif _numeric(value):
            yield f"{prefix}{name}"


def _has_unit(key: str) -> bool:
    """``key`` ends in one unit suffix, alone: ``_rad_per_s``; not ``_rad_s`` (read rad x s)."""
    stem = without_unit(key)
    return stem != key and not stem.endswith(UNIT_SUFFIXES)


def _without_a_unit(keys: Iterator[str], allowed: dict[str, str]) -> list[str]:
    """The keys whose last part has no unit suffix and is not on ``allowed``."""
    leaf = {k: k.rsplit(".", 1)[-1] for k in keys}
    return sorted(k for k, name in leaf.items() if not _has_unit(name) and name not in allowed)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.name for p in SCENARIOS])
def test_every_numeric_key_of_a_shipped_scenario_has_a_unit_or_is_dimensionless(
    path: Path,
) -> None:
    scenario = load_scenario(path)
    keys = list(_numeric_keys(scenario.config))
    assert len(keys) > 40  # the walk reaches the file's values
    assert _without_a_unit(iter(keys), DIMENSIONLESS) == []


def test_every_numeric_key_of_the_engine_file_has_a_unit_or_is_dimensionless() -> None:
    engine = EngineFile(mujoco=load_engine_config(ROOT / "configs" / "engine" / "mujoco.toml"))
    keys = list(_numeric_keys(engine))
    assert "mujoco.ball.friction_damping_per_s" in keys
    assert _without_a_unit(iter(keys), DIMENSIONLESS) == []


def test_every_numeric_field_of_the_env_config_has_a_unit_or_is_dimensionless() -> None:
    envs = pytest.importorskip("bimanual.envs.config")
    config = envs.EnvConfig()
    keys = [f.name for f in dataclasses.fields(config) if _numeric(getattr(config, f.name))]
    assert "hand_speed_scale_m_per_s" in keys
    assert _without_a_unit(iter(keys), ENV_DIMENSIONLESS) == []


def test_the_rule_catches_a_key_without_its_unit() -> None:
    """The check fails on a unit kept in a comment (the former operator.amplitude)."""
    keys = ["operator.amplitude", "operator.amplitude_m", "ball.palm_friction_coefficient"]
    assert _without_a_unit(iter(keys), DIMENSIONLESS) == ["operator.amplitude"]
    assert _without_a_unit(iter(["follower.max_joint_speed_rad_s"]), {}) == [
        "follower.max_joint_speed_rad_s"
    ]  # rad/s is _rad_per_s: _rad_s would read rad x s
    assert _without_a_unit(iter(["leader.clik.qd_max_deg_per_s", "x.inertia_kg_m2"]), {}) == []


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in get_args(annotation) for m in _models_in(arg)]


def _renamed(model: type[BaseModel], prefix: str = "") -> Iterator[tuple[str, str, Any]]:
    """Every former key of a file's model: (dotted old, dotted new, the union member's tag)."""
    for old, new in getattr(model, "renamed", {}).items():
        kind = model.model_fields.get("kind")
        yield prefix + old, prefix + new, None if kind is None else get_args(kind.annotation)[0]
    for name, info in model.model_fields.items():
        for member in _models_in(info.annotation):
            yield from _renamed(member, f"{prefix}{name}.")


RENAMED = sorted(set(_renamed(scenario_model())))


def test_the_renamed_keys_cover_the_issue_s_and_name_real_fields() -> None:
    olds = {old for old, _new, _kind in RENAMED}
    assert {
        "operator.amplitude",
        "operator.period",
        "operator.duration",
        "controller.fuzzy.e_scale",
        "controller.gain_schedule.dkd_max",
        "controller.sliding_mode.boundary_layer_rad_s",
        "controller.slotine_li.adaptation_gain",
        "leader.clik.null_gain_rad_s",
        "follower.reference_clik.qd_max_deg_s",
    } <= olds
    seen: set[type[BaseModel]] = set()
    stack: list[type[BaseModel]] = [scenario_model(), EngineFile]
    while stack:
        model = stack.pop()
        if model in seen:
            continue
        seen.add(model)
        if issubclass(model, StrictModel):
            for old, new in model.renamed.items():
                assert new in model.model_fields and old not in model.model_fields, (model, old)
        stack += [m for info in model.model_fields.values() for m in _models_in(info.annotation)]


@pytest.mark.parametrize(("old", "new", "kind"), RENAMED, ids=[r[0] for r in RENAMED])
def test_a_former_key_in_the_overrides_names_the_new_one(
    paper: Scenario, old: str, new: str, kind: Any
) -> None:
    overrides: dict[str, Any] = {old: 1.0}
    if kind is not None:
        overrides["operator.kind"] = kind
    with pytest.raises(InputError) as info:
        paper.with_overrides(overrides)
    assert str(info.value) == f"paper.toml: {old} was renamed {new} {WHY}"


def _one_line_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_a_former_key_in_a_file_is_one_line_naming_the_new_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "old.toml"
    path.write_text(f'extends = "{PAPER}"\n[operator]\namplitude = 0.03\n')
    err = _one_line_exit_2(["scenario", "show", str(path)], capsys)
    assert f"old.toml: operator.amplitude was renamed operator.amplitude_m {WHY}" in err


def test_a_former_key_in_set_is_one_line_naming_the_new_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["simulate", "--scenario", str(PAPER), "--set", "controller.fuzzy.e_scale=[0.1]"]
    err = _one_line_exit_2([*argv, "--out", str(tmp_path / "run")], capsys)
    assert f"controller.fuzzy.e_scale was renamed controller.fuzzy.e_scale_rad {WHY}" in err
    assert not (tmp_path / "run").exists()


def test_a_former_key_in_an_operator_spec_names_the_new_one() -> None:
    with pytest.raises(InputError) as info:
        parse_operator_spec("back-and-forth:amplitude=0.04")
    assert str(info.value).endswith(f"amplitude was renamed amplitude_m {WHY}")


def test_a_former_key_as_a_sweep_parameter_is_one_line_naming_the_new_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = tmp_path / "old.toml"
    sweep.write_text(
        f'name = "old"\nscenario = "{PAPER}"\nseed = 1\nmode = "grid"\noperators = ["paper"]\n'
        '[[param]]\nkey = "controller.gain_schedule.dkp_max"\nvalues = [1.0]\n'
    )
    err = _one_line_exit_2(["sweep", str(sweep), "--out", str(tmp_path / "out")], capsys)
    assert (
        "old.toml: param: controller.gain_schedule.dkp_max was renamed "
        f"controller.gain_schedule.dkp_max_nm_per_rad {WHY}"
    ) in err


def test_a_former_key_scaled_in_a_tuning_space_is_one_line_naming_the_new_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A scaled parameter reads the base's value first: the former name is named, not absent."""
    space = tmp_path / "space.toml"
    space.write_text(
        'controller = "sliding-mode"\n[[param]]\n'
        'key = "controller.sliding_mode.boundary_layer_rad_s"\nscale = true\nlow = 0.5\n'
        "high = 2.0\n"
    )
    argv = ["tune", "--controller", "sliding-mode", "--space", str(space), "--trials", "1"]
    err = _one_line_exit_2([*argv, "--out", str(tmp_path / "out")], capsys)
    assert (
        "space.toml: param: controller.sliding_mode.boundary_layer_rad_s was renamed "
        f"controller.sliding_mode.boundary_layer_rad_per_s {WHY}"
    ) in err


def test_a_former_env_config_field_names_the_new_one() -> None:
    carry_ball = pytest.importorskip("bimanual.envs.carry_ball")
    with pytest.raises(InputError) as info:
        carry_ball.config_of(None, {"hand_speed_scale_m_s": 0.1})
    assert str(info.value) == (
        f"EnvConfig: hand_speed_scale_m_s was renamed hand_speed_scale_m_per_s {WHY}"
    )
