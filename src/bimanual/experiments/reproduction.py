"""``bimanual reproduce``: the paper's experiments, figures, statistics and report in one run.

1. The IK precision experiment of Fig. 5, in the paper's open-loop form and with CLIK, with
   its error decomposed (the velocity filter's lag against the IK's own integration error).
2. The fuzzy inputs calibrated to the errors they judge: ``e_scale_rad``,
   ``de_scale_rad_per_s`` at a percentile of the baseline controller's errors on *training*
   operators (seeds disjoint from the evaluation operators',
   :mod:`bimanual.experiments.calibration`).
3. The controller comparison of Figs. 7-8 on the paper's operator and on seeded human-like
   operators, with the fixed-gain fairness check (:mod:`bimanual.experiments.comparison`).
4. What the paper's own choices do: the paper's operator with its step start, its input
   scales and its reference integration, one at a time and all together.
5. Figures (PNG and SVG, with the data behind each as CSV), statistics, ``report.html``
   (self-contained) and ``report.md``, and ``summary.json`` with every number, the commit
   and the command line.

Nothing is tuned to the paper's numbers: every parameter comes from the scenario file or from
the calibration on training operators, and the report says plainly when the fuzzy controller
does not beat fixed gains.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, astuple, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from bimanual.experiments import comparison as cmp
from bimanual.experiments.calibration import (
    DEFAULT_PERCENTILE,
    DEFAULT_TRAINING_SEEDS,
    Calibration,
    calibrate,
)
from bimanual.experiments.comparison import RunSummary
from bimanual.experiments.contact_section import (
    ContactComparison,
    ContactSkipped,
    contact_comparison,
)
from bimanual.experiments.friction_sensitivity import friction_sensitivity
from bimanual.experiments.ik_precision import IkPrecisionConfig, run, write_results
from bimanual.fuzzy import read_fis, shipped_fis
from bimanual.interrupts import die_with_parent
from bimanual.metrics import descriptors
from bimanual.report import figures
from bimanual.report.document import Figure, Report, Section, Table, write_html, write_markdown
from bimanual.report.numbers import column_unit, missing, number, quantity
from bimanual.report.stats import (
    PAPER,
    decomposition,
    outcome_table,
    paired_difference,
    paired_over_completed,
    too_few_to_tell,
)
from bimanual.rundir import SUMMARY, RunDir
from bimanual.scenario.loading import Scenario, load_scenario
from bimanual.sim.results import Results
from bimanual.versions import provenance, software_versions

#: The follower reference as the paper prints it (``follower.reference``).
PAPER_REFERENCE = "paper-euler"


#: The top-level entries a reproduction writes in its folder (declared in its run manifest
#: before the work, so an interrupted reproduction can be overwritten).
WRITES = ("ik-paper", "ik-clik", "figures", "report.html", "report.md", SUMMARY)


@dataclass(frozen=True)
class ReproduceConfig:
    """What one reproduction runs (``--quick`` shrinks it for a smoke test)."""

    scenario: Path
    out: Path
    n_humans: int = 10  # seeded human-like operators (the issue asks for >= 10)
    ik_trials: int = 50  # the paper's 50 runs
    ik_duration_s: float = 10.0
    duration_s: float | None = None  # None: the scenario's
    processes: int | None = None
    payload_kg: float = 0.1  # robustness check: an unmodelled mass at the follower's hand
    #: Training operators of the fuzzy inputs' calibration, disjoint from ``human-1..n``.
    training_seeds: tuple[int, ...] = tuple(DEFAULT_TRAINING_SEEDS)
    percentile: float = DEFAULT_PERCENTILE  # of |e|, |de| that the inputs' L set stands for
    #: The same comparison on a realistic follower (configs/icub-realistic.toml); None: not run.
    realistic: Path | None = None
    #: A cut-down smoke test (``--quick``): the report says so, and what was cut.
    smoke_test: bool = False
    #: The section "On contact physics" (the comparison on MuJoCo; ``--no-contact``: skip it).
    contact: bool = True
    #: The seeded humans as ``reactive-human-N`` (``--reactive``): the same plans, held by
    #: arms that feel the rendered force; the rows add the human's effort.
    reactive: bool = False

    @classmethod
    def quick(cls, scenario: Path, out: Path, realistic: Path | None = None) -> ReproduceConfig:
        """A smoke-test size: 2 human and 2 training operators, 4 s runs, 4 short IK trials."""
        return cls(
            scenario,
            out,
            realistic=realistic,
            n_humans=2,
            ik_trials=4,
            ik_duration_s=3.0,
            duration_s=4.0,
            training_seeds=(1000, 1001),
            smoke_test=True,
        )

    def banner(self) -> str:
        """What a quick run cut, against the full reproduction's sizes ("" for a full run)."""
        if not self.smoke_test:
            return ""
        full = ReproduceConfig(self.scenario, self.out)

        def shown(v: Any, unit: str) -> str:
            return quantity(v, unit) if unit and isinstance(v, float) else number(v)

        cuts = [
            f"{label} {shown(here, unit)} instead of {shown(there, unit)}"
            for label, here, there, unit in (
                ("human operators", self.n_humans, full.n_humans, ""),
                ("training operators", len(self.training_seeds), len(full.training_seeds), ""),
                ("IK trials per form", self.ik_trials, full.ik_trials, ""),
                ("IK trials of", self.ik_duration_s, full.ik_duration_s, "s"),
                ("runs of", self.duration_s, "the scenario's length", "s"),
            )
            if here != there
        ]
        return (
            "Quick run (--quick): a smoke test of the pipeline, not a result. Cut: "
            + "; ".join(cuts)
            + "."
        )


def _ik_job(args: tuple[str, int, float, Path]) -> dict[str, Any]:
    mode, trials, duration, out = args
    config = IkPrecisionConfig(trials=trials, mode=mode, duration_s=duration)
    summary, trial_data = run(config)
    folder = out / f"ik-{mode}"
    write_results(summary, trial_data, folder)
    worst = max(trial_data, key=lambda tr: float(np.max(tr.error)))  # the trial Fig. 5 shows
    figures.save_data(
        folder / "ik_precision.csv",
        {"t": worst.t, "y_commanded_m": worst.commanded[:, 1],
         "y_achieved_m": worst.achieved[:, 1], "error_m": worst.error},
    )  # fmt: skip
    summary.pop("trials")
    return summary


@dataclass(frozen=True)
class RobustnessRun:
    """One compared controller on the paper's operator with a mass the model lacks.

    Attributes
    ----------
    controller : str
        The compared controller (:data:`~bimanual.experiments.comparison.CONTROLLERS`).
    payload_kg : float
        The unmodelled point mass at the follower's hand [kg].
    outcome : str
        How the run ended.
    cause : str
        Why the ball was dropped (``hands_apart``, ``palm_tilt``), "" otherwise.
    duration_s : float
        Simulated time run [s].
    mean_abs_m, max_abs_m : float or None
        Mean and maximum absolute distance error [m]; None where not finite.
    """

    controller: str
    payload_kg: float
    outcome: str
    cause: str
    duration_s: float
    mean_abs_m: float | None
    max_abs_m: float | None


