"""The realistic follower on MuJoCo: the drives in the engine, each effect as on the analytic plant.

Each of ``configs/icub-realistic.toml``'s effects, switched on alone by its own ``enabled``
key, changes a stated quantity of the first 0.3 s of the MuJoCo run with the sign it has on
the analytic plant (tolerance: a relative change of at least 5 % on each, so the sign is not
rounding). The quantity is the one the effect acts on: the follower's joint error for the
drives, the friction and the torque loop, the tick-to-tick change of its torque for the
sensors' quantisation and the 200 Hz controller. The contact hardly matters there: the ball
is squeezed at rest while the operator's smooth start is still ramping up.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.backends.mujoco.python_loop import simulate_engine_python
from bimanual.backends.mujoco.world import build_world
from bimanual.scenario.loading import Scenario, scenario_from_mapping
from bimanual.sim.run import simulate

ROOT = Path(__file__).resolve().parents[2]
DURATION_S = 0.3
EFFECTS = ("motors", "friction", "torque_loop", "sensing", "timing")
#: The smallest relative change that counts as one [-].
MIN_CHANGE = 0.05


def _toml(name: str) -> dict[str, Any]:
    return tomllib.loads((ROOT / "configs" / name).read_text())


@pytest.fixture(scope="module")
def realistic_raw() -> dict[str, Any]:
    """configs/icub-realistic.toml, 0.3 s."""
    raw = _toml("icub-realistic.toml")
    raw["time"]["duration_s"] = raw["operator"]["duration_s"] = DURATION_S
    return raw


def _realistic(raw: dict[str, Any], on: tuple[str, ...]) -> Scenario:
    """The realistic file with only the effects ``on`` enabled."""
    raw = copy.deepcopy(raw)
    for effect in EFFECTS:
        raw["follower"][effect]["enabled"] = effect in on
    return scenario_from_mapping(raw, "realistic")


def _paper(raw: dict[str, Any], motors: bool) -> Scenario:
    """configs/paper.toml (its gains), 0.3 s, with the realistic file's drives if ``motors``."""
    paper = _toml("paper.toml")
    paper["time"]["duration_s"] = paper["operator"]["duration_s"] = DURATION_S
    paper["follower"]["motors"] = {**raw["follower"]["motors"], "enabled": motors}
    return scenario_from_mapping(paper, "paper")


def _joint_error(res: Any) -> float:
    """RMS over the run of the follower's joint error q_d - q_f [rad]."""
    return float(np.sqrt(np.mean(res["e"] ** 2)))


def _torque_rate(res: Any) -> float:
    """RMS of the follower's torque change from tick to tick [N m] (row 0 has no torque)."""
    return float(np.sqrt(np.mean(np.diff(res["tau"][1:], axis=0) ** 2)))


def _cases(raw: dict[str, Any], effect: str) -> tuple[Scenario, Scenario]:
    """(without, with) the effect. The drives on the paper's gains (the realistic file's are
    shaped on the rotors' inertia and ring without it); the others on the realistic file
    with its drives on."""
    if effect == "motors":
        return _paper(raw, False), _paper(raw, True)
    return _realistic(raw, ("motors",)), _realistic(raw, ("motors", effect))


#: effect -> (quantity, the sign of its change on the analytic plant)
QUANTITY: dict[str, tuple[Callable[[Any], float], float]] = {
    "motors": (_joint_error, 1.0),  # the rotors slow the servo
    "friction": (_joint_error, -1.0),  # Coulomb friction holds the arm against its sag
    "torque_loop": (_joint_error, -1.0),  # the loop's integral removes the torque's error
    "sensing": (_torque_rate, 1.0),  # quantised encoders and a differenced velocity
    "timing": (_torque_rate, 1.0),  # the torque held over the 5 ms period, then a step
}


@pytest.mark.parametrize("effect", EFFECTS)
def test_each_realistic_effect_changes_the_mujoco_run_as_the_analytic_one(
    realistic_raw: dict[str, Any], engine: MujocoTable, effect: str
) -> None:
    without, with_ = _cases(realistic_raw, effect)
    quantity, sign = QUANTITY[effect]
    changes = {}
    for name, run in (("analytic", simulate), ("mujoco", lambda s: simulate_engine(s, engine))):
        a, b = run(without), run(with_)
        assert a.outcome == b.outcome == "completed", (name, a.outcome, b.outcome)
        changes[name] = quantity(b) / quantity(a) - 1.0
    for change in changes.values():
        assert sign * change >= MIN_CHANGE, (effect, changes)


def test_the_rotors_add_the_reflected_inertia_to_the_engines_mass_matrix(
    realistic_raw: dict[str, Any], engine: MujocoTable
) -> None:
    """MuJoCo's joint-space inertia of the follower with the drives less without them is
    T^T diag(N^2 J_m) T, off-diagonal coupling included: here from the file's numbers, and
    its diagonal as the file's comment gives it (0.53, 0.45, 0.22, 0.052, 0.001, 0.0025,
    0.0051 kg m^2)."""
    motors = realistic_raw["follower"]["motors"]
    T = np.linalg.inv(np.array(motors["motor_to_joint"]))
    rotors = np.array(motors["gear_ratio"]) ** 2 * np.array(motors["rotor_inertia_kg_m2"])
    expected = T.T @ np.diag(rotors) @ T

    def follower_inertia(on: tuple[str, ...]) -> np.ndarray:
        world = build_world(_realistic(realistic_raw, on), engine)
        full = np.zeros((world.model.nv, world.model.nv))
        world.mj.mj_fullM(world.model, world.data, full)
        dof = world.dof["right"]
        return full[np.ix_(dof, dof)]

    added = follower_inertia(("motors",)) - follower_inertia(())
    assert np.allclose(added, expected, rtol=0.0, atol=1e-12)
    assert np.allclose(np.diag(added), [0.53, 0.45, 0.22, 0.052, 0.001, 0.0025, 0.0051], rtol=0.03)
    assert added[0, 1] < -0.4  # the shoulder's coupling, off the diagonal (-0.45)


def test_the_compiled_loop_runs_the_realistic_follower_as_the_python_loop_does(
    realistic_raw: dict[str, Any], engine: MujocoTable
) -> None:
    """Every effect on (drives, friction, torque loop, sensors, 200 Hz on old state), 0.15 s
    (30 controller updates, 15 F/T samples): the two loops record the same numbers, to the
    bit."""
    raw = copy.deepcopy(realistic_raw)
    raw["time"]["duration_s"] = raw["operator"]["duration_s"] = 0.15
    scenario = _realistic(raw, EFFECTS)
    compiled = simulate_engine(scenario, engine)
    python = simulate_engine_python(scenario, engine)
    assert compiled.outcome == python.outcome == "completed"
    assert np.array_equal(compiled.data, python.data, equal_nan=True)
    assert np.array_equal(compiled.extra, python.extra, equal_nan=True)
    assert np.ptp(compiled["tau_cmd"], axis=0).max() > 0.1  # the run is not trivial
