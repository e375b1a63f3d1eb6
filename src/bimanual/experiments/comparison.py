"""The controller comparison of the paper's Figs. 7-8, made fair and repeated over operators.

Every controller runs on the same operator input from the same initial state:

- the paper's back-and-forth motion along Y (the scenario's own operator), and
- ``n_humans`` seeded human-like operators (:class:`~bimanual.operator.HumanOperator`).

The controllers are the fuzzy one, fixed gains at its initial values ``Kp0, Kd0`` (the paper's
non-fuzzy controller), and the controls that tell its rules from its gain level. The fuzzy
gains are :math:`K_p = K_{p0} + \\Delta K^{max}_p\\, y` with :math:`y` the defuzzified output
of Table III on the saturated inputs, which never leaves :math:`[y_{min}, y_{max}]`
(:func:`bimanual.fuzzy.output_range.scheduler_range`: with centroid defuzzification about
[0.22, 0.86], so ``Kp0 + dKp_max`` is a gain it never reaches); likewise :math:`K_d`:

- fixed gains at the fuzzy controller's floor, :math:`K_{p0} + \\Delta K^{max}_p y_{min}`;
- fixed gains at its time-mean gains, measured on the calibration's *training* operators
  (never the evaluated ones): the same level without the rules;
- fixed gains at its maximum, :math:`K_{p0} + \\Delta K^{max}_p y_{max}`;
- the rule-free ``gain-schedule`` over the same range, :math:`K_{p0} + \\Delta K^{max}_p
  y_{min}` rising by :math:`\\Delta K^{max}_p (y_{max} - y_{min})`, with the fuzzy table's
  (calibrated) input scales.
"""

from __future__ import annotations

import functools
import multiprocessing as mp
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bimanual.control import get_controller
from bimanual.fuzzy.output_range import GainRange, gain_range
from bimanual.fuzzy.scheduler import load_rule_base
from bimanual.interrupts import die_with_parent
from bimanual.metrics import descriptors
from bimanual.operator import HumanOperator, Source
from bimanual.operator.reactive import ReactiveHuman
from bimanual.operator.synthetic import RAMP_S, START_STEP
from bimanual.scenario.loading import Scenario
from bimanual.sim.fuzzy_activity import zero_shares
from bimanual.sim.results import Results
from bimanual.sim.run import simulate

if TYPE_CHECKING:
    from bimanual.backends.mujoco.settings import MujocoTable

#: The plants a comparison runs on: the analytic model, or MuJoCo with the official iCub.
BACKENDS = ("analytic", "mujoco")

#: The compared controllers, in the report's order (the fuzzy one is the reference).
FUZZY, FIXED = "fuzzy", "fixed (Kp0, Kd0)"
FIXED_FLOOR = "fixed at the fuzzy floor"
FIXED_MEAN = "fixed at the fuzzy time-mean (training)"
FIXED_MAX = "fixed at the fuzzy maximum"
SCHEDULE = "gain schedule over the fuzzy range"
CONTROLLERS = (FUZZY, FIXED, FIXED_FLOOR, FIXED_MEAN, FIXED_MAX, SCHEDULE)
#: What each compared controller is, for the reports.
DESCRIPTIONS = {
    FUZZY: "PD + feed-forward, Kp0 + dKp_max y, y from Tables III/IV (the paper's)",
    FIXED: "PD + feed-forward at Kp0, Kd0 (the paper's non-fuzzy controller)",
    FIXED_FLOOR: "fixed Kp0 + dKp_max y_min, Kd0 + dKd_max y_min: the lowest fuzzy gains",
    FIXED_MEAN: "fixed at the fuzzy gains' time mean on the calibration's training operators",
    FIXED_MAX: "fixed Kp0 + dKp_max y_max, Kd0 + dKd_max y_max: the highest fuzzy gains",
    SCHEDULE: "gain-schedule from the fuzzy floor over its range, the fuzzy input scales",
}
PAPER_OPERATOR = "paper back-and-forth"


