"""The stepwise MuJoCo session records a whole compiled run's numbers, to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.backends.mujoco.session import EngineSession
from bimanual.scenario.loading import Scenario
from bimanual.sim.run import operator_targets


@pytest.fixture(scope="module")
def short(paper: Scenario) -> Scenario:
    """0.2 s of the paper's scenario with device noise, seeded."""
    return paper.with_overrides(
        {
            "time.duration_s": 0.2,
            "operator.duration_s": 0.2,
            "device.sampling.noise_std_m": 1e-4,
            "seed": 7,
        }
    )


def test_a_session_stepped_in_chunks_records_the_whole_runs_numbers(
    short: Scenario, engine: MujocoTable
) -> None:
    whole = simulate_engine(short, engine)
    targets, _ = operator_targets(short, short.operator, short.n_ticks)
    session = EngineSession(short, engine, targets[0])
    sizes = [1, 7, 50, 1, 13, 100]  # uneven chunks, growing buffers, then to the end
    k = 0
    for m in [*sizes, short.n_ticks]:
        m = min(m, short.n_ticks - k)
        assert session.step(targets[k + 1 : k + 1 + m]) == m
        k += m
        assert session.ticks == k
    assert k == short.n_ticks == 200
    got = session.results()
    assert whole.outcome == got.outcome == "completed"
    assert got.events == whole.events
    assert np.array_equal(got.data, whole.data)
    assert np.array_equal(got.extra, whole.extra)
    assert np.ptp(got["q_f"], axis=0).max() > 1e-4  # the arms moved: not trivially equal
    assert np.max(got.engine_signal("normal_force_f")) > 1.0  # the ball is squeezed