def _robustness(
    base: Scenario, payload_kg: float, controls: cmp.FuzzyControls
) -> list[RobustnessRun]:
    """Every compared controller on the paper's operator with ``payload_kg`` the model lacks.

    The paper's scenario gives the feed-forward the exact arm; a mass at the hand that the
    controller does not know is the classic case for adapting gains.
    """
    from bimanual.sim.run import simulate

    heavy = base.with_overrides({"follower.plant.payload_kg": payload_kg})
    out = []
    for label in cmp.CONTROLLERS:
        r = simulate(cmp.controller_scenario(heavy, label, controls))
        d = r.metrics()["distance_error"]
        out.append(
            RobustnessRun(
                label,
                payload_kg,
                r.outcome,
                cmp.end_cause(r) or "",
                r.duration_s,
                d["mean_abs_m"],
                d["max_abs_m"],
            )
        )
    return out


def _compile_loop(base: Scenario) -> None:
    """Compile (or load from numba's cache) the tick with its robot and IK kernels.

    Two runs: a process's later loops of a law are assembled from its first one by a kernel
    of their own (:func:`bimanual.tick.loop.make_loop`), which every worker of the runs after
    the stage would otherwise compile (5 s of CPU each, measured).
    """
    from bimanual.sim.run import simulate

    short = cmp.controller_scenario(base, cmp.FIXED).with_overrides({"time.duration_s": 0.002})
    simulate(short)
    simulate(short)


def _compile_loops(scenarios: Sequence[Scenario]) -> None:
    for scenario in scenarios:
        _compile_loop(scenario)


def _compile_law_ik_and_analysis() -> None:
    """Compile (or load) the fuzzy and gain-schedule laws, the IK experiment's kernels, the
    runs' metrics and the control surfaces' evaluation.

    The IK experiment runs two half-second trials of each mode: every kernel it calls, and
    the statistics (two trials, a window past the start) are defined.
    """
    from bimanual.control import get_controller
    from bimanual.metrics.offline import compile_window_values

    get_controller("fuzzy-pd-ff").compiled_law()
    get_controller("gain-schedule").compiled_law()  # the rule-free control's law
    for mode in ("paper", "clik"):
        run(IkPrecisionConfig(trials=2, mode=mode, duration_s=0.5))
    compile_window_values()
    # The control surfaces' batch evaluation (the same types for every rule base).
    read_fis(shipped_fis("paper_dkp")).evaluate(np.zeros((1, 2)))


def compile_kernels(config: ReproduceConfig) -> None:
    """Compile, or load from numba's cache, every kernel the reproduction runs.

    On two processes at once: the tick (for the paper's scenario and the realistic one) on
    one, the fuzzy law, the IK kernels and the metrics' window values on the other. A
    first run after install spends most of its time here (``bimanual.compile_stage`` shows
    it); later runs load the cache in a second or two.
    """
    scenarios = [_scenario_file(config.scenario, config)]
    if config.realistic is not None:
        scenarios.append(_scenario_file(config.realistic, config))
    with mp.get_context("fork").Pool(2, initializer=die_with_parent) as pool:
        loops = pool.apply_async(_compile_loops, (scenarios,))
        rest = pool.apply_async(_compile_law_ik_and_analysis)
        loops.get()
        rest.get()


def _fuzzy_and_ik(
    jobs: list[tuple[str, int, float, Path]],
) -> tuple[list[dict[str, Any]], float]:
    """Load the fuzzy law, then run the IK experiments, beside :func:`_compile_loop`.

    After :func:`compile_kernels` both only load numba's cache. Returns the experiments'
    summaries and their wall time [s].
    """
    from bimanual.control import get_controller

    get_controller("fuzzy-pd-ff").compiled_law()
    start = time.perf_counter()
    done = [_ik_job(job) for job in jobs]
    return done, time.perf_counter() - start


#: The IK experiment's phase in ``phase_wall_times_s``: it runs on a process of its own,
#: beside the phases before it, so its time is not added to theirs.
IK_PHASE = "IK experiment (beside the others)"


class _PhaseClock:
    """Wall time of each phase of :func:`reproduce`, one after the other [s]."""

    def __init__(self) -> None:
        self.phases: dict[str, float] = {}
        self._start = self._last = time.perf_counter()

    def elapsed(self) -> float:
        """Seconds since the clock started."""
        return time.perf_counter() - self._start

    def done(self, phase: str) -> None:
        """``phase`` ended now: it took the time since the previous one ended."""
        now = time.perf_counter()
        self.phases[phase] = now - self._last
        self._last = now


def phase_times(timing: dict[str, float]) -> str:
    """``summary.json``'s ``phase_wall_times_s`` as one line (``comparison 4.8 s, ...``)."""
    return ", ".join(f"{phase} {seconds:.1f} s" for phase, seconds in timing.items())


#: The comparison's statistics across operators, each with its caption in the report: the
#: headline metrics their descriptors report (steady window t >= 1 s unless named start-up),
#: then the paper's Fig. 7 mean over the whole run
#: (:func:`bimanual.metrics.descriptors.reported`, kept up to date with the registry).
STATISTICS: Mapping[str, str] = descriptors.LiveMapping(descriptors.reported)


