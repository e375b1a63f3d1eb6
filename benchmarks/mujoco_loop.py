"""Speed of the MuJoCo closed loop, compiled and in Python, against MuJoCo's step alone.

Run ``.venv/bin/python benchmarks/mujoco_loop.py`` (needs the ``[mujoco]`` extra; ``--quick``
for 2 s runs and 3 rounds). Prints a table and writes ``benchmarks/results/mujoco_loop.json``.

Cases, each over the paper scenario (``configs/paper.toml``, 20 s, 20,000 ticks of 1 ms, 2
engine steps of 0.5 ms a tick, ``configs/engine/mujoco.toml``), each from a fresh world:

- **closed loop, compiled**: :func:`bimanual.backends.mujoco.simulate_engine`'s loop
  (:class:`~bimanual.backends.mujoco.compiled_loop.CompiledRun`): measurement, controller,
  leader servo, checks and recording compiled around libmujoco's step;
- **closed loop, Python**: the loop it replaced
  (:class:`~bimanual.backends.mujoco.python_loop.PythonRun`);
- **mj_step alone, compiled** and **mj_step alone, Python**: the same scene stepped with the
  torques the compiled closed loop applied, replayed tick by tick into ``ctrl`` (so the arms
  hold the ball and the contacts are the closed loop's), 2 ``mj_step`` a tick and nothing
  else: from numba (:func:`~bimanual.backends.mujoco.compiled_loop.replay_steps`) and from
  a Python ``for`` loop over the bindings' ``mujoco.mj_step``. The replay reproduces the
  closed loop's final state to the bit (checked, "replay exact"): the loop's measuring pass
  changes nothing the step reads.

The machine is shared and noisy (2 cores, other jobs), so the runs are interleaved:
``REPEATS`` rounds, each timing every case once; a case's time is the median over the rounds,
its ratio to the compiled ``mj_step`` loop the median of the rounds' ratios. Wall time and
this process's CPU time are both kept (CPU time is the steadier on a loaded machine).
Compilation and cache loading are outside the timing (a warm-up run first). The machine's
load (1-minute load average, at the start and the end) is kept with the results.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np

import mujoco
from bimanual.backends.mujoco import load_engine_config
from bimanual.backends.mujoco.compiled_loop import CompiledRun, engine_args, replay_steps
from bimanual.backends.mujoco.python_loop import PythonRun
from bimanual.backends.mujoco.results import engine_columns
from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.backends.mujoco.world import build_world
from bimanual.scenario.loading import Scenario, load_scenario
from bimanual.sim.run import operator_targets
from bimanual.tick.step import signal_slices

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "configs" / "paper.toml"
ENGINE = ROOT / "configs" / "engine" / "mujoco.toml"
RESULTS = Path(__file__).resolve().parent / "results" / "mujoco_loop.json"
DURATION_S = 20.0
REPEATS = 5
#: The issue's targets: x real time of the compiled loop on one core, and its speed over the
#: compiled mj_step loop's.
TARGETS = {"real_time_factor": 25.0, "vs_mj_step": 0.6}
BASELINE = "mj_step alone, compiled"


def _ctrl_rows(run: CompiledRun) -> np.ndarray:
    """The torques the closed loop applied, a row per tick by actuator id."""
    world, done = run.world, run.rows.shape[0] - 1
    ctrl = np.zeros((done, world.model.nu))
    tau = run.rows[1:, signal_slices()["tau"]]
    tau_l = run.extra[1:, engine_columns()["tau_l"]]
    ctrl[:, world.actuator["left"]] = tau_l
    ctrl[:, world.actuator["right"]] = tau
    return ctrl


class Replay:
    """A fresh world stepped with recorded torques, from numba or from Python."""

    def __init__(self, scenario: Scenario, engine: MujocoTable, ctrl: np.ndarray) -> None:
        self.world = build_world(scenario, engine)
        self.eng = engine_args(self.world, scenario, engine)
        self.ctrl = ctrl

    def compiled(self) -> None:
        """The replay from numba."""
        replay_steps(self.eng, self.ctrl)

    def python(self) -> None:
        """The replay from a Python loop over the bindings."""
        model, data, substeps = self.world.model, self.world.data, self.world.substeps
        step = mujoco.mj_step
        for row in self.ctrl:
            data.ctrl[:] = row
            for _ in range(substeps):
                step(model, data)


def _timed(fn: Callable[[], Any]) -> tuple[float, float]:
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    return time.perf_counter() - w0, time.process_time() - c0


def _case_runs(
    scenario: Scenario, engine: MujocoTable, ctrl: np.ndarray
) -> dict[str, Callable[[], Any]]:
    """Each case as a callable that builds its fresh run (untimed) and returns the timed part."""
    targets, _ = operator_targets(scenario, scenario.operator, scenario.n_ticks)
    n = scenario.n_ticks

    def loop(kind: type) -> Callable[[], Any]:
        run = kind(scenario, engine, targets)
        return lambda: run.step(0, n)

    return {
        "closed loop, compiled": lambda: loop(CompiledRun),
        "closed loop, Python": lambda: loop(PythonRun),
        BASELINE: lambda: Replay(scenario, engine, ctrl).compiled,
        "mj_step alone, Python": lambda: Replay(scenario, engine, ctrl).python,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the table; write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="2 s runs, 3 rounds")
    args = parser.parse_args(argv)
    duration, repeats = (2.0, 3) if args.quick else (DURATION_S, REPEATS)
    load_start = os.getloadavg()[0]
    scenario = load_scenario(SCENARIO).with_overrides(
        {"time.duration_s": duration, "operator.duration_s": duration}
    )
    engine = load_engine_config(ENGINE)
    targets, _ = operator_targets(scenario, scenario.operator, scenario.n_ticks)
    reference = CompiledRun(scenario, engine, targets)  # also the warm-up: compiles or loads
    ran = reference.step(0, scenario.n_ticks)
    ctrl = _ctrl_rows(reference)
    check = Replay(scenario, engine, ctrl)
    check.compiled()
    exact = bool(np.array_equal(check.world.data.qpos, reference.world.data.qpos))
    builders = _case_runs(scenario, engine, ctrl)
    walls: dict[str, list[float]] = {k: [] for k in builders}
    cpus: dict[str, list[float]] = {k: [] for k in builders}
    for _ in range(repeats):
        for name, build in builders.items():
            wall, cpu = _timed(build())
            walls[name].append(wall)
            cpus[name].append(cpu)
    ticks = scenario.n_ticks
    rows = []
    for name in builders:
        wall_ratio = [b / a for a, b in zip(walls[name], walls[BASELINE], strict=True)]
        cpu_ratio = [b / a for a, b in zip(cpus[name], cpus[BASELINE], strict=True)]
        wall, cpu = statistics.median(walls[name]), statistics.median(cpus[name])
        rows.append(
            {
                "case": name,
                "run_wall_s": wall,
                "run_cpu_s": cpu,
                "us_per_tick_wall": wall / ticks * 1e6,
                "us_per_tick_cpu": cpu / ticks * 1e6,
                "real_time_factor_wall": duration / wall,
                "real_time_factor_cpu": duration / cpu,
                "vs_mj_step_wall": statistics.median(wall_ratio),
                "vs_mj_step_cpu": statistics.median(cpu_ratio),
                "walls_s": walls[name],
                "cpus_s": cpus[name],
            }
        )
    compiled = rows[0]
    result = {
        "what": "the MuJoCo closed loop, compiled and in Python, vs mj_step alone on the scene",
        "scenario": "configs/paper.toml",
        "engine": "configs/engine/mujoco.toml",
        "duration_s": duration,
        "ticks": ticks,
        "ticks_run": ran,
        "rounds": repeats,
        "replay_exact": exact,
        "machine": {
            "platform": platform.platform(),
            "note": "2 cores, shared and noisy: medians of interleaved rounds, CPU beside wall",
            "cores": os.cpu_count(),
            "load_average_1min": [load_start, os.getloadavg()[0]],
        },
        "versions": {
            "python": platform.python_version(),
            "numba": numba.__version__,
            "numpy": np.__version__,
            "mujoco": mujoco.__version__,
        },
        "targets": TARGETS,
        "meets_targets": {
            "real_time_factor": compiled["real_time_factor_cpu"] >= TARGETS["real_time_factor"],
            "vs_mj_step": compiled["vs_mj_step_cpu"] >= TARGETS["vs_mj_step"],
        },
        "rows": rows,
    }
    print(
        f"{duration:g} s of configs/paper.toml on MuJoCo, {ticks} ticks, {repeats} rounds "
        f"(medians; ratio: the case's speed over {BASELINE!r})"
    )
    print(
        f"{'case':28s} {'wall s':>8s} {'us/tick':>8s} {'x real':>7s} {'vs step':>8s}  "
        f"{'cpu s':>7s} {'x real':>7s} {'vs step':>8s}"
    )
    for r in rows:
        print(
            f"{r['case']:28s} {r['run_wall_s']:8.3f} {r['us_per_tick_wall']:8.1f} "
            f"{r['real_time_factor_wall']:7.1f} {r['vs_mj_step_wall']:8.2f}  "
            f"{r['run_cpu_s']:7.3f} {r['real_time_factor_cpu']:7.1f} {r['vs_mj_step_cpu']:8.2f}"
        )
    print(f"replay exact: {exact}; targets {TARGETS}: {result['meets_targets']}")
    print(
        f"load average (1 min) at the start and the end: {result['machine']['load_average_1min']}"
    )
    if not args.quick:
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        RESULTS.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {RESULTS.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