@dataclass(frozen=True)
class FuzzyControls:
    """What the controls of a scenario's fuzzy controller need: its range and mean gains.

    Attributes
    ----------
    range : GainRange
        The output range of each rule base (:func:`~bimanual.fuzzy.output_range
        .scheduler_range`).
    mean_kp, mean_kd : tuple of float or None
        Per joint, the fuzzy controller's gains averaged over time and over the training
        operators [N m/rad], [N m s/rad] (:func:`time_mean_gains`); None: not measured.
    training_operators : tuple of str
        The operators they were measured on.
    training_completed : int
        How many of those runs completed (the others are averaged over the time they ran).
    """

    range: GainRange
    mean_kp: tuple[float, ...] | None = None
    mean_kd: tuple[float, ...] | None = None
    training_operators: tuple[str, ...] = ()
    training_completed: int = 0

    def summary(self, base: Scenario) -> dict[str, Any]:
        """As JSON values: the range of y, the gains it spans in units of Kp0, Kd0."""
        gains, fuzzy = base.config.controller, base.config.controller.table("fuzzy")
        kp0, kd0 = np.asarray(gains.kp0_nm_per_rad), np.asarray(gains.kd0_nm_s_per_rad)

        def relative(y: float, d_max: Any, g0: Any) -> list[float]:
            return (1.0 + np.asarray(d_max) * y / g0).tolist()

        r = self.range
        out = {
            "y": r.as_dict(),
            "kp_floor_over_kp0": relative(r.dkp.y_min, fuzzy.dkp_max_nm_per_rad, kp0),
            "kp_max_over_kp0": relative(r.dkp.y_max, fuzzy.dkp_max_nm_per_rad, kp0),
            "kd_floor_over_kd0": relative(r.dkd.y_min, fuzzy.dkd_max_nm_s_per_rad, kd0),
            "kd_max_over_kd0": relative(r.dkd.y_max, fuzzy.dkd_max_nm_s_per_rad, kd0),
            "training_operators": list(self.training_operators),
            "training_completed": self.training_completed,
        }
        if self.mean_kp is not None and self.mean_kd is not None:
            out["mean_kp_over_kp0"] = (np.asarray(self.mean_kp) / kp0).tolist()
            out["mean_kd_over_kd0"] = (np.asarray(self.mean_kd) / kd0).tolist()
        return out


def fuzzy_range(base: Scenario) -> GainRange:
    """The output range of ``base``'s fuzzy rule bases with its defuzzification."""
    fuzzy = base.config.controller.table("fuzzy")
    return _range(fuzzy.dkp_fis, fuzzy.dkd_fis, fuzzy.defuzz)


@functools.lru_cache(maxsize=16)
def _range(dkp_fis: str, dkd_fis: str, defuzz: str) -> GainRange:
    """One search per rule bases and method in a process (~0.5 s each)."""
    return gain_range(load_rule_base(dkp_fis, defuzz), load_rule_base(dkd_fis, defuzz))


def _gains_at(base: Scenario, y_p: float, y_d: float) -> dict[str, Any]:
    """Overrides: fixed ``pd-ff`` gains ``Kp0 + dKp_max y_p``, ``Kd0 + dKd_max y_d``."""
    gains, fuzzy = base.config.controller, base.config.controller.table("fuzzy")
    return {
        "controller.name": "pd-ff",
        "controller.kp0_nm_per_rad": (
            np.asarray(gains.kp0_nm_per_rad) + y_p * np.asarray(fuzzy.dkp_max_nm_per_rad)
        ).tolist(),
        "controller.kd0_nm_s_per_rad": (
            np.asarray(gains.kd0_nm_s_per_rad) + y_d * np.asarray(fuzzy.dkd_max_nm_s_per_rad)
        ).tolist(),
    }


def _schedule_over_range(base: Scenario, r: GainRange) -> dict[str, Any]:
    """Overrides: ``gain-schedule`` from the fuzzy floor over the fuzzy range, its scales."""
    fuzzy = base.config.controller.table("fuzzy")
    return {
        **_gains_at(base, r.dkp.y_min, r.dkd.y_min),
        "controller.name": "gain-schedule",
        "controller.gain_schedule.e_scale_rad": list(fuzzy.e_scale_rad),
        "controller.gain_schedule.de_scale_rad_per_s": list(fuzzy.de_scale_rad_per_s),
        "controller.gain_schedule.dkp_max_nm_per_rad": (
            np.asarray(fuzzy.dkp_max_nm_per_rad) * (r.dkp.y_max - r.dkp.y_min)
        ).tolist(),
        "controller.gain_schedule.dkd_max_nm_s_per_rad": (
            np.asarray(fuzzy.dkd_max_nm_s_per_rad) * (r.dkd.y_max - r.dkd.y_min)
        ).tolist(),
    }