def reproduce(config: ReproduceConfig, progress: Any = None) -> dict[str, Any]:
    """Run everything, write the report; return the report's numbers (``summary.json``)."""
    clock = _PhaseClock()
    out = config.out
    out.mkdir(parents=True, exist_ok=True)
    base_file = _scenario_file(config.scenario, config)
    tick = progress.update if progress is not None else (lambda n=1: None)
    ik_jobs = [(m, config.ik_trials, config.ik_duration_s, out) for m in ("paper", "clik")]
    with mp.get_context("fork").Pool(2, initializer=die_with_parent) as pool:
        loop = pool.apply_async(_compile_loop, (base_file,))
        ik_async = pool.apply_async(_fuzzy_and_ik, (ik_jobs,))
        loop.get()  # the tick is in numba's cache now: the comparison's workers load it
        calibration, base = _calibrated(base_file, config)
        clock.done("loading and calibration")
        controls = _controls(base, config)
        clock.done("the fuzzy controls (range, training time-mean)")
        tick(1)
        paired = cmp.run_comparison(
            base, config.n_humans, controls, keep=(cmp.PAPER_OPERATOR,),
            processes=config.processes, progress=lambda _r: tick(1), reactive=config.reactive,
        )  # fmt: skip
        clock.done("comparison")
        realistic = _realistic(config, tick)
        clock.done("realistic follower")
        contact = _contact(config, base, controls, tick)
        clock.done("contact physics")
        choices = _paper_choices(base_file, base, paired, config.processes)
        robustness = _robustness(base, config.payload_kg, controls)
        friction, friction_tab = friction_sensitivity(base, config.payload_kg, controls=controls)
        clock.done("paper's choices and robustness")
        figs = _figures(base, paired.recorded(cmp.PAPER_OPERATOR), out)
        clock.done("figures")
        # Last: the IK experiment (one process, ~7 s of CPU) runs beside all of the above;
        # waiting for it right after the comparison left the comparison's cores idle.
        ik_summaries, ik_wall = ik_async.get()
        clock.done("waiting for the IK experiment")
        ik = {s["mode"]: s for s in ik_summaries}
        tick(2)
    runs = paired.summaries
    analysis = _analysis(runs, controls, base)
    wall = clock.elapsed()
    timing = {**clock.phases, IK_PHASE: ik_wall}
    parameters = _parameters(base, config)
    origin = provenance()
    summary = {
        "rows": [r.row("controller") for r in runs],  # the variants here are the controllers
        "calibration": _calibration_summary(calibration),
        "paper_choices": [asdict(c) for c in choices],
        "robustness": [asdict(r) for r in robustness],
        "friction_sensitivity": [asdict(r) for r in friction],
        "controllers": dict(cmp.DESCRIPTIONS),
        **analysis,
        "ik": ik,
        "realistic": realistic.summary() if realistic is not None else None,
        "contact": contact.summary() if contact is not None else None,
        "paper": PAPER,
        "wall_time_s": wall,
        "phase_wall_times_s": timing,
        "parameters": parameters,
        "quick": config.smoke_test,
        **origin,
    }
    inputs = _Inputs(
        base_file.config.controller.table("fuzzy"), calibration, base.follower.joint_names
    )
    report = _report(
        parameters, figs, runs, inputs, choices, robustness, analysis, ik, wall, timing,
        friction=friction_tab,
    )  # fmt: skip
    report = replace(report, banner=config.banner(), provenance=origin)
    if realistic is not None:  # after the paired statistics of the paper's scenario
        sections = list(report.sections)
        at = _REALISTIC_AT
        report = replace(report, sections=[*sections[:at], realistic.section(), *sections[at:]])
    if contact is not None:  # after the paired statistics (and the realistic follower's)
        sections = list(report.sections)
        at = _REALISTIC_AT + (realistic is not None)
        report = replace(report, sections=[*sections[:at], contact.section(), *sections[at:]])
    write_html(report, out / "report.html")
    write_markdown(report, out / "report.md")
    # Last, renamed into place when complete: a summary.json means the folder is complete.
    run = RunDir(out)
    stamped: dict[str, Any] = {"run_id": run.run_id, **summary}
    run.write_text(SUMMARY, json.dumps(stamped, indent=2, default=float) + "\n")
    return stamped


@dataclass(frozen=True)
class RealisticComparison:
    """The paired comparison, with its fairness check, on the realistic follower."""

    scenario: str  # the file
    calibration: Calibration
    runs: Sequence[RunSummary]
    analysis: dict[str, Any]  # _analysis: statistics, outcomes, fuzzy_range, level_vs_rules

    @property
    def stats(self) -> dict[str, Any]:
        """The paired statistics of each metric (over completed runs)."""
        stats: dict[str, Any] = self.analysis["statistics"]
        return stats

    def summary(self) -> dict[str, Any]:
        """As JSON values (``summary.json``'s ``realistic``)."""
        return {
            "scenario": self.scenario,
            "calibration": _calibration_summary(self.calibration),
            "rows": [r.row("controller") for r in self.runs],
            **self.analysis,
        }

    def section(self) -> Section:
        """The report's section: the rule of the gains, the verdict, outcomes, paired tables."""
        return Section(
            "On a realistic iCub follower",
            text=[
                f"The same paired comparison on {self.scenario}: the follower with its drives "
                "(reflected rotor inertia), friction, the boards' torque loop on an estimated "
                "torque, quantised and noisy sensors, the controller at 200 Hz on state 8 ms "
                "old and per-link model errors (README, 'A realistic iCub follower'). Gains "
                "re-shaped for the drives by the paper's rule on the inertia each joint drives "
                "with the others free: Kp0 = m_i w^2, Kd0 = 2 m_i w, m_i = 1 / (M^-1)_ii with "
                "the reflected inertia in M, w = 2 pi 3 rad/s; the fuzzy inputs calibrated on "
                "the same training operators as above, on this follower.",
                _verdict(self.analysis),
                _range_text(self.analysis["fuzzy_range"]),
            ],
            tables=[
                outcome_counts_table(self.analysis["outcomes"]),
                _outcome_grid(self.runs),
                _level_table(self.analysis["level_vs_rules"]),
                *(
                    stat_table(self.stats[m], STATISTICS[m])
                    for m in ("steady_mean_abs_distance_error_m", "steady_torque_rate_rms_nm_per_s")
                ),
                run_table([r for r in self.runs if r.operator == cmp.PAPER_OPERATOR]),
            ],
        )


def _realistic(config: ReproduceConfig, tick: Any) -> RealisticComparison | None:
    """The comparison on ``config.realistic``, calibrated as the main one (None: not asked)."""
    if config.realistic is None:
        return None
    calibration, base = _calibrated(_scenario_file(config.realistic, config), config)
    controls = _controls(base, config)
    paired = cmp.run_comparison(
        base, config.n_humans, controls, keep=(), processes=config.processes,
        progress=lambda _r: tick(1), reactive=config.reactive,
    )  # fmt: skip
    analysis = _analysis(paired.summaries, controls, base)
    return RealisticComparison(config.realistic.name, calibration, paired.summaries, analysis)


def _contact(
    config: ReproduceConfig, base: Scenario, controls: cmp.FuzzyControls, tick: Any
) -> ContactComparison | ContactSkipped | None:
    """The comparison on MuJoCo (:mod:`~bimanual.experiments.contact_section`; None: not asked)."""
    if not config.contact:
        return None
    return contact_comparison(
        base, controls, config.n_humans, quick=config.smoke_test, processes=config.processes,
        progress=lambda _r: tick(1),
    )  # fmt: skip


def _scenario_file(path: Path, config: ReproduceConfig) -> Scenario:
    """The scenario at ``path``, cut to ``config.duration_s`` if one is set."""
    scenario = load_scenario(path)
    if config.duration_s is None:
        return scenario
    d = config.duration_s
    return scenario.with_overrides({"time.duration_s": d, "operator.duration_s": d})


def _calibrated(scenario: Scenario, config: ReproduceConfig) -> tuple[Calibration, Scenario]:
    """The fuzzy inputs calibrated on the training operators, and the scenario with them."""
    calibration = calibrate(
        scenario, config.training_seeds, config.percentile, processes=_processes(config)
    )
    return calibration, scenario.with_overrides(calibration.overrides())


def _controls(base: Scenario, config: ReproduceConfig) -> cmp.FuzzyControls:
    """The fuzzy controller's range and its time-mean gains on the training operators."""
    return cmp.time_mean_gains(base, config.training_seeds, _processes(config))


def _statistics(runs: Sequence[RunSummary]) -> dict[str, Any]:
    """Each compared statistic over the human-like operators (not the paper's), each
    controller against the fuzzy one paired over the operators on which both completed: a
    run that ended early enters no statistic."""
    humans = [r for r in runs if r.operator != cmp.PAPER_OPERATOR]
    outcomes, _ = cmp.outcome_values(humans, cmp.CONTROLLERS)
    effort = [m for m in cmp.EFFORT_FIELDS if any(m in r.values for r in humans)]
    return {
        m: paired_over_completed(cmp.metric_values(humans, cmp.CONTROLLERS, m), outcomes, m)
        for m in (*STATISTICS, *effort)  # a reactive human's effort, with --reactive
    }


