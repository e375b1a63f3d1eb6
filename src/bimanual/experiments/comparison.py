"""The controller comparison of the paper's Figs. 7-8, made fair and repeated over operators.

Every controller runs on the same operator input from the same initial state:

- the paper's back-and-forth motion along Y (the scenario's own operator), and
- ``n_humans`` seeded human-like operators (:class:`~bimanual.operator.HumanOperator`).

The controllers are the fuzzy one, fixed gains at its initial values ``Kp0, Kd0`` (the paper's
non-fuzzy controller), and the fairness check a reviewer asks for: fixed gains at the top of
the fuzzy range, ``Kp0 + dKp_max, Kd0 + dKd_max``, which tells whether the fuzzy rules beat
fixed gains or only lower ones.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bimanual.operator import HumanOperator, Source
from bimanual.sim.results import Results
from bimanual.sim.run import simulate
from bimanual.sim.scenario import Scenario

#: The compared controllers, in the report's order: label -> how to make its scenario.
FUZZY, FIXED, FIXED_TOP = "fuzzy", "fixed (Kp0, Kd0)", "fixed (top of fuzzy range)"
CONTROLLERS = (FUZZY, FIXED, FIXED_TOP)
PAPER_OPERATOR = "paper back-and-forth"


def controller_scenario(base: Scenario, label: str) -> Scenario:
    """``base`` with the compared controller ``label``."""
    if label == FUZZY:
        return base.with_controller("fuzzy-pd-ff")
    if label == FIXED:
        return base.with_controller("pd-ff")
    if label == FIXED_TOP:
        gains, fuzzy = base.config.controller, base.config.controller.table("fuzzy")
        return base.with_overrides(
            {
                "controller.name": "pd-ff",
                "controller.kp0_nm_per_rad": np.add(gains.kp0_nm_per_rad, fuzzy.dkp_max).tolist(),
                "controller.kd0_nm_s_per_rad": np.add(
                    gains.kd0_nm_s_per_rad, fuzzy.dkd_max
                ).tolist(),
            }
        )
    raise ValueError(f"unknown compared controller {label!r}")


def operator_source(base: Scenario, label: str) -> Source:
    """The operator called ``label``: the scenario's own, or ``human-<seed>``."""
    if label == PAPER_OPERATOR:
        return base.operator
    seed = int(label.removeprefix("human-"))
    return HumanOperator(seed=seed, duration=base.config.time.duration_s)


def operator_labels(n_humans: int) -> list[str]:
    """The paper's operator first, then ``human-1`` .. ``human-n``."""
    return [PAPER_OPERATOR, *(f"human-{s}" for s in range(1, n_humans + 1))]


@dataclass
class Run:
    """One (operator, variant) run: its metrics, and its recording when kept.

    ``controller`` is the compared variant's label: one of :data:`CONTROLLERS` in the
    paper's comparison, a user's label in ``bimanual compare``.
    """

    operator: str
    controller: str
    summary: dict[str, Any]
    data: np.ndarray | None


_VARIANTS: dict[str, Scenario] = {}  # what the forked workers run, set before forking
_KEEP: frozenset[str] = frozenset()


def _run_job(job: tuple[str, str]) -> Run:
    operator, label = job
    scenario = _VARIANTS[label]
    results = simulate(scenario, operator_source(scenario, operator))
    summary = results.summary()
    summary.pop("scenario")
    keep = operator in _KEEP
    return Run(operator, label, summary, results.data if keep else None)


def run_paired(
    variants: Mapping[str, Scenario],
    operators: Sequence[str],
    keep: Iterable[str] = (),
    processes: int | None = None,
    progress: Callable[[Run], None] | None = None,
) -> list[Run]:
    """Run every variant on every operator (labels of :func:`operator_source`), paired.

    A seeded human operator gives every variant the same input, and every variant starts
    from its own scenario's initial state (the same one unless a variant changes it).
    Recordings are kept for the ``keep`` operators. Runs are spread over ``processes`` worker
    processes (default: the CPU count), forked after the compiled loop and every variant's
    law are loaded, so that no worker compiles again.
    """
    global _VARIANTS, _KEEP
    _VARIANTS, _KEEP = dict(variants), frozenset(keep)
    jobs = [(o, label) for o in operators for label in _VARIANTS]
    for scenario in _VARIANTS.values():  # load (or compile) every law and the loop once, here
        simulate(scenario.with_overrides({"time.duration_s": 0.002}))
    n = processes or os.cpu_count() or 1
    runs: list[Run] = []
    if n == 1:
        for job in jobs:
            runs.append(_run_job(job))
            if progress:
                progress(runs[-1])
        return runs
    with mp.get_context("fork").Pool(n) as pool:
        for run in pool.imap(_run_job, jobs):
            runs.append(run)
            if progress:
                progress(run)
    return runs


def run_comparison(
    base: Scenario,
    n_humans: int,
    keep: Iterable[str] = (PAPER_OPERATOR,),
    processes: int | None = None,
    progress: Callable[[Run], None] | None = None,
) -> list[Run]:
    """Every compared controller (:data:`CONTROLLERS`) on the paper's and ``n_humans`` operators."""
    variants = {label: controller_scenario(base, label) for label in CONTROLLERS}
    return run_paired(variants, operator_labels(n_humans), keep, processes, progress)


def as_results(base: Scenario, run: Run) -> Results:
    """A kept run as :class:`Results` (for the figures)."""
    assert run.data is not None
    return Results(
        controller_scenario(base, run.controller),
        run.data,
        run.summary["outcome"],
        run.summary["events"],
        run.summary["wall_time_s"],
    )


def rows(runs: Iterable[Run]) -> list[dict[str, Any]]:
    """One flat row of metrics per run, for the statistics and the report's tables."""
    out = []
    for r in runs:
        s = r.summary
        out.append(
            {
                "operator": r.operator,
                "controller": r.controller,
                "outcome": s["outcome"],
                "mean_abs_m": s["distance_error"]["mean_abs_m"],
                "var_m2": s["distance_error"]["var_m2"],
                "max_abs_m": s["distance_error"]["max_abs_m"],
                "rms_m": s["distance_error"]["rms_m"],
                "joint_rms_rad": float(np.sqrt(np.mean(np.square(s["joint_error"]["rms_rad"])))),
                "wall_time_s": s["wall_time_s"],
            }
        )
    return out