def controller_scenario(
    base: Scenario, label: str, controls: FuzzyControls | None = None
) -> Scenario:
    """``base`` with the compared controller ``label``.

    The controls are built from ``controls`` (default: the range of ``base``'s rule bases,
    computed here); the time-mean control needs ``controls`` with measured mean gains.
    """
    if label == FUZZY:
        return base.with_controller("fuzzy-pd-ff")
    if label == FIXED:
        return base.with_controller("pd-ff")
    if label not in CONTROLLERS:
        raise ValueError(f"unknown compared controller {label!r}")
    r = controls.range if controls is not None else fuzzy_range(base)
    if label == FIXED_FLOOR:
        return base.with_overrides(_gains_at(base, r.dkp.y_min, r.dkd.y_min))
    if label == FIXED_MAX:
        return base.with_overrides(_gains_at(base, r.dkp.y_max, r.dkd.y_max))
    if label == SCHEDULE:
        return base.with_overrides(_schedule_over_range(base, r))
    if controls is None or controls.mean_kp is None or controls.mean_kd is None:
        raise ValueError(f"{label!r} needs the fuzzy gains' time mean (time_mean_gains)")
    return base.with_overrides(
        {
            "controller.name": "pd-ff",
            "controller.kp0_nm_per_rad": list(controls.mean_kp),
            "controller.kd0_nm_s_per_rad": list(controls.mean_kd),
        }
    )


def run_on(scenario: Scenario, source: Source | None, engine: MujocoTable | None) -> Results:
    """One run of ``scenario`` on ``source``: on the analytic model if ``engine`` is None,
    else on MuJoCo with those engine settings (the world built here, in the calling process:
    a worker builds its own)."""
    if engine is None:
        return simulate(scenario, source)
    from bimanual.backends.mujoco.closed_loop import simulate_engine

    return simulate_engine(scenario, engine, source)


def warm_up(scenarios: Iterable[Scenario], engine: MujocoTable | None) -> None:
    """Load (or compile) the loop and every scenario's law once, in this process, before
    workers fork: 2 ms of each scenario on the chosen plant (refused there if it asks for
    what the plant does not model)."""
    for scenario in scenarios:
        if engine is not None:
            from bimanual.backends.mujoco.closed_loop import check_supported

            check_supported(scenario)
        run_on(scenario.with_overrides({"time.duration_s": 0.002}), None, engine)


def _mean_gains_of(
    job: tuple[Scenario, str, MujocoTable | None],
) -> tuple[NDArray[np.float64], bool]:
    """One training run of the fuzzy controller: its per-joint time-mean ``[kp, kd]``."""
    scenario, operator, engine = job
    results = run_on(scenario, operator_source(scenario, operator), engine)
    kp, kd = results["kp"][1:], results["kd"][1:]
    return np.concatenate([kp.mean(axis=0), kd.mean(axis=0)]), results.outcome == "completed"


def time_mean_gains(
    base: Scenario,
    seeds: Iterable[int],
    processes: int | None = None,
    engine: MujocoTable | None = None,
) -> FuzzyControls:
    """The fuzzy controller of ``base`` run on the operators ``human-<seed>``: its gains'
    time mean per joint, averaged over the runs (each over the ticks it ran), and its range.

    .. math:: \\bar K_{p,i} = \\frac{1}{R} \\sum_r \\frac{1}{T_r} \\sum_t K_{p,i}(t)

    ``seeds`` should be the calibration's training seeds, disjoint from the evaluated
    operators', so that no evaluated run informs the control. ``engine``: run them on
    MuJoCo with these settings (None: on the analytic model).
    """
    fuzzy = controller_scenario(base, FUZZY)
    operators = [f"human-{s}" for s in seeds]
    jobs = [(fuzzy, o, engine) for o in operators]
    n = min(processes or os.cpu_count() or 1, len(jobs))
    if n <= 1:
        done = [_mean_gains_of(j) for j in jobs]
    else:
        warm_up([fuzzy], engine)  # compile before the fork
        with mp.get_context("fork").Pool(n, initializer=die_with_parent) as pool:
            done = pool.map(_mean_gains_of, jobs)
    mean = np.mean([g for g, _ in done], axis=0)
    k = len(base.follower.joint_names)
    return FuzzyControls(
        fuzzy_range(base),
        tuple(mean[:k].tolist()),
        tuple(mean[k:].tolist()),
        tuple(operators),
        sum(ok for _, ok in done),
    )