#: The metrics whose fuzzy advantage is split into its level and its rules.
DECOMPOSED = ("steady_mean_abs_distance_error_m", "mean_abs_m")


def _level_vs_rules(runs: Sequence[RunSummary]) -> dict[str, Any]:
    """The fuzzy controller's advantage over fixed Kp0 split into its gain level and its rules.

    Over the human operators on which fixed (Kp0, Kd0), the matched level (fixed at the
    fuzzy time-mean gains of the training operators) and the fuzzy controller all completed:

    .. math:: \\underbrace{m_{fixed} - m_{fuzzy}}_{total} =
              \\underbrace{m_{fixed} - m_{matched}}_{level} +
              \\underbrace{m_{matched} - m_{fuzzy}}_{rules}

    each a paired difference with its 95% t interval (positive: the second one lower); the
    same through the fuzzy floor; and the rule-free schedule over the fuzzy range minus the
    fuzzy controller, over the operators both completed.
    """
    humans = [r for r in runs if r.operator != cmp.PAPER_OPERATOR]
    outcomes, _ = cmp.outcome_values(humans, cmp.CONTROLLERS)
    out: dict[str, Any] = {}
    for m in DECOMPOSED:
        values = {
            c: {o: v for o, v in by.items() if v is not None and outcomes[c].get(o) == "completed"}
            for c, by in cmp.metric_values(humans, cmp.CONTROLLERS, m).items()
        }
        matched = decomposition(values, (cmp.FIXED, cmp.FUZZY), cmp.FIXED_MEAN)
        floor = decomposition(values, (cmp.FIXED, cmp.FUZZY), cmp.FIXED_FLOOR)
        both = sorted(set(values[cmp.SCHEDULE]) & set(values[cmp.FUZZY]))
        schedule = (
            paired_difference(
                [values[cmp.SCHEDULE][o] for o in both], [values[cmp.FUZZY][o] for o in both]
            )
            if len(both) >= 2
            else None
        )
        out[m] = {
            "matched_level": cmp.FIXED_MEAN,
            **_renamed(matched, "level_fixed_minus_matched", "rules_matched_minus_fuzzy"),
            "via_floor": _renamed(floor, "level_fixed_minus_floor", "rules_floor_minus_fuzzy"),
            "schedule_minus_fuzzy": {"operators": both, "pairs": len(both), "difference": schedule},
        }
    return out


def _renamed(split: dict[str, Any], first: str, second: str) -> dict[str, Any]:
    """A :func:`~bimanual.report.stats.decomposition` with its terms named for what they are."""
    return {
        "operators": split["operators"],
        "pairs": split["pairs"],
        "total_fixed_minus_fuzzy": split["total"],
        first: split["first"],
        second: split["second"],
        "level_share": split["first_share"],
    }


def _analysis(
    runs: Sequence[RunSummary], controls: cmp.FuzzyControls, base: Scenario
) -> dict[str, Any]:
    """Outcomes first, then the paired statistics over completed runs, the fuzzy range and
    the level-against-rules split (``summary.json``'s keys of the same names)."""
    humans = [r for r in runs if r.operator != cmp.PAPER_OPERATOR]
    return {
        "outcomes": outcome_table(*cmp.outcome_values(humans, cmp.CONTROLLERS)),
        "statistics": _statistics(runs),
        "fuzzy_range": controls.summary(base),
        "level_vs_rules": _level_vs_rules(runs),
    }


def _processes(config: ReproduceConfig) -> int:
    """Worker processes of the runs (``config.processes``, default the CPU count)."""
    return config.processes or os.cpu_count() or 1


def _calibration_summary(calibration: Calibration) -> dict[str, Any]:
    """The calibration as JSON values."""
    return {
        k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in asdict(calibration).items()
    }


@dataclass(frozen=True)
class PaperChoice:
    """The paper's operator under one setting of the paper's own choices, fixed and fuzzy.

    Attributes
    ----------
    setting : str
        Which of the paper's choices the run restores (``"this reproduction"``: none).
    fixed_mean_abs_m, fuzzy_mean_abs_m : float or None
        The paper's Fig. 7 mean |d| over the whole run [m], fixed gains (Kp0, Kd0) and fuzzy.
    ratio : float
        fixed / fuzzy, the paper's 2.86.
    fuzzy_ramp_m, fuzzy_ramp_ratio : float or None
        The fuzzy run's ramp of d over the steady window [m], its oscillation at the
        operator's period fitted out (:func:`bimanual.metrics.offline.distance_error_ramp`), and
        that ramp over the run's steady mean |d|.
    fuzzy_startup_max_abs_m : float or None
        The fuzzy run's largest |d| in the start-up window [m].
    e_leaves_zero, de_leaves_zero : float or None
        The fuzzy run's joint-mean share of ticks in which |e|, |de| left ZO.
    """

    setting: str
    fixed_mean_abs_m: float | None
    fuzzy_mean_abs_m: float | None
    ratio: float
    fuzzy_ramp_m: float | None
    fuzzy_ramp_ratio: float | None
    fuzzy_startup_max_abs_m: float | None
    e_leaves_zero: float | None
    de_leaves_zero: float | None


def _choice_overrides(base_file: Scenario, base: Scenario) -> dict[str, dict[str, Any]]:
    """Overrides of ``base`` that restore each of the paper's choices the file departs from.

    ``base_file`` is the scenario as written (its input scales the paper's), ``base`` the one
    this reproduction runs (calibrated scales).
    """
    fuzzy = base_file.config.controller.table("fuzzy")
    settings: dict[str, dict[str, Any]] = {}
    if base.config.operator.kind != "csv" and base.config.operator.start != "step":
        settings["step start (the paper's)"] = {"operator.start": "step"}
    settings["paper's input scales"] = {
        "controller.fuzzy.e_scale_rad": list(fuzzy.e_scale_rad),
        "controller.fuzzy.de_scale_rad_per_s": list(fuzzy.de_scale_rad_per_s),
    }
    if base.config.follower.reference != PAPER_REFERENCE:
        settings["reference as printed (Euler, J at q^f)"] = {"follower.reference": PAPER_REFERENCE}
    if len(settings) > 1:
        settings["all of these: as the paper ran it"] = {
            k: v for over in settings.values() for k, v in over.items()
        }
    return settings


def _paper_choices(
    base_file: Scenario, base: Scenario, paired: cmp.PairedRuns, processes: int | None
) -> list[PaperChoice]:
    """The paper's operator with each of its choices restored, fixed gains and fuzzy.

    "this reproduction" is the comparison's own pair of runs on the paper's operator; a
    setting that changes only the fuzzy inputs' scales shares its fixed-gain run.
    """
    ours = {r.variant: r for r in paired.summaries if r.operator == cmp.PAPER_OPERATOR}
    settings = _choice_overrides(base_file, base)
    variants = {}
    for label, over in settings.items():
        scenario = base.with_overrides(over)
        variants[f"{label}|fuzzy"] = cmp.controller_scenario(scenario, cmp.FUZZY)
        if not all(k.startswith("controller.fuzzy.") for k in over):
            variants[f"{label}|fixed"] = cmp.controller_scenario(scenario, cmp.FIXED)
    runs = cmp.run_paired(variants, [cmp.PAPER_OPERATOR], processes=processes).summaries
    by = {r.variant: r for r in runs}
    rows = [("this reproduction", ours[cmp.FUZZY], ours[cmp.FIXED])]
    rows += [(k, by[f"{k}|fuzzy"], by.get(f"{k}|fixed", ours[cmp.FIXED])) for k in settings]
    return [_choice(label, fz, fx) for label, fz, fx in rows]


