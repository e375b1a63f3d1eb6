"""Shared fixtures of the simulation tests: the paper scenario and short variants of it."""

from __future__ import annotations

from pathlib import Path

import pytest

from bimanual.sim.scenario import Scenario, load_scenario

PAPER = Path(__file__).resolve().parents[2] / "configs" / "paper.toml"


@pytest.fixture(scope="session")
def paper() -> Scenario:
    """The paper's scenario as shipped."""
    return load_scenario(PAPER)


@pytest.fixture(scope="session")
def short(paper: Scenario) -> Scenario:
    """The paper's scenario cut to 2 s (half a back-and-forth), fixed-gain controller."""
    return paper.with_overrides({"time.duration_s": 2.0, "controller.name": "pd-ff"})
