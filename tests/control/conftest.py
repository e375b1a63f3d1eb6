"""Shared fixture of the controller tests: the paper scenario."""

from __future__ import annotations

import pytest

from bimanual.sim.scenario import Scenario, load_scenario

PAPER = "configs/paper.toml"


@pytest.fixture(scope="session")
def paper() -> Scenario:
    """The paper's scenario as shipped."""
    return load_scenario(PAPER)