def _choice(label: str, fz: RunSummary, fx: RunSummary) -> PaperChoice:
    """One row of the paper's choices: the fuzzy run ``fz`` against the fixed run ``fx``."""
    a, b = fx.mean_abs_m, fz.mean_abs_m
    return PaperChoice(
        label, a, b, _ratio(a or float("nan"), b or float("nan")),
        fz.steady_distance_error_ramp_m,
        _ratio_or_none(fz.steady_distance_error_ramp_m, fz.steady_mean_abs_distance_error_m),
        fz.startup_max_abs_distance_error_m, fz.e_leaves_zero, fz.de_leaves_zero,
    )  # fmt: skip


@dataclass(frozen=True)
class _FigureJobs:
    """The figures of the paper's operator's runs, in two halves drawn side by side."""

    base: Scenario
    kept: dict[str, Results]
    folder: Path

    def runs(self) -> dict[str, Path]:
        """Figs. 7 and 8 and the contact: the time series of the kept runs."""
        pair = {k: self.kept[k] for k in (cmp.FIXED, cmp.FUZZY)}
        fig, kept = self.folder, self.kept
        return {
            "fig7": figures.fig7(pair, fig / "fig7_tracking.png"),
            "fig7_error": figures.fig7_error(kept, fig / "fig7_error.png"),
            "fig8": figures.fig8(pair, fig / "fig8_joint_errors.png"),
            "contact": figures.contact(kept, fig / "contact.png"),
        }

    def rules(self) -> dict[str, Path]:
        """The fuzzy run's gains and rule activity, and the control surfaces of Tables III and
        IV (with their data). The gains are drawn here, not with the other time series: the
        two halves then take about as long (measured: 1.6 and 1.7 s of CPU, against 2.3 and
        1.1 s with the gains in the first)."""
        from bimanual.fuzzy.scheduler import load_rule_base
        from bimanual.fuzzy.surface import control_surface, save_surface

        fig, fuzzy_run = self.folder, self.kept[cmp.FUZZY]
        paths = {
            "gains": figures.gains(fuzzy_run, fig / "fuzzy_gains.png"),
            "rules": figures.rule_activity(fuzzy_run, fig / "rule_activity.png"),
        }
        fuzzy = self.base.config.controller.table("fuzzy")
        for name in ("dkp", "dkd"):
            system = load_rule_base(getattr(fuzzy, f"{name}_fis"), fuzzy.defuzz)
            paths[f"surface_{name}"] = save_surface(system, fig / f"surface_{name}.png")
            x0, x1, y = control_surface(system)
            figures.save_data(
                fig / f"surface_{name}.csv",
                {"abs_e": x0.ravel(), "abs_de": x1.ravel(), f"{name}_normalised": y.ravel()},
            )
        return paths


#: A figure worker's jobs, set once by the pool's initializer (:func:`_start_figures`).
_figure_jobs: _FigureJobs | None = None


def _start_figures(jobs: _FigureJobs) -> None:
    """The pool's initializer: hand the (forked, so not pickled) runs to this worker."""
    global _figure_jobs
    _figure_jobs = jobs
    die_with_parent()


def _draw(half: str) -> dict[str, Path]:
    assert _figure_jobs is not None, "run by a pool started with _start_figures"
    paths: dict[str, Path] = getattr(_figure_jobs, half)()
    return paths


def _figures(base: Scenario, kept: dict[str, Results], out: Path) -> dict[str, Path]:
    """Every figure of the report; the two halves are drawn by two forked processes."""
    folder = out / "figures"
    folder.mkdir(exist_ok=True)
    jobs = _FigureJobs(base, kept, folder)
    paths = {
        "fig5_paper": out / "ik-paper" / "ik_precision.png",
        "fig5_clik": out / "ik-clik" / "ik_precision.png",
    }
    with mp.get_context("fork").Pool(2, initializer=_start_figures, initargs=(jobs,)) as pool:
        for drawn in pool.map(_draw, ("runs", "rules")):
            paths.update(drawn)
    return paths


def _parameters(base: Scenario, config: ReproduceConfig) -> dict[str, Any]:

    return {
        "scenario_file": str(config.scenario),
        "scenario": base.raw,
        "defuzzification": base.config.controller.table("fuzzy").defuzz,
        "seed": base.config.seed,
        "human_operators": config.n_humans,
        "ik_trials_per_mode": config.ik_trials,
        "ik_trial_duration_s": config.ik_duration_s,
        "reproduce_config": {k: _setting(k, v) for k, v in asdict(config).items()},
        "software": software_versions(),
    }


#: What a setting of :class:`ReproduceConfig` left unset (None) stands for.
_UNSET = {"processes": "the CPU count", "duration_s": "the scenario's", "realistic": "not run"}


def _setting(key: str, value: Any) -> str:
    """A setting of :class:`ReproduceConfig` as text (an unset one: what it stands for)."""
    return _UNSET.get(key, "unset") if value is None else str(value)


def _ratio_or_none(a: float | None, b: float | None) -> float | None:
    return None if a is None or not b else a / b


def _share(x: float | None) -> str:
    """A share of ticks as a percentage ("-" when there is none)."""
    return missing("not recorded") if x is None else f"{number(100.0 * x)}%"


def _ratio(a: float, b: float) -> float:
    return a / b if b else float("nan")


_PAPER_HEADER = (
    "quantity",
    "paper fixed",
    "paper fuzzy",
    "paper fixed/fuzzy",
    "ours fixed",
    "ours fuzzy",
    "ours fixed/fuzzy",
)


def _paper_table(runs: Sequence[RunSummary]) -> Table:
    """The paper's Fig. 7 statistics beside ours, on the paper's operator motion."""
    ours = {r.variant: r for r in runs if r.operator == cmp.PAPER_OPERATOR}
    fx, fz = ours[cmp.FIXED], ours[cmp.FUZZY]
    body = []
    for name, key, ours_key in (("mean", "mean", "mean_abs_m"), ("variance", "var", "var_m2")):
        pf, pz = PAPER["fixed"][key], PAPER["fuzzy"][key]
        a, b = getattr(fx, ours_key), getattr(fz, ours_key)
        unit = "m" if key == "mean" else "m^2"
        body.append(
            [f"Fig. 7 {name}", pf, pz, _ratio(pf, pz), quantity(a, unit), quantity(b, unit),
             _ratio(a or float("nan"), b or float("nan"))]
        )  # fmt: skip
    return Table(
        _PAPER_HEADER,
        body,
        "The paper's figures beside ours (paper's operator motion; the paper prints "
        "no units, ours carry theirs)",
        missing="not finite, the run diverged",
    )


