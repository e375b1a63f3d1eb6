"""The realistic plant's model errors (``[follower.plant]``) in the MuJoCo world.

``configs/icub-realistic.toml`` scales the follower's links' masses and moves two centres of
mass. The engine's follower must be the analytic plant's perturbed arm: each link body's mass
is its nominal mass times the file's scale (read from the TOML here, not through the code
under test), its centre of mass moved by the file's offset rotated from DH frame i into the
root frame, and its gravity torque at the initial pose (``qfrc_bias`` at rest) equals the
analytic perturbed :math:`G(q_0)`. The URDF's right-arm inertials are iDyn's to rounding
(tests/mujoco/test_mujoco_dynamics.py: 2e-5 relative), so the two plants' gravity torques
agree to :data:`G_TOL` of the largest, while the model errors change them by ~100x that.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from bimanual.backends.mujoco import MujocoTable
from bimanual.backends.mujoco.arm_urdf import ARM_JOINTS
from bimanual.backends.mujoco.world import World, build_world, check_plant_keys
from bimanual.errors import InputError
from bimanual.robot.dynamics import gravity, prepare
from bimanual.robot.kinematics import link_trig
from bimanual.robot.model import ArmModel, arm_data
from bimanual.scenario.loading import Scenario, load_scenario
from bimanual.sim.run import true_follower

ROOT = Path(__file__).resolve().parents[2]
REALISTIC = ROOT / "configs" / "icub-realistic.toml"
#: |G_engine - G_analytic| over max |G_analytic| at q0 [-]: the URDF's rounding of iDyn
#: (the dynamics test's RIGHT_TOL).
G_TOL = 1e-4
#: What the model errors must change G(q0) by, over the same scale [-]: 100x the tolerance.
MIN_EFFECT = 100 * G_TOL
NOMINAL = {
    "follower.plant.link_mass_scale": [1.0] * 7,
    "follower.plant.com_offset_m": [[0.0] * 3] * 7,
}


def _plant_table() -> dict[str, object]:
    return dict(tomllib.loads(REALISTIC.read_text())["follower"]["plant"])


@pytest.fixture(scope="module")
def realistic() -> Scenario:
    return load_scenario(REALISTIC)


@pytest.fixture(scope="module")
def worlds(realistic: Scenario, engine: MujocoTable) -> tuple[World, World]:
    """(nominal, perturbed) worlds at the initial pose."""
    return build_world(realistic.with_overrides(NOMINAL), engine), build_world(realistic, engine)


def _links(world: World) -> list[int]:
    return [int(world.model.jnt_bodyid[world.model.joint(n).id]) for n in ARM_JOINTS["right"]]


def test_link_masses_and_centres_are_the_files_perturbation(
    worlds: tuple[World, World], realistic: Scenario
) -> None:
    nominal, perturbed = worlds
    table = _plant_table()
    scale = float(table["mass_scale"]) * np.array(table["link_mass_scale"])
    offset = np.array(table["com_offset_m"])
    links = _links(nominal)
    assert links == _links(perturbed)
    np.testing.assert_allclose(
        perturbed.model.body_mass[links], scale * nominal.model.body_mass[links], rtol=1e-12
    )
    np.testing.assert_allclose(
        perturbed.model.body_inertia[links],
        scale[:, None] * nominal.model.body_inertia[links],
        rtol=1e-9,
    )
    # the centres in the root frame, at q0: moved by R_i delta_i (R_i: the analytic DH frame)
    data = arm_data()
    prepare(realistic.follower.model, data, realistic.q0_follower)
    shift = np.array([perturbed.to_root(perturbed.data.xipos[b]) for b in links]) - np.array(
        [nominal.to_root(nominal.data.xipos[b]) for b in links]
    )
    expected = np.einsum("ijk,ik->ij", data.rot[1:], offset)
    np.testing.assert_allclose(shift, expected, atol=1e-12)
    assert np.count_nonzero(np.linalg.norm(expected, axis=1) > 1e-3) == 2  # two links moved


def test_gravity_at_rest_is_the_analytic_perturbed_plants(
    worlds: tuple[World, World], realistic: Scenario
) -> None:
    def engine_g(world: World) -> np.ndarray:
        mj, model, data = world.mj, world.model, world.data
        data.qvel[:] = 0.0
        mj.mj_forward(model, data)
        return np.array(data.qfrc_bias[world.dof["right"]])

    def analytic_g(model: ArmModel) -> np.ndarray:
        data = arm_data()  # as bimanual.robot.Arm.gravity (the same compiled kernels)
        link_trig(model, data, realistic.q0_follower)
        out = np.empty(7)
        gravity(model, data, out)
        return out

    g_ours = analytic_g(true_follower(realistic))
    g_nominal = analytic_g(realistic.follower.model)
    scale = float(np.max(np.abs(g_ours)))
    assert np.max(np.abs(engine_g(worlds[1]) - g_ours)) <= G_TOL * scale
    assert np.max(np.abs(g_ours - g_nominal)) >= MIN_EFFECT * scale  # the errors matter
    assert np.max(np.abs(engine_g(worlds[0]) - g_nominal)) <= G_TOL * scale


def test_a_plant_key_without_an_engine_meaning_is_refused(realistic: Scenario) -> None:
    plant = realistic.config.follower.plant
    check_plant_keys(plant)  # every key the table has today is modelled
    handled = frozenset({"mass_scale", "payload_kg", "link_mass_scale"})
    with pytest.raises(InputError, match=r"^follower\.plant\.com_offset_m: "):
        check_plant_keys(plant, handled)
