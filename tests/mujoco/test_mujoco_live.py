"""``teleop --backend mujoco``'s backend: the live session on the compiled MuJoCo loop."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bimanual.backends.mujoco import MujocoTable
from bimanual.backends.mujoco.live import LiveEngine
from bimanual.backends.mujoco.session import EngineSession
from bimanual.scenario.loading import Scenario
from bimanual.sim.live import LiveSimulation
from bimanual.teleop.simulation import open_backend
from bimanual.tick.step import signal_slices

ROOT = Path(__file__).resolve().parents[2]


def test_a_live_engine_runs_the_session_loop_on_the_devices_targets(
    paper: Scenario, engine: MujocoTable, tmp_path: Path
) -> None:
    live = LiveEngine(paper, engine)
    analytic = LiveSimulation(paper)
    device = np.array([0.0, 0.01, 0.0])
    live.recording = True
    for _ in range(30):  # one period at a time, then a caught-up stall of 20 periods
        live.step(device, 1)
    live.step(device + 0.002, 20)
    live.hold(10)
    assert live.t == pytest.approx(0.06) and live.running
    # the same targets into a session: the live backend adds nothing to the loop's numbers
    targets = np.array([live._device_to_target(device)] * 30)  # anchored at the first
    share = np.arange(1, 21)[:, None] / 20
    end = live._device_to_target(device + 0.002)
    moved = targets[-1] + share * (end - targets[-1])
    moved[-1] = end
    reference = EngineSession(paper, engine)
    reference.step(np.vstack([targets, moved, [end] * 10]))
    assert np.array_equal(live.session.last_row, reference.last_row)
    snap, seen = live.snapshot(), analytic.snapshot()
    assert set(seen) <= set(snap) and snap["backend"] == "mujoco"
    q_l = signal_slices()["q_l"]
    assert snap["q_left"] == live.session.last_row[q_l].tolist()  # measured, not commanded
    assert snap["q_left"] != live.session.state.q_l.tolist()
    json.dumps(snap)
    run = Path(live.save(tmp_path / "run"))
    summary = json.loads((run / "summary.json").read_text())
    assert summary["backend"] == "mujoco" and summary["outcome"] == "completed"
    assert (run / "engine.parquet").is_file()
    live.set_controller("pd-ff")
    live.step(device, 1)
    assert live.controller == "pd-ff" and live.results().events[0]["event"] == "controller"
    live.reset()
    assert live.t == 0.0 and live.results().data.shape[0] == 1


def test_open_backend_refuses_a_bad_backend_or_engine_naming_the_option() -> None:
    from bimanual.errors import InputError

    paper = ROOT / "configs" / "paper.toml"
    with pytest.raises(InputError, match=r"^--backend: unknown backend 'mujuco'"):
        open_backend(paper, None, "mujuco")
    with pytest.raises(InputError, match=r"^--engine: the MuJoCo backend's option"):
        open_backend(paper, None, "analytic", ROOT / "configs" / "engine" / "mujoco.toml")