def _ik_table(ik: dict[str, Any]) -> Table:
    """IK precision per form, with the paper's figure and the error's decomposition."""
    body = []
    for m, s in ik.items():
        dec = s["decomposition"]
        body.append(
            [m, s["config"]["trials"], s["max_error_m"], s["mean_error_m"],
             PAPER["ik_max_error"] if m == "paper" else "-", dec["max_error_vs_filtered_m"],
             dec["predicted_max_error_m"], dec["lag_time_constant_s"],
             s["all_joints_within_limits"]]
        )  # fmt: skip
    return Table(
        ["form", "trials", "max [m]", "mean [m]", "paper max [m]", "max vs filtered [m]",
         "lag prediction A omega tau_g [m]", "filter tau [s]", "joints in limits"],
        body,
        "IK precision (Fig. 5): error between commanded and achieved hand position; against "
        "the filtered command (the position whose velocity the IK integrates) the open-loop "
        "error is the IK's own, and the rest is the velocity filter's lag",
    )  # fmt: skip


def _calibration_table(joint_names: Sequence[str], paper: Any, calibration: Calibration) -> Table:
    """Per joint: the paper's and the calibrated input scales, how often training left ZO."""
    body = [
        [name, paper.e_scale_rad[j], calibration.e_scale_rad[j], paper.de_scale_rad_per_s[j],
         calibration.de_scale_rad_s[j], _share(calibration.e_leaves_zero[j]),
         _share(calibration.de_leaves_zero[j])]
        for j, name in enumerate(joint_names)
    ]  # fmt: skip
    return Table(
        ["joint", "paper e_scale [rad]", "calibrated e_scale [rad]", "paper de_scale [rad/s]",
         "calibrated de_scale [rad/s]", "training |e| out of ZO", "training |de| out of ZO"],
        body,
        f"Fuzzy input scales, {calibration.how()}",
    )  # fmt: skip


def _zero_table(runs: Sequence[RunSummary]) -> Table:
    """How often the fuzzy controller's inputs left ZO: the paper's operator and the humans."""
    fuzzy = [r for r in runs if r.variant == cmp.FUZZY]
    paper = [r for r in fuzzy if r.operator == cmp.PAPER_OPERATOR]
    humans = [r for r in fuzzy if r.operator != cmp.PAPER_OPERATOR]
    body = []
    for label, group in (("paper's operator", paper), (f"{len(humans)} human operators", humans)):
        e = [r.e_leaves_zero for r in group if r.e_leaves_zero is not None]
        de = [r.de_leaves_zero for r in group if r.de_leaves_zero is not None]
        if e:
            body.append([label, _share(float(np.mean(e))), _share(float(np.mean(de)))])
    return Table(
        ["operator", "|e| out of ZO", "|de| out of ZO"],
        body,
        "Share of ticks in which the fuzzy controller's inputs left ZO (mean over joints and "
        "operators; an input leaves ZO when another set's membership exceeds ZO's)",
    )


def _choices_table(choices: Sequence[PaperChoice]) -> Table:
    """The paper's operator under each of the paper's choices."""
    keys = [f.name for f in fields(PaperChoice)]
    return Table(
        ["setting", "fixed mean |d| [m]", "fuzzy mean |d| [m]", "fixed/fuzzy",
         "fuzzy ramp [m]", "ramp / steady mean |d|", "fuzzy start-up max |d| [m]",
         "fuzzy |e| out of ZO", "fuzzy |de| out of ZO"],
        [[_share(v) if k.endswith("leaves_zero") else v
          for k, v in zip(keys, astuple(c), strict=True)] for c in choices],
        "The paper's operator with each of the paper's choices restored (the paper's ratio "
        "fixed/fuzzy is 2.86)",
        missing="not finite, or a window the run did not reach",
    )  # fmt: skip


def _robustness_table(runs: Sequence[RobustnessRun]) -> Table:
    """The robustness runs."""
    keys = ("controller", "payload_kg", "outcome", "cause", "duration_s", "mean_abs_m", "max_abs_m")
    return Table(
        ["controller", "payload [kg]", "outcome", "cause", "duration [s]", "mean |d| [m]",
         "max |d| [m]"],
        [[getattr(r, k) if k != "cause" else r.cause or "-" for k in keys] for r in runs],
        "The paper's operator with the unmodelled payload (cause: why a ball was lost)",
        missing="not finite, the run diverged",
    )  # fmt: skip


def run_table(runs: Sequence[RunSummary]) -> Table:
    """Every run's outcome and errors."""
    keys = ("operator", "controller", "outcome", "mean_abs_m", "var_m2", "max_abs_m")
    return Table(
        ["operator", "controller", "outcome", "mean |d| [m]", "var d [m^2]", "max |d| [m]",
         "joint rms error [rad]", "max palm tilt [deg]"],
        [[*(r.row("controller")[k] for k in keys), r.joint_rms_rad, r.max_palm_tilt_deg]
         for r in runs],
        "Every run (d: the distance error (y^f - y^l) - p along the hands' line; the largest "
        "tilt of either palm off the line to the other hand)",
        missing="not finite, the run diverged",
    )  # fmt: skip


@dataclass(frozen=True)
class _Inputs:
    """What the report shows of the fuzzy inputs: the file's scales and the calibration."""

    paper: Any  # the file's [controller.fuzzy] (SchedulerConfig)
    calibration: Calibration
    joint_names: Sequence[str]