#: The prefix of a reactive operator's label, ``reactive-human-<seed>``.
REACTIVE_PREFIX = "reactive-human-"


def human_operator(base: Scenario, seed: int) -> HumanOperator:
    """The seeded human-like operator ``human-<seed>`` for a run of ``base``.

    It lasts the scenario's duration and starts as the scenario's own operator does
    (``operator.start``, ``operator.ramp_s``): with the smooth start every operator of a
    comparison starts at rest, with the paper's step start every one starts at full speed.
    """
    table = base.config.operator
    start = getattr(table, "start", START_STEP)
    ramp_s = getattr(table, "ramp_s", RAMP_S)
    return _human(seed, base.config.time.duration_s, start, ramp_s)


@functools.lru_cache(maxsize=256)
def _human(seed: int, duration: float, start: str, ramp_s: float) -> HumanOperator:
    """One operator per parameters in a process: a sweep's points share their operators' drawn
    plans and evaluated positions (~0.2 ms a run to draw again, :func:`~bimanual.experiments
    .sweep.shared_source`)."""
    return HumanOperator(seed=seed, duration=duration, start=start, ramp_s=ramp_s)


def operator_source(base: Scenario, label: str) -> Source:
    """The operator called ``label``: the scenario's own, ``human-<seed>`` or
    ``reactive-human-<seed>`` (the same plan, held by an arm that feels the rendered force)."""
    if label == PAPER_OPERATOR:
        return base.operator
    if label.startswith(REACTIVE_PREFIX):
        plan = human_operator(base, int(label.removeprefix(REACTIVE_PREFIX)))
        return ReactiveHuman(
            seed=plan.seed, duration=plan.duration, start=plan.start, ramp_s=plan.ramp_s
        )
    return human_operator(base, int(label.removeprefix("human-")))


def human_labels(n_humans: int, reactive: bool = False) -> list[str]:
    """``human-1`` .. ``human-n``, or with ``reactive`` ``reactive-human-1`` .. ``-n`` (the
    same plans, each held by its seeded arm that feels the rendered force)."""
    prefix = REACTIVE_PREFIX if reactive else "human-"
    return [f"{prefix}{s}" for s in range(1, n_humans + 1)]


def operator_labels(n_humans: int, reactive: bool = False) -> list[str]:
    """The paper's operator first, then the seeded humans (:func:`human_labels`)."""
    return [PAPER_OPERATOR, *human_labels(n_humans, reactive)]


#: The human's side of a reactive operator's run (:data:`bimanual.metrics.descriptors
#: .HUMAN_EFFORT`), fields of its :class:`RunSummary` and columns after the others; a
#: scripted operator's run has none.
EFFORT_FIELDS: tuple[str, ...] = tuple(m.name for m in descriptors.HUMAN_EFFORT)
#: Their captions with the unit (the report's tables).
EFFORT_CAPTIONS: dict[str, str] = {m.name: m.caption_in("all") for m in descriptors.HUMAN_EFFORT}


def _effort(results: Results) -> dict[str, float]:
    """The human-effort metrics a reactive operator's run recorded (none for a scripted one)."""
    event = next((e for e in results.events if e["event"] == "reactive_operator"), None)
    return {} if event is None else {k: event[k] for k in EFFORT_FIELDS}


#: The headline metrics of a run (keys of :func:`bimanual.metrics.offline.run_metrics`) that
#: a :class:`RunSummary` carries, each as a field named by :func:`field_name`: every
#: descriptor's ``headline`` windows (:func:`bimanual.metrics.descriptors.headline`; the
#: steady window's distance error, 3-D hand-to-hand error, squeeze-force error, joint error
#: and effort, and the start-up window's largest distance error), kept up to date with the
#: registry.
HEADLINE_METRICS: Sequence[str] = descriptors.Live(lambda: [h.key for h in descriptors.headline()])
#: The :class:`RunSummary` fields of :data:`HEADLINE_METRICS`, in that order.
HEADLINE_FIELDS: Sequence[str] = descriptors.Live(lambda: [h.field for h in descriptors.headline()])
#: The paper's whole-run measures a :class:`RunSummary` carries first
#: (:data:`bimanual.metrics.descriptors.PAPER_MEASURES`).
PAPER_FIELDS = tuple(p.field for p in descriptors.PAPER_MEASURES)
#: The fields after the headline metrics, each None unless the run has it.
_TAIL = ("e_leaves_zero", "de_leaves_zero", "steady_distance_error_ramp_m", "max_palm_tilt_deg",
         "cause")  # fmt: skip


