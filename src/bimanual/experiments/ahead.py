"""Compile ahead of time: the kernels the package's commands run, before the first of them.

``bimanual compile`` runs this after an install, so that no later command spends its first
minute compiling. Two sets:

- ``reproduce``: what ``bimanual reproduce`` runs
  (:func:`bimanual.experiments.reproduction.compile_kernels`: the tick for the paper's and the
  realistic scenario on one process, the fuzzy and gain-schedule laws, the IK experiment and
  the metrics on the other);
- ``all``: that, then every other registered controller, the implicit servo and the
  closed-loop IK leader on the paper's scenario, and the MuJoCo backend's compiled loop when
  the ``[mujoco]`` extra is installed: 2 ms runs spread over the processes.

Each job runs a real short run (:func:`bimanual.sim.run.simulate`), so what it compiles is
what a command's run calls, whatever the kernels' split; numba's disk cache
(:mod:`bimanual._cache`) then holds it for every later process.
"""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path
from typing import Any

from bimanual.interrupts import die_with_parent

#: The sets :func:`compile_ahead` compiles.
SETS = ("reproduce", "all")
#: The controllers whose laws the reproduction's set already compiles.
_IN_REPRODUCE = frozenset({"pd-ff", "fuzzy-pd-ff", "gain-schedule"})
#: A job's run: short, it only has to reach every kernel once [s].
_JOB_S = 0.002

#: A job: (what it is, the scenario's overrides, whether it runs on MuJoCo).
Job = tuple[str, dict[str, Any], bool]


def extra_jobs(with_mujoco: bool) -> list[Job]:
    """The ``all`` set's jobs beyond the reproduction's, in the order they are handed out.

    The MuJoCo loop first: its compilation is the longest (~60 s of CPU), so the other
    process takes the controllers meanwhile.
    """
    from bimanual.control import controller_names

    jobs: list[Job] = []
    if with_mujoco:
        jobs.append(("the MuJoCo loop", {}, True))
    for name in controller_names():
        if name not in _IN_REPRODUCE:
            jobs.append((name, {"controller.name": name}, False))
    jobs.append(("the implicit servo", {"follower.servo": "implicit"}, False))
    jobs.append(("the closed-loop IK leader", {"leader.ik": "clik"}, False))
    return jobs


def _run_job(job: tuple[Path, Job]) -> str:
    """Run one job's 2 ms on the paper's scenario; returns its name."""
    from bimanual.scenario.loading import load_scenario

    paper, (name, overrides, on_mujoco) = job
    scenario = load_scenario(paper).with_overrides(
        {"time.duration_s": _JOB_S, "operator.duration_s": _JOB_S, **overrides}
    )
    if on_mujoco:
        from bimanual.backends.mujoco import load_engine_config, simulate_engine

        simulate_engine(scenario, load_engine_config())
    else:
        from bimanual.sim.run import simulate

        simulate(scenario)
    return name


def compile_ahead(which: str, processes: int, paper: Path, realistic: Path) -> list[str]:
    """Compile (or load from the cache) the set ``which`` (:data:`SETS`) on ``processes``
    processes, for the paper's scenario file and the realistic one.

    Returns what was compiled, by name, in the order it finished.
    """
    from bimanual.experiments.contact_section import mujoco_missing
    from bimanual.experiments.reproduction import ReproduceConfig, compile_kernels

    compile_kernels(ReproduceConfig(paper, Path("."), realistic=realistic))
    done = ["the reproduction's kernels"]
    if which == "reproduce":
        return done
    jobs = [(paper, job) for job in extra_jobs(mujoco_missing() is None)]
    with mp.get_context("fork").Pool(processes, initializer=die_with_parent) as pool:
        done.extend(pool.imap_unordered(_run_job, jobs))
    return done