def _report(
    parameters: dict[str, Any],
    figs: dict[str, Path],
    runs: Sequence[RunSummary],
    inputs: _Inputs,
    choices: Sequence[PaperChoice],
    robustness: Sequence[RobustnessRun],
    analysis: dict[str, Any],
    ik: dict[str, Any],
    wall: float,
    timing: dict[str, float],
    friction: Table | None = None,
) -> Report:
    """Everything the HTML and Markdown documents show (``friction``: the robustness runs
    over the palms' friction coefficient, :func:`~bimanual.experiments.friction_sensitivity
    .friction_sensitivity`)."""
    stats = analysis["statistics"]
    n = sum(1 for o in analysis["outcomes"]["by_operator"] if o != cmp.PAPER_OPERATOR)
    captions = {
        "fig5_paper": "Fig. 5: the paper's open-loop IK (worst trial, and every trial)",
        "fig5_clik": "Fig. 5 with closed-loop IK",
        "fig7": "Fig. 7: y^f - p against y^l, fixed and fuzzy gains",
        "fig7_error": "Fig. 7's error (y^f - y^l) - p for every controller",
        "fig8": "Fig. 8: follower joint errors",
        "gains": "Fuzzy gains over time (relative to Kp0, Kd0), calibrated inputs",
        "rules": "Rule activity of the fuzzy scheduler (Tables III and IV), paper's operator",
        "contact": "Ball compression and contact force",
        "surface_dkp": "dKp control surface (Table III)",
        "surface_dkd": "dKd control surface (Table IV)",
    }
    return Report(
        title="bimanual: reproduction of the fuzzy-tuned bimanual iCub experiment",
        intro="A virtual iCub carries a ball between its hands; the leading (left) arm "
        "follows the operator through velocity-Jacobian IK, and the following (right) arm keeps "
        "the ball under PD + feed-forward control with fixed or fuzzy-tuned gains. The fuzzy "
        "inputs are calibrated on training operators that are never evaluated; every operator "
        "starts at rest. Every number below comes from this run; the parameters are listed at "
        "the end.",
        verdict=_verdict(analysis),
        sections=[
            Section("Against the paper", tables=[_paper_table(runs), _ik_table(ik)]),
            Section(
                "What the paper's own choices do",
                text=[
                    "The paper's operator, fixed gains (Kp0, Kd0) against the fuzzy controller, "
                    "with each choice of the paper that this reproduction departs from put back: "
                    "the sine's start at full speed, the paper's input scales (errors of this "
                    "size never leave ZO), the reference integrated as printed."
                ],
                tables=[_choices_table(choices)],
            ),
            Section(
                "The fuzzy inputs",
                text=[
                    "Each joint's |e| and |de| are normalised by a scale before Tables III and "
                    "IV judge them; the scales here are a percentile of the fixed-gain "
                    "controller's errors on training operators whose seeds the evaluation "
                    "never uses."
                ],
                tables=[
                    _calibration_table(inputs.joint_names, inputs.paper, inputs.calibration),
                    _zero_table(runs),
                ],
            ),
            Section(
                f"Outcomes on {n} seeded human-like operators",
                text=[
                    "How often each controller kept the ball to the end, with a 95% Wilson "
                    "interval, and the exact McNemar (sign) test of its completions against the "
                    "fuzzy controller's, paired by operator; then every operator's outcome. "
                    "A run that did not complete enters no statistic below."
                ],
                tables=[outcome_counts_table(analysis["outcomes"]), _outcome_grid(runs)],
            ),
            Section(
                "The fuzzy controller's range, and the controls that separate rules from level",
                text=[
                    _range_text(analysis["fuzzy_range"]),
                    *(f"{label}: {what}." for label, what in cmp.DESCRIPTIONS.items()),
                ],
                tables=[_level_table(analysis["level_vs_rules"])],
            ),
            Section(
                f"Across {n} seeded human-like operators",
                text=[
                    "Paired over operators (same input, same initial state for every "
                    "controller), each controller against the fuzzy one only over the operators "
                    "on which both completed ('pairs'); mean and sd over each controller's own "
                    "completed runs ('runs'). Differences are fuzzy minus the other controller "
                    "with a 95% t interval; negative favours the fuzzy controller. 'Fuzzy wins' "
                    "counts the pairs in which the fuzzy controller had the lower value. The "
                    "steady window is t >= 1 s, the start-up window the first second."
                ],
                tables=[stat_table(stats[m], STATISTICS.get(m) or cmp.caption(m)) for m in stats],
            ),
            Section("Figures", figures=[Figure(figs[k], c) for k, c in captions.items()]),
            Section(
                "Robustness: a mass at the hand that the controller's model lacks",
                text=[
                    "The paper's operator motion with an unmodelled point mass at the follower's "
                    "hand (scenario key follower.plant.payload_kg); the feed-forward still uses "
                    "the nominal arm. The ball is lost when a palm's contact force leaves its "
                    "friction cone (ball.loss_criterion); the friction coefficient is assumed, "
                    "so the second table repeats the runs over a range of mu: a verdict that "
                    "changes inside that range is not settled by this model."
                ],
                tables=[_robustness_table(robustness), *([friction] if friction else [])],
            ),
            Section("Every run", tables=[run_table(runs)]),
        ],
        parameters=parameters,
        footer=f"Wall time of the whole reproduction: {wall:.1f} s ({phase_times(timing)}).",
    )


#: Where the realistic follower's section goes among the report's sections: after the paired
#: statistics of the paper's scenario.
_REALISTIC_AT = 6


#: Why a paired difference is missing.
FEWER_THAN_TWO = "fewer than 2 pairs"


def interval_text(d: dict[str, Any] | None, unit: str = "m") -> str:
    """A paired difference as ``mean [low, high]`` in ``unit``'s prefix that fits the mean
    (``n/a (fewer than 2 pairs)`` without one)."""
    if d is None:
        return missing(FEWER_THAN_TWO)
    shown, factor = column_unit(unit, [d["mean"], d["ci_low"], d["ci_high"]])
    mean = number(d["mean"] / factor, signed=True)
    if d["ci_low"] != d["ci_low"]:  # every difference equal: no interval
        return f"{mean} {shown} (no spread)"
    low, high = (number(d[k] / factor, signed=True) for k in ("ci_low", "ci_high"))
    return f"{mean} {shown} [{low}, {high}]"


def _caption_unit(caption: str) -> str:
    """The unit at the end of a metric's caption (``... [m]``), "-" without one."""
    return caption.rsplit("[", 1)[1].rstrip("] ") if caption.endswith("]") else "-"


def stat_table(table: dict[str, Any], caption: str) -> Table:
    """Per controller: its completed runs' mean and sd; against the fuzzy one, paired."""
    unit = _caption_unit(caption)
    seen = [v for ms in table["per_controller"].values() for v in (ms.get("mean"), ms.get("sd"))]
    seen += [vs["difference"]["mean"] for vs in table["versus"].values() if vs["difference"]]
    shown, factor = column_unit(unit, [v for v in seen if v is not None])

    def val(v: float | None, signed: bool = False) -> str:
        return missing("no completed run") if v is None else number(v / factor, signed=signed)

    rows = []
    for c, ms in table["per_controller"].items():
        own = [ms["n"], val(ms.get("mean")), val(ms.get("sd"))]
        vs = table["versus"].get(c)
        if vs is None:
            rows.append([c, *own, "-", "-", "-", "-"])  # the reference itself
            continue
        d = vs["difference"]
        if d is None:
            na = missing(FEWER_THAN_TWO)
            rows.append([c, *own, vs["pairs"], na, na, f"{vs['wins']} / {vs['pairs']}"])
            continue
        interval = (
            "no spread"
            if d["ci_low"] != d["ci_low"]
            else f"[{val(d['ci_low'], True)}, {val(d['ci_high'], True)}]"
        )
        rows.append(
            [c, *own, vs["pairs"], val(d["mean"], True), interval, f"{vs['wins']} / {vs['pairs']}"]
        )
    u = f" [{shown}]"
    return Table(
        ["controller", "runs", f"mean{u}", f"sd{u}", "pairs", f"fuzzy - this{u}", f"95% CI{u}",
         "fuzzy wins"],
        rows,
        caption + " (completed runs only; '-': the reference itself)",
    )  # fmt: skip


