"""One episode: an operator and a ball drawn from the seeded generator, and its compiled loop.

An episode is the scenario's run (:func:`bimanual.sim.run.tick_inputs`, the same compiled loop
as ``simulate``) with the ``external`` controller, one seeded human-like operator
(:func:`bimanual.experiments.comparison.human_operator`, as ``bimanual compare`` draws them)
and, when the configuration asks, a ball and a payload drawn in their ranges. Everything is
drawn from the environment's generator in a fixed order, so ``reset(seed=...)`` determines
the episode. On MuJoCo (``backend="mujoco"``) the episode's loop is an
:class:`~bimanual.backends.mujoco.session.EngineSession` of the same scenario and targets,
the same ``external`` law's code in its controller.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bimanual.control.external import MEMORY_SIZE
from bimanual.envs.config import EnvConfig, Range
from bimanual.experiments.comparison import human_operator
from bimanual.scenario.loading import Scenario, load_scenario
from bimanual.sim.run import initial_state, operator_targets, tick_inputs
from bimanual.tick.loop import Loop, make_loop
from bimanual.tick.step import N_COLUMNS, TickState, record_start, signal_slices, tick_scratch

#: Scenario keys of the randomised quantities, by configuration field.
RANDOMISED = {
    "ball_radius_m": "ball.radius_m",
    "ball_stiffness_n_per_m": "ball.stiffness_n_per_m",
    "payload_kg": "follower.plant.payload_kg",
}
_FORCE = signal_slices()["contact_force"].start

if TYPE_CHECKING:
    from bimanual.backends.mujoco.session import EngineSession
    from bimanual.backends.mujoco.settings import MujocoTable
    from bimanual.backends.mujoco.world import World


def base_scenario(config: EnvConfig) -> Scenario:
    """The configuration's scenario with the ``external`` controller and its duration."""
    given = config.scenario
    scenario = given if isinstance(given, Scenario) else load_scenario(Path(given))
    scenario = scenario.with_controller("external")
    if config.duration_s is not None:
        scenario = scenario.with_overrides({"time.duration_s": config.duration_s})
    return scenario


@dataclass
class Episode:
    """A drawn episode and its loop, ready to step.

    Attributes
    ----------
    scenario : Scenario
        The episode's scenario (the base one, or its randomised variant).
    operator_seed : int
        The human-like operator's seed.
    drawn : dict
        The randomised scenario keys and their drawn values (empty without randomisation).
    state : TickState
        The loop's state (shared with ``loop``: the env writes the law's memory into it).
    loop : Loop
        The compiled loop's handle.
    targets : ndarray, shape (T + 1, 3)
        The leader's targets at every tick [m].
    row0 : ndarray, shape (N_COLUMNS,)
        The recording's first row, the initial state.
    force0 : float
        :math:`F_0`, the initial contact force [N] the squeeze-force error is measured from.
    session : EngineSession or None
        The MuJoCo loop of a ``backend="mujoco"`` episode (``state`` and ``loop`` are its
        controller's); None on the analytic model.
    world : World or None
        The episode's MuJoCo world as built, never stepped: the next episode of the same
        scenario copies it.
    """

    scenario: Scenario
    operator_seed: int
    drawn: dict[str, float]
    state: TickState
    loop: Loop
    targets: np.ndarray
    row0: np.ndarray
    force0: float
    session: EngineSession | None = None
    world: World | None = None


def draw(config: EnvConfig, rng: np.random.Generator, operator_seed: int | None) -> dict[str, Any]:
    """The operator's seed and the randomised values, drawn from ``rng`` in a fixed order.

    The operator's index is drawn even when ``operator_seed`` is given, so that the ball's
    draws do not depend on whether the seed was forced.
    """
    seeds = config.operator_seeds
    index = int(rng.integers(len(seeds)))
    values: dict[str, float] = {}
    for name, key in RANDOMISED.items():
        r: Range | None = getattr(config, name)
        if r is not None:
            values[key] = float(rng.uniform(r.low, r.high))
    seed = int(seeds[index]) if operator_seed is None else int(operator_seed)
    return {"operator_seed": seed, "overrides": values}