def field_name(metric: str) -> str:
    """The :class:`RunSummary` field of a headline metric: ``steady.x_m`` is ``steady_x_m``."""
    return metric.replace(".", "_")


@dataclass(frozen=True)
class RunSummary:
    """One (operator, variant) run: its outcome and the metrics the comparison tables show.

    Its metric fields come from the metric descriptors (:mod:`bimanual.metrics.descriptors`)
    and are read as attributes (``summary.steady_mean_abs_distance_error_m``); :meth:`columns`
    lists every field in order, :meth:`row` gives them as one flat row.

    Attributes
    ----------
    operator : str
        The operator's label (:func:`operator_source`).
    variant : str
        The compared variant's label: one of :data:`CONTROLLERS` in the paper's comparison,
        a user's label in ``bimanual compare``.
    outcome : str
        How the run ended (:data:`bimanual.sim.results.OUTCOMES`).
    values : mapping of str to float or None
        The metrics by field: the paper's whole-run measures (:data:`PAPER_FIELDS`:
        ``mean_abs_m``, ``var_m2``, ``max_abs_m``, ``rms_m`` of the distance error, the
        paper's Fig. 7 quantity, and ``joint_rms_rad``, the RMS over the follower's joints of
        each joint's RMS tracking error, Fig. 8), then :data:`HEADLINE_FIELDS` (the headline
        metrics, formulas in :mod:`bimanual.metrics.offline`); None where not finite, e.g.
        the steady window of a run that ended within its first second.
    wall_time_s : float
        Wall time of the simulation loop [s].
    e_leaves_zero, de_leaves_zero : float or None
        For a controller whose gains a fuzzy scheduler sets (one that reads
        ``[controller.fuzzy]``): the share of ticks in which its input |e|, |de| left the
        ZO set, averaged over the joints (:func:`bimanual.sim.fuzzy_activity.fuzzy_activity`);
        None for other controllers.
    steady_distance_error_ramp_m : float or None
        For a periodic operator (the paper's): the ramp of :math:`d` over the steady window
        with its oscillation at the operator's period fitted out [m]
        (:func:`bimanual.metrics.offline.distance_error_ramp`); None otherwise.
    max_palm_tilt_deg : float or None
        The largest tilt of either palm off the line to the other hand over the run [deg].
    cause : str or None
        Why a lost ball was lost (``hands_apart``, ``palm_tilt``: the event's ``cause``);
        None for every other outcome.
    """

    operator: str
    variant: str
    outcome: str
    values: Mapping[str, float | None]
    wall_time_s: float
    e_leaves_zero: float | None = None
    de_leaves_zero: float | None = None
    steady_distance_error_ramp_m: float | None = None
    max_palm_tilt_deg: float | None = None
    cause: str | None = None

    def __getattr__(self, name: str) -> float | None:
        """A metric field by name (``values[name]``)."""
        values = self.__dict__.get("values")
        if values is not None and name in EFFORT_FIELDS:  # None: a scripted operator's run
            return values.get(name)
        if values is None or name not in values:
            raise AttributeError(f"RunSummary has no field {name!r}")
        return values[name]

    @staticmethod
    def metric_fields() -> tuple[str, ...]:
        """The metric fields, in order: :data:`PAPER_FIELDS`, then :data:`HEADLINE_FIELDS`."""
        return (*PAPER_FIELDS, *HEADLINE_FIELDS)

    @classmethod
    def columns(cls, label: str = "variant") -> tuple[str, ...]:
        """Every field of :meth:`row`, in order (the variant's under ``label``)."""
        return (
            "operator", label, "outcome", *PAPER_FIELDS, "wall_time_s", *HEADLINE_FIELDS, *_TAIL,
        )  # fmt: skip

    @classmethod
    def from_row(cls, row: Mapping[str, Any], label: str = "variant") -> RunSummary:
        """The summary of a flat :meth:`row` (a missing metric or tail field is None)."""
        values = {k: row.get(k) for k in cls.metric_fields()}
        values.update({k: row[k] for k in EFFORT_FIELDS if k in row})  # a reactive run's
        return cls(
            row["operator"], row[label], row["outcome"], values, row["wall_time_s"],
            **{k: row.get(k) for k in _TAIL},
        )  # fmt: skip

    @classmethod
    def of(cls, operator: str, variant: str, results: Results) -> RunSummary:
        """The summary of ``results``, the run of ``variant`` on ``operator``."""
        metrics = results.metrics()
        values = {p.field: _paper_measure(metrics, p) for p in descriptors.PAPER_MEASURES}
        values.update({h.field: metrics["metrics"][h.key] for h in descriptors.headline()})
        values.update(_effort(results))
        return cls(
            operator,
            variant,
            results.outcome,
            values,
            results.wall_time_s,
            **_zero_shares(results),
            steady_distance_error_ramp_m=metrics["metrics"].get("steady.distance_error_ramp_m"),
            max_palm_tilt_deg=_largest(metrics["palm_tilt"].values()),
            cause=end_cause(results),
        )

    def row(self, label: str = "variant") -> dict[str, Any]:
        """The run as one flat row (``runs.csv``, ``summary.json``), the variant under ``label``.

        The paper's reproduction names its variants ``controller``: they are its controllers.
        """
        fields: dict[str, Any] = {
            "operator": self.operator,
            label: self.variant,
            "outcome": self.outcome,
        }
        fields.update({k: self.values.get(k) for k in PAPER_FIELDS})
        fields["wall_time_s"] = self.wall_time_s
        fields.update({k: self.values.get(k) for k in HEADLINE_FIELDS})
        fields.update({k: getattr(self, k) for k in _TAIL})
        fields.update({k: self.values[k] for k in EFFORT_FIELDS if k in self.values})
        return fields


