"""Shared fixtures of the environment tests: the paper's scenario, short episodes."""

from __future__ import annotations

from pathlib import Path

import pytest

from bimanual.envs import EnvConfig
from bimanual.sim.scenario import Scenario, load_scenario

PAPER = Path(__file__).resolve().parents[2] / "configs" / "paper.toml"


@pytest.fixture(scope="session")
def paper() -> Scenario:
    """The paper's scenario as shipped."""
    return load_scenario(PAPER)


@pytest.fixture(scope="session")
def short(paper: Scenario) -> EnvConfig:
    """Episodes of 0.3 s (30 agent steps at 100 Hz) on the paper's scenario."""
    return EnvConfig(scenario=paper, duration_s=0.3)
