"""Fixtures of the arm tests."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from bimanual.robot import Arm, icub_arm


@pytest.fixture(scope="session")
def arms() -> dict[str, Arm]:
    return {side: icub_arm(side) for side in ("left", "right")}


@pytest.fixture
def random_state() -> Callable[[Arm, int], tuple[np.ndarray, ...]]:
    """``draw(arm, seed) -> (q, dq, ddq, f)``: q within limits, rates and force ~ N(0, 1)."""

    def draw(arm: Arm, seed: int) -> tuple[np.ndarray, ...]:
        rng = np.random.default_rng(seed)
        q = rng.uniform(arm.q_min, arm.q_max)
        return q, rng.normal(size=7), rng.normal(size=7), rng.normal(size=3)

    return draw
