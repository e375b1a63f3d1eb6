"""Every registered controller with parameters has a tuning space file that validates."""

from __future__ import annotations

from pathlib import Path

import pytest

from bimanual.control import get_controller
from bimanual.control.registry import controller_names
from bimanual.experiments.tuning import load_space
from bimanual.scenario.loading import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[2]
SPACES = ROOT / "configs" / "tuning"
#: Registered controllers that are not tuned offline, and why.
NOT_TUNED = {
    # its gains are an agent's, set through the law's memory while it runs (bimanual.envs);
    # tuned with a zero memory it is pd-ff bit for bit, whose space is configs/tuning/pd-ff.toml
    "external": "an agent drives it",
}


@pytest.fixture(scope="module")
def base() -> Scenario:
    return load_scenario(ROOT / "configs" / "paper.toml")


def _tuned(base: Scenario) -> list[str]:
    """The registered controllers that read parameters and are tuned offline."""
    names = []
    for name in controller_names():
        config = base.with_controller(name).config.controller
        if get_controller(name).parameters(config) and name not in NOT_TUNED:
            names.append(name)
    return names


def test_the_baselines_are_among_the_tuned(base: Scenario) -> None:
    """The test covers what it should: the baselines read parameters, and are tuned."""
    baselines = {"computed-torque", "slotine-li", "sliding-mode", "impedance", "gain-schedule"}
    baselines |= {"grasp-impedance", "fuzzy-grasp"}
    assert baselines | {"pd-ff", "fuzzy-pd-ff"} <= set(_tuned(base))


def test_every_tuned_controller_has_a_space_that_validates(base: Scenario) -> None:
    missing = [n for n in _tuned(base) if not (SPACES / f"{n}.toml").is_file()]
    assert not missing, f"no configs/tuning/<name>.toml for {missing}"
    for name in _tuned(base):
        scenario = base.with_controller(name)
        params = load_space(SPACES / f"{name}.toml", scenario, name)
        reads = {
            f"controller.{k}" for k in get_controller(name).parameters(scenario.config.controller)
        }
        tuned = {p.key for p in params}
        assert tuned <= reads, f"{name}: {sorted(tuned - reads)} are not its parameters"


def test_every_space_file_is_for_a_registered_controller(base: Scenario) -> None:
    for path in sorted(SPACES.glob("*.toml")):
        assert path.stem in controller_names(), f"{path.name}: no controller {path.stem!r}"
        load_space(path, base.with_controller(path.stem), path.stem)


def test_a_scenario_s_own_spaces_validate_on_that_scenario() -> None:
    """``configs/tuning/<scenario>/<controller>.toml``: spaces narrowed for one scenario file."""
    folders = [p for p in sorted(SPACES.iterdir()) if p.is_dir()]
    assert folders, "the realistic follower's spaces are expected here"
    for folder in folders:
        scenario = load_scenario(ROOT / "configs" / f"{folder.name}.toml")
        for path in sorted(folder.glob("*.toml")):
            assert path.stem in controller_names(), f"{path}: no controller {path.stem!r}"
            assert load_space(path, scenario.with_controller(path.stem), path.stem)


def test_the_not_tuned_are_registered() -> None:
    """An entry of NOT_TUNED for a controller that is gone would hide nothing: refuse it."""
    assert set(NOT_TUNED) <= set(controller_names())