def outcome_counts_table(outcomes: dict[str, Any]) -> Table:
    """Per controller: completed with its Wilson interval, losses by cause, the McNemar test."""
    rows = []
    for c, o in outcomes["per_controller"].items():
        w = o["completion"]
        causes = ", ".join(f"{k} {n}" for k, n in o["dropped_by_cause"].items()) or "-"
        other = ", ".join(f"{k} {n}" for k, n in o["other"].items()) or "-"
        vs = outcomes["versus"].get(c)
        test = (
            "-" if vs is None else f"{vs['only_a']} / {vs['only_b']}, p = {number(vs['p_value'])}"
        )
        ci = (
            missing("no run")
            if o["runs"] == 0
            else f"[{number(w['ci_low'], 2)}, {number(w['ci_high'], 2)}]"
        )
        rows.append([
            c, f"{o['completed']} / {o['runs']}", ci,
            o["ball_dropped"], causes, o["ball_damaged"], o["diverged"], other, test,
        ])  # fmt: skip
    return Table(
        ["controller", "completed", "95% Wilson", "dropped", "dropped by cause", "damaged",
         "diverged", "other", "only fuzzy / only this completed, exact McNemar"],
        rows,
        "Outcomes over the human-like operators",
    )  # fmt: skip


def _outcome_grid(runs: Sequence[RunSummary]) -> Table:
    """Every operator's outcome for every controller (a lost ball with its cause)."""
    cell = {(r.operator, r.variant): r.outcome + (f" ({r.cause})" if r.cause else "") for r in runs}
    operators = list(dict.fromkeys(r.operator for r in runs))
    return Table(
        ["operator", *cmp.CONTROLLERS],
        [[o, *(cell.get((o, c), "-") for c in cmp.CONTROLLERS)] for o in operators],
        "Every operator's outcome, every controller",
    )


def _range_text(fuzzy_range: dict[str, Any]) -> str:
    """The fuzzy gains' floor and maximum in units of Kp0, Kd0, and the time-mean level."""

    def span(key: str) -> str:
        lo, hi = min(fuzzy_range[key]), max(fuzzy_range[key])
        return f"{lo:.3f}" if hi - lo < 5e-4 else f"{lo:.3f}..{hi:.3f}"

    y = fuzzy_range["y"]
    text = (
        "Computed from the rule bases and their defuzzification over the whole (saturated) "
        f"input box: dKp's output y in [{y['dkp']['y_min']:.4f}, {y['dkp']['y_max']:.4f}], "
        f"dKd's in [{y['dkd']['y_min']:.4f}, {y['dkd']['y_max']:.4f}]; so the fuzzy gains never "
        f"go below Kp = {span('kp_floor_over_kp0')} Kp0, Kd = {span('kd_floor_over_kd0')} Kd0 "
        f"(even at zero error) nor above Kp = {span('kp_max_over_kp0')} Kp0, "
        f"Kd = {span('kd_max_over_kd0')} Kd0."
    )
    if "mean_kp_over_kp0" in fuzzy_range:
        text += (
            f" Their time mean on the {len(fuzzy_range['training_operators'])} training "
            f"operators ({fuzzy_range['training_completed']} completed): Kp = "
            f"{span('mean_kp_over_kp0')} Kp0, Kd = {span('mean_kd_over_kd0')} Kd0 per joint."
        )
    return text


def _level_table(level: dict[str, Any]) -> Table:
    """The fuzzy advantage over fixed Kp0 split into level and rules, per metric."""
    rows = []
    for m, split in level.items():
        for name, part, a, b in (
            ("matched level", split, "level_fixed_minus_matched", "rules_matched_minus_fuzzy"),
            ("floor", split["via_floor"], "level_fixed_minus_floor", "rules_floor_minus_fuzzy"),
        ):
            share = part["level_share"]
            rows.append([
                m, name, part["pairs"], interval_text(part["total_fixed_minus_fuzzy"]),
                interval_text(part[a]), interval_text(part[b]),
                missing("no total difference") if share is None else f"{100 * share:.0f}%",
            ])  # fmt: skip
        sched = split["schedule_minus_fuzzy"]
        difference = interval_text(sched["difference"])
        rows.append([m, "schedule - fuzzy", sched["pairs"], "-", "-", difference, "-"])
    return Table(
        ["metric", "through", "pairs", "total: fixed Kp0 - fuzzy", "level: fixed Kp0 - control",
         "rules: control - fuzzy", "level's share"],
        rows,
        "The fuzzy controller's advantage over fixed (Kp0, Kd0) = its gain level + its rules, "
        "each a paired mean difference with its 95% t interval over the operators on which all "
        "three completed (positive: the later one has the lower error); the control is fixed "
        "gains at the fuzzy time-mean (training operators) or at the fuzzy floor; last, the "
        "rule-free schedule over the fuzzy range minus the fuzzy controller",
    )  # fmt: skip


def _compared(stat: dict[str, Any], label: str) -> tuple[str, dict[str, Any] | None, int, int]:
    """How the fuzzy controller compares with ``label`` on one statistic: word, difference,
    wins and pairs (word ``cannot be compared with`` below two pairs)."""
    vs = stat["versus"][label]
    d = vs["difference"]
    if d is None:
        return "cannot be compared with", None, vs["wins"], vs["pairs"]
    if too_few_to_tell(vs["pairs"]):
        word = "cannot yet be told apart from"
    elif d["ci_high"] < 0:
        word = "beats"
    elif d["ci_low"] > 0:
        word = "loses to"
    else:
        word = "is not distinguishable from"
    return word, d, vs["wins"], vs["pairs"]


def _verdict(analysis: dict[str, Any]) -> str:
    """Outcomes first, then per comparator: tracking (steady mean |d|) over the operators both
    completed, and the effort it costs."""
    outcomes = analysis["outcomes"]
    track = analysis["statistics"]["steady_mean_abs_distance_error_m"]
    effort = analysis["statistics"]["steady_torque_rate_rms_nm_per_s"]["per_controller"]
    kept = ", ".join(
        f"{c} {o['completed']} of {o['runs']}" for c, o in outcomes["per_controller"].items()
    )
    parts, fewest = [], min(track["versus"][c]["pairs"] for c in _VERDICT_AGAINST)
    for label in _VERDICT_AGAINST:
        word, d, wins, pairs = _compared(track, label)
        if d is None:
            parts.append(f"the fuzzy controller {word} {label} ({pairs} operators both kept it)")
            continue
        ratio = (
            number(effort[cmp.FUZZY]["mean"] / effort[label]["mean"]) + "x"
            if effort[cmp.FUZZY].get("mean") and effort[label].get("mean")
            else missing("no effort to compare")
        )
        mean, _, ci = interval_text(d).partition(" [")
        parts.append(
            f"the fuzzy controller {word} {label} on the steady mean distance error (over the "
            f"{pairs} operators both completed: fuzzy lower on {wins}; mean difference {mean}"
            + (f", 95% CI [{ci}" if ci else "")
            + f") at {ratio} its torque-rate effort"
        )
    why = too_few_to_tell(fewest)
    headline = f"{why[0].upper()}{why[1:]}. " if why else ""
    return (
        f"{headline}Kept the ball on the human-like operators: {kept}. "
        + "; ".join(parts)[:1].upper()
        + "; ".join(parts)[1:]
        + "."
    )


#: The controllers the verdict compares the fuzzy one with, in its order.
_VERDICT_AGAINST = (cmp.FIXED, cmp.FIXED_MEAN, cmp.FIXED_MAX, cmp.SCHEDULE)