def _paper_measure(metrics: Mapping[str, Any], measure: descriptors.PaperMeasure) -> Any:
    """A paper measure's value in ``Results.metrics()`` (the joints' RMS when ``pooled``)."""
    group, name = measure.key.split(".")
    value = metrics[group][name]
    if measure.pooled:
        return float(np.sqrt(np.mean(np.square(value))))
    return value


def caption(field: str) -> str:
    """What a report's table calls the :class:`RunSummary` metric ``field``, with its unit."""
    return EFFORT_CAPTIONS.get(field) or descriptors.caption(field)


def end_cause(results: Results) -> str | None:
    """The ``cause`` of the event that ended ``results`` (a lost ball's), None if none."""
    return next((e.get("cause") for e in results.events if e["event"] == results.outcome), None)


def _largest(values: Iterable[float | None]) -> float | None:
    """The largest of the finite values (None when there is none)."""
    finite = [v for v in values if v is not None]
    return max(finite) if finite else None


def _zero_shares(results: Results) -> dict[str, float | None]:
    """The joint-mean shares of ticks outside ZO of a fuzzy-scheduled run's inputs."""
    spec = get_controller(results.scenario.config.controller.name)
    if "fuzzy" not in spec.tables or results.data.shape[0] < 2:
        return {}
    e_share, de_share = zero_shares(results)
    return {"e_leaves_zero": float(np.mean(e_share)), "de_leaves_zero": float(np.mean(de_share))}


@dataclass
class PairedRuns:
    """Every run of a paired comparison, in job order (operators, then variants).

    Attributes
    ----------
    summaries : list of RunSummary
        One per (operator, variant).
    recordings : dict
        The full results of the kept operators' runs, by ``(operator, variant)``.
    """

    summaries: list[RunSummary]
    recordings: dict[tuple[str, str], Results]

    def recorded(self, operator: str) -> dict[str, Results]:
        """The kept runs of ``operator``, by variant (in the variants' order)."""
        return {v: r for (o, v), r in self.recordings.items() if o == operator}


@dataclass(frozen=True)
class _Jobs:
    """What every job of :func:`run_paired` needs: the variants' scenarios, what to keep."""

    variants: dict[str, Scenario]
    keep: frozenset[str]
    engine: MujocoTable | None = None  # None: the analytic model

    def run(self, job: tuple[str, str]) -> tuple[RunSummary, Results | None]:
        operator, variant = job
        scenario = self.variants[variant]
        results = run_on(scenario, operator_source(scenario, operator), self.engine)
        return RunSummary.of(operator, variant, results), (
            results if operator in self.keep else None
        )


