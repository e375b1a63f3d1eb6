"""Shared fixtures of the IK tests: the paper's left arm and its start pose."""

import numpy as np
import pytest

from bimanual.robot import NAMED_POSES, ArmModel, icub_arm


@pytest.fixture(scope="session")
def model() -> ArmModel:
    return icub_arm("left", "1").model


@pytest.fixture()
def q0() -> np.ndarray:
    return np.array(NAMED_POSES["facing"])