def new_episode(
    base: Scenario,
    config: EnvConfig,
    rng: np.random.Generator,
    operator_seed: int | None,
    previous: Episode | None = None,
    engine: MujocoTable | None = None,
    record: bool = False,
) -> Episode:
    """Draw an episode (:func:`draw`) and build its loop, its targets and its first row.

    An episode of the ``previous`` one's scenario (no randomisation) reuses its loop, its
    state reset in place to the initial state (:func:`bimanual.sim.run.initial_state`):
    building a loop costs ~10 ms, mostly numba typing its arguments, about the cost of 150
    agent steps. The loop's scratch needs no reset: every call of the compiled loop measures
    the state again before its first tick (tested: the episode is a fresh ``simulate`` run's).

    ``engine``: the episode runs on MuJoCo with these settings (a new
    :class:`~bimanual.backends.mujoco.session.EngineSession` each episode, on a copy of the
    previous episode's world as built if its scenario is the same: compiling one takes
    ~25 ms, most of an episode's set-up); ``record``: the session keeps every row.
    """
    drawn = draw(config, rng, operator_seed)
    scenario = base.with_overrides(drawn["overrides"]) if drawn["overrides"] else base
    seed = drawn["operator_seed"]
    targets, _ = operator_targets(scenario, human_operator(scenario, seed), scenario.n_ticks)
    if engine is not None:
        same = previous is not None and scenario is previous.scenario
        world = previous.world if same and previous is not None else None
        return _engine_episode(scenario, seed, drawn["overrides"], targets, engine, record, world)
    if previous is not None and scenario is previous.scenario:
        state, loop = previous.state, previous.loop
        _copy_into(state, initial_state(scenario))
        _copy_into(loop.held.scratch, tick_scratch())  # row 0 records some of it (gains, torque)
    else:
        prep = tick_inputs(scenario)
        state, loop = prep.state, make_loop(prep.params, prep.law, prep.state)
    assert state.memory.size == MEMORY_SIZE
    row0 = np.zeros((1, N_COLUMNS))
    record_start(loop, targets[0], row0)  # as simulate does: measures the initial state
    return Episode(
        scenario=scenario,
        operator_seed=seed,
        drawn=drawn["overrides"],
        state=state,
        loop=loop,
        targets=targets,
        row0=row0[0],
        force0=float(row0[0, _FORCE]),
    )


def _engine_episode(
    scenario: Scenario,
    seed: int,
    drawn: dict[str, float],
    targets: np.ndarray,
    engine: MujocoTable,
    record: bool,
    world: World | None,
) -> Episode:
    """The episode on MuJoCo: a session at the scenario's initial state (on a copy of
    ``world``, a world of the scenario as built, if given), its first row."""
    from bimanual.backends.mujoco.session import EngineSession
    from bimanual.backends.mujoco.world import build_world

    world = build_world(scenario, engine) if world is None else world
    session = EngineSession(scenario, engine, targets[0], record=record, keep_rows=1, world=world)
    assert session.state.memory.size == MEMORY_SIZE
    return Episode(
        scenario=scenario,
        operator_seed=seed,
        drawn=drawn,
        state=session.state,
        loop=session.control.loop,
        targets=targets,
        row0=session.last_row.copy(),
        force0=float(session.last_row[_FORCE]),
        session=session,
        world=world,
    )


def _copy_into(dst: Any, src: Any) -> None:
    """Copy every array of the (nested) record ``src`` into the same place of ``dst``."""
    if isinstance(src, np.ndarray):
        dst[...] = src
        return
    for d, s in zip(dst, src, strict=True):
        _copy_into(d, s)