#: A worker process's jobs, set once by the pool's initializer (:func:`_start_worker`).
_worker_jobs: _Jobs | None = None


def _start_worker(jobs: _Jobs) -> None:
    """The pool's initializer: hand the (forked, so not pickled) jobs to this worker."""
    global _worker_jobs
    _worker_jobs = jobs
    die_with_parent()


def _run_in_worker(job: tuple[str, str]) -> tuple[RunSummary, Results | None]:
    assert _worker_jobs is not None, "run by a pool started with _start_worker"
    return _worker_jobs.run(job)


def run_paired(
    variants: Mapping[str, Scenario],
    operators: Sequence[str],
    keep: Iterable[str] = (),
    processes: int | None = None,
    progress: Callable[[RunSummary], None] | None = None,
    engine: MujocoTable | None = None,
) -> PairedRuns:
    """Run every variant on every operator (labels of :func:`operator_source`), paired.

    A seeded human operator gives every variant the same input, and every variant starts
    from its own scenario's initial state (the same one unless a variant changes it).
    Recordings are kept for the ``keep`` operators. Runs are spread over ``processes`` worker
    processes (default: the CPU count), forked after the compiled loop and every variant's
    law are loaded, so that no worker compiles again; the pool's initializer gives each
    worker the scenarios.

    ``engine``: the runs are on MuJoCo with these settings (None: on the analytic model);
    each run builds its MuJoCo world in the worker that runs it (only the compiled loop is
    loaded before the fork), and its summary has the same fields as an analytic run's.
    """
    jobs = _Jobs(dict(variants), frozenset(keep), engine)
    order = [(o, variant) for o in operators for variant in jobs.variants]
    warm_up(jobs.variants.values(), engine)  # load (or compile) every law and the loop once
    n = processes or os.cpu_count() or 1
    out = PairedRuns([], {})

    def collect(done: tuple[RunSummary, Results | None]) -> None:
        summary, results = done
        out.summaries.append(summary)
        if results is not None:
            out.recordings[(summary.operator, summary.variant)] = results
        if progress:
            progress(summary)

    if n == 1:
        for job in order:
            collect(jobs.run(job))
        return out
    with mp.get_context("fork").Pool(n, initializer=_start_worker, initargs=(jobs,)) as pool:
        for done in pool.imap(_run_in_worker, order):
            collect(done)
    return out


def run_comparison(
    base: Scenario,
    n_humans: int,
    controls: FuzzyControls,
    keep: Iterable[str] = (PAPER_OPERATOR,),
    processes: int | None = None,
    progress: Callable[[RunSummary], None] | None = None,
    engine: MujocoTable | None = None,
    reactive: bool = False,
) -> PairedRuns:
    """Every compared controller (:data:`CONTROLLERS`) on the paper's and ``n_humans`` operators
    (with ``reactive``, ``reactive-human-N``), the controls made from ``controls``
    (:func:`time_mean_gains`); on MuJoCo with ``engine``'s settings if given
    (:func:`run_paired`)."""
    variants = {label: controller_scenario(base, label, controls) for label in CONTROLLERS}
    labels = operator_labels(n_humans, reactive)
    return run_paired(variants, labels, keep, processes, progress, engine)


def metric_values(
    summaries: Iterable[RunSummary], variants: Sequence[str], metric: str
) -> dict[str, dict[str, Any]]:
    """``metric`` of each run, ``values[variant][operator]``, for the ``variants`` given."""
    values: dict[str, dict[str, Any]] = {v: {} for v in variants}
    for s in summaries:
        if s.variant in values:
            values[s.variant][s.operator] = getattr(s, metric)
    return values


def outcome_values(
    summaries: Iterable[RunSummary], variants: Sequence[str]
) -> tuple[dict[str, dict[str, str]], dict[str, dict[str, str | None]]]:
    """How each run ended, ``outcomes[variant][operator]``, and the lost balls' ``causes``
    alike, for the ``variants`` given (as :func:`metric_values` gives a metric)."""
    outcomes: dict[str, dict[str, str]] = {v: {} for v in variants}
    causes: dict[str, dict[str, str | None]] = {v: {} for v in variants}
    for s in summaries:
        if s.variant in outcomes:
            outcomes[s.variant][s.operator] = s.outcome
            causes[s.variant][s.operator] = s.cause
    return outcomes, causes
