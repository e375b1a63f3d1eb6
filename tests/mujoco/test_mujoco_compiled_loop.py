"""The compiled MuJoCo loop records what the Python loop records, to the bit, and ends well.

The reference is :mod:`bimanual.backends.mujoco.python_loop`, the loop that
``simulate_engine`` ran before (numpy and the bindings, a Python call per tick): kept in the
package so that these tests compare the two on any case, not against stored numbers that a
MuJoCo or numpy upgrade would move.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.backends.mujoco.closed_loop import run_engine
from bimanual.backends.mujoco.compiled_loop import CompiledRun
from bimanual.backends.mujoco.native import data_layout
from bimanual.backends.mujoco.python_loop import PythonRun, simulate_engine_python
from bimanual.backends.mujoco.settings import engine_from_mapping
from bimanual.scenario.loading import Scenario
from bimanual.sim.run import operator_targets
from bimanual.tick.step import signal_slices

_FORCE = signal_slices()["force"]


@pytest.fixture(scope="module")
def brief(paper: Scenario) -> Scenario:
    """0.3 s of the paper's scenario with device noise, seeded (seed 7)."""
    return paper.with_overrides(
        {
            "time.duration_s": 0.3,
            "operator.duration_s": 0.3,
            "device.sampling.noise_std_m": 1e-4,
            "seed": 7,
        }
    )


def _same(a: Any, b: Any) -> None:
    assert a.outcome == b.outcome
    assert a.events == b.events
    assert a.data.shape == b.data.shape
    assert np.array_equal(a.data, b.data, equal_nan=True)
    assert np.array_equal(a.extra, b.extra, equal_nan=True)


#: (case, scenario overrides, engine table): a completed run of the paper's fuzzy controller,
#: a model-based structure with a payload on the follower, and a ball that slips out.
CASES = (
    ("paper, fuzzy", {}, {}),
    (
        "computed torque, 0.2 kg payload",
        {"controller.name": "computed-torque", "follower.plant.payload_kg": 0.2},
        {},
    ),
    ("friction 0.2: dropped", {}, {"ball": {"friction": 0.2}}),
)


@pytest.mark.parametrize(("case", "overrides", "table"), CASES, ids=[c[0] for c in CASES])
def test_the_compiled_loop_records_the_python_loops_numbers_to_the_bit(
    brief: Scenario, case: str, overrides: dict[str, Any], table: dict[str, Any]
) -> None:
    scenario = brief.with_overrides(overrides) if overrides else brief
    engine = engine_from_mapping({"mujoco": table})
    compiled = simulate_engine(scenario, engine)
    python = simulate_engine_python(scenario, engine)
    _same(compiled, python)
    if "dropped" in case:
        assert compiled.outcome == "ball_dropped" and compiled.data.shape[0] < 300
    else:
        assert compiled.outcome == "completed" and compiled.data.shape[0] == 301
    # the runs are not trivially equal: the ball is squeezed and the arms move
    assert np.max(compiled.engine_signal("normal_force_f")) > 1.0
    assert np.ptp(compiled["q_f"], axis=0).max() > 1e-3


def test_the_layout_probe_finds_the_contacts_and_their_count(
    brief: Scenario, engine: MujocoTable
) -> None:
    layout = data_layout()
    assert layout.contact_size > 0 and layout.frame == 32  # dist and pos[3] come first
    run = CompiledRun(brief, engine, np.zeros((brief.n_ticks + 1, 3)))
    data = run.world.data
    assert run.eng.ncon[0] == data.ncon == 2  # the ball on both palms
    geoms = {tuple(g) for g in data.contact.geom}
    assert {
        tuple(run.eng.contact_i[c, layout.geom // 4 : layout.geom // 4 + 2]) for c in range(2)
    } == geoms


class _Poisoned(CompiledRun):
    """A compiled run whose ball velocity turns NaN once ``POISON_AT`` ticks have run."""

    POISON_AT = 100

    def step(self, done: int, n: int) -> int:
        if done >= self.POISON_AT:
            self.world.data.qvel[self.world.ball_dof] = np.nan
        return super().step(done, n)


class _PoisonedPython(PythonRun):
    """The same fault in the Python loop."""

    def step(self, done: int, n: int) -> int:
        if done >= _Poisoned.POISON_AT:
            self.world.data.qvel[self.world.ball_dof] = np.nan
        return super().step(done, n)


def test_a_nan_in_the_engine_ends_the_run_diverged_with_its_data(
    brief: Scenario, engine: MujocoTable, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """MuJoCo meets the NaN in its next step, warns and resets its data to the model's rest
    pose: the run ends diverged at that tick, on the warning (a loop that reads only the
    state's values took the reset for the plant, and ended a tick later on the arms' speed
    with the reset pose recorded), with the rows before it as the undisturbed run's."""
    from bimanual.sim import run as run_module

    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning into MUJOCO_LOG.TXT here
    monkeypatch.setattr(run_module, "CHUNK_S", 0.05)  # chunks of 50 ticks
    whole = simulate_engine(brief, engine)
    hurt = run_engine(brief, engine, _Poisoned)
    assert hurt.outcome == "diverged", hurt.events
    assert hurt.events[0]["event"] == "diverged"
    assert hurt.events[0]["t"] == pytest.approx((_Poisoned.POISON_AT + 1) * brief.dt)
    assert hurt.data.shape[0] == _Poisoned.POISON_AT + 2  # the rows up to the bad tick kept
    assert np.array_equal(
        hurt.data[: _Poisoned.POISON_AT + 1], whole.data[: _Poisoned.POISON_AT + 1]
    )
    _same(hurt, run_engine(brief, engine, _PoisonedPython))  # and the reference agrees
    assert "QVEL" in (tmp_path / "MUJOCO_LOG.TXT").read_text()  # the warning that ended it


def test_the_palms_forces_are_those_that_moved_the_ball_over_the_last_engine_step(
    brief: Scenario,
) -> None:
    """A tick's recorded palm forces are the contact forces of its last engine step.

    One engine step a tick (1 ms), Euler: the ball's velocity changes over a tick by
    :math:`h (g - (F^l + F^f) / m)`, with :math:`F` the ball's force on each palm as
    recorded (root frame, rotated here to the world's). A force solved afresh at the new
    state (under the tick's old torques) would miss this balance by the force's change
    over a step: 0.2 to 4.7 N on these ticks, against ~1e-5 N, the constraint solver's
    tolerance, for the step's own forces.
    """
    engine = engine_from_mapping({"mujoco": {"timestep_s": 0.001}})
    targets, _ = operator_targets(brief, brief.operator, brief.n_ticks)
    run = CompiledRun(brief, engine, targets)
    world = run.world
    model, data = world.model, world.data
    h, mass = model.opt.timestep, model.body_mass[world.ball_body]
    v = slice(world.ball_dof, world.ball_dof + 3)
    misses, scale = [], []
    for j in range(200):
        before = data.qvel[v].copy()
        assert run.step(j, 1) == 1
        on_palms = world.root_rotation @ (run.eng.force_l + run.rows[j + 1, _FORCE])
        pushed = mass * ((data.qvel[v] - before) / h - model.opt.gravity)
        misses.append(np.max(np.abs(pushed + on_palms)))
        scale.append(float(np.linalg.norm(run.rows[j + 1, _FORCE])))
    assert min(scale) > 0.5  # the ball is squeezed throughout [N]
    assert max(misses) < 1e-4  # [N]
