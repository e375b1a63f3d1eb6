"""A live session's memory is flat while it does not record: a ring of blocks, reused."""

from __future__ import annotations

import numpy as np

from bimanual.sim import live
from bimanual.sim.live import LiveSimulation
from bimanual.sim.scenario import Scenario


def _run(sim: LiveSimulation, seconds: float) -> None:
    still = np.zeros(3)
    for _ in range(round(seconds)):
        sim.step(still, n_ticks=round(1.0 / sim.dt))


def test_an_unrecorded_session_keeps_a_bounded_ring(paper: Scenario) -> None:
    sim = LiveSimulation(paper)
    _run(sim, 45.0)  # 4.5 blocks of 10 s
    assert len(sim._blocks) == live._RING_BLOCKS
    ring = sim.results()
    # the ring ends at the last tick and holds whole blocks up to it
    assert ring.data[-1, 0] == sim.t == 45.0
    assert len(ring.data) == 45_001 - 3 * live._BLOCK_ROWS
    np.testing.assert_allclose(np.diff(ring.data[:, 0]), sim.dt)
    assert sim.snapshot()["t"] == 45.0


def test_a_recording_session_keeps_every_tick(paper: Scenario) -> None:
    sim = LiveSimulation(paper)
    sim.recording = True
    _run(sim, 25.0)
    results = sim.results()
    assert len(results.data) == 25_001 and results.data[0, 0] == 0.0
