r"""Calibrate the fuzzy inputs' scales to the errors the controller actually sees.

The scheduler maps a joint's :math:`|e_i|` onto the rule bases' input universe ``[0, 1]`` as
:math:`x = \min(|e_i| / s_i, 1)` (likewise :math:`|\dot e_i|` with :math:`s^{de}_i`), where
the four sets ZO, S, M, L are Gaussians centred at 0, 1/3, 2/3 and 1. The scale is the
:math:`|e_i|` that *is* "large". With the paper scenario's scales (0.02 rad, 0.2 rad/s) the
steady errors, ~1e-5 rad, map below :math:`x = 0.001`, so the inputs never leave ZO and the
rules act as a constant gain offset.

:func:`calibrate` runs a baseline controller (``pd-ff`` at :math:`K_{p0}, K_{d0}` by default)
on seeded human-like *training* operators and sets, per joint,

.. math:: s_i = \max\big(P_p(|e_i|), s_{min}\big), \qquad
          s^{de}_i = \max\big(P_p(|\dot e_i|), s^{de}_{min}\big)

with :math:`P_p` the ``p``-th percentile over the pooled ticks of all training runs (numpy's
linear interpolation) of the inputs the law saw (:func:`bimanual.sim.fuzzy_activity.
scheduler_inputs`). So a tick's input sits at L's centre (:math:`x = 1`) when its error is
the ``p``-th percentile, and :math:`100 - p` per cent of the training ticks saturate there; it
leaves ZO (:math:`x > 1/6`, where ZO and S cross) when its error exceeds :math:`P_p / 6`; S and
M cross at :math:`x = 1/2`, M and L at :math:`x = 5/6`.

Default percentile: **90** (:data:`DEFAULT_PERCENTILE`). On the paper scenario with 20
training operators (seeds 1000-1019, 20 s, ``pd-ff``), the share of ticks whose largest
membership is ZO / S / M / L was, for |e| and |de|:

========  =======================  =======================  ==========
p         |e|                      |de|                     saturated
========  =======================  =======================  ==========
75        16 / 29 / 22 / 33 %      15 / 28 / 23 / 34 %      25 %
90        25 / 39 / 21 / 15 %      21 / 37 / 25 / 17 %      10 %
95        32 / 43 / 16 /  8 %      25 / 42 / 23 / 10 %       5 %
99        51 / 41 /  7 /  2 %      32 / 47 / 17 /  3 %       1 %
100       90 / 10 /  0 /  0 %      79 / 20 /  1 /  0 %       0 %
========  =======================  =======================  ==========

At 90 every set is the dominant one in at least 15 % of the ticks (the inputs use the whole
universe) while only 10 % of the ticks saturate (lose their resolution at the top); 95 and 99
leave L to 2-10 % of the ticks, 75 saturates a quarter of them, and the maximum (100) is set
by the start transient, ~10x the typical error, and puts the inputs back in ZO: the issue's
problem again.

Training seeds. The project's evaluation operators are ``human-1`` .. ``human-N`` (seeds
1..N: ``bimanual reproduce`` and ``bimanual compare`` use N = 10 by default), so training
operators must use other seeds: :data:`EVALUATION_SEEDS` reserves 1..999, and
:func:`calibrate` refuses any overlap; 1000 onwards is the training range.

Runs are serial: one 20 s run takes ~0.1 s once the loop is compiled (20 runs in 2.7 s,
measured), less than a process pool costs to start.

**The task space** (``fuzzy-grasp``, :func:`calibrate_task`): the same rule on the four
inputs the task-space scheduler judges, the sizes of the palm's position error, orientation
error, and their rates,

.. math:: s_c = \max\big(P_p(\epsilon_c), s_{c,min}\big), \qquad
          \epsilon = (\lVert e_v \rVert, \lVert e_o \rVert, \lVert \dot e_v \rVert,
          \lVert \omega \rVert)

pooled over the training runs of ``fuzzy-grasp`` with its scale box fixed at
:math:`\kappa = \delta = 1` (the fixed-gain law: ``grasp-impedance`` bit for bit). The inputs
each tick's law saw are its recorded ``estimate`` (rows 1.., the memory after each tick's law).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
import tomlkit
from numpy.typing import NDArray
from tomlkit.items import Table

from bimanual.errors import InputError
from bimanual.experiments.comparison import human_operator
from bimanual.fuzzy.activity import leaves_zero, universe_inputs
from bimanual.fuzzy.scheduler import load_rule_base
from bimanual.fuzzy.system import Variable
from bimanual.interrupts import die_with_parent
from bimanual.scenario.loading import Scenario
from bimanual.scenario.tables import EXTENDS
from bimanual.sim.fuzzy_activity import scheduler_inputs, scheduler_systems
from bimanual.sim.run import simulate

_T = TypeVar("_T")

#: The percentile of |e| and |de| that becomes the scale (module docstring: why 90).
DEFAULT_PERCENTILE = 90.0
#: Seeds of the evaluation operators ``human-1`` ... (reserved: never used for training).
EVALUATION_SEEDS = range(1, 1000)
#: Default training operators: 10 seeds outside :data:`EVALUATION_SEEDS` (200,000 ticks of
#: 20 s runs; with 20 seeds the scales moved by 1-8% per joint, their ZO shares by < 1%).
DEFAULT_TRAINING_SEEDS = range(1000, 1010)
#: The baseline controller the training runs use (fixed gains Kp0, Kd0).
BASELINE = "pd-ff"
#: Floors of the scales [rad], [rad/s]: 1/100 of the smallest scales the human operators give
#: on the paper scenario (~1e-4 rad, ~4e-3 rad/s; the ratio of the paper's own scales, 10/s,
#: for the rate). They bind only for a joint that barely moves: the scale stays > 0 (the
#: scheduler refuses 0) and sub-micro-radian residue is judged ZO.
E_FLOOR_RAD = 1e-6
DE_FLOOR_RAD_S = 1e-5
#: Significant digits of the scales written into a scenario file.
DIGITS = 3
#: The ``[controller]`` sub-tables whose ``e_scale_rad``, ``de_scale_rad_per_s`` judge the
#: errors the calibration measures: the fuzzy scheduler's and the gain schedule's (which shares
#: the fuzzy table's scales and ranges, so that comparing the two takes away only the rules).
SCALE_TABLES = ("fuzzy", "gain_schedule")
#: The task-space scheduler (:mod:`bimanual.control.fuzzy_grasp`) and its table.
TASK_CONTROLLER = "fuzzy-grasp"
TASK_TABLE = "fuzzy_grasp"
#: Its four input scales' keys, in the order of its recorded ``estimate``: |e_v|, |e_o|,
#: |de_v|, |omega|.
TASK_SCALE_KEYS = (
    "position_e_scale_m",
    "orientation_e_scale_rad",
    "position_de_scale_m_per_s",
    "orientation_de_scale_rad_per_s",
)
#: Their floors [m, rad, m/s, rad/s]: ~1/100 of the scales the training operators give on the
#: paper scenario (3e-4 m, 1.2e-2 rad, 3.5e-3 m/s, 0.12 rad/s), as the joint floors are.
TASK_FLOORS = (3e-6, 1e-4, 3e-5, 1e-3)
#: The scale box that makes fuzzy-grasp its fixed-gain law (kappa = delta = 1).
_FIXED_BOX = {f"controller.{TASK_TABLE}.{k}_scale_{m}": 1.0
              for k in ("stiffness", "damping") for m in ("min", "max")}  # fmt: skip
#: The comment on each of :data:`SCALE_TABLES` in a calibrated file.
_TABLE_NOTES = {
    "fuzzy": "the scheduler's inputs: |e| / e_scale, |de| / de_scale onto the rules' [0, 1]",
    "gain_schedule": "the fuzzy table's scales, so that only the rules are taken away",
}


@dataclass(frozen=True)
class Calibration:
    """Calibrated scales and how they were obtained.

    Attributes
    ----------
    percentile : float
        The percentile ``p`` in (0, 100].
    training_seeds : tuple of int
        The training operators' seeds (``human-<seed>``).
    baseline : str
        The controller of the training runs.
    duration_s : float
        Length of each training run [s].
    e_scale_rad, de_scale_rad_s : ndarray (7,)
        The scales (module docstring), floors applied.
    e_floored, de_floored : ndarray of bool (7,)
        Joints whose percentile fell below the floor.
    n_ticks : int
        Pooled training ticks.
    e_leaves_zero, de_leaves_zero : ndarray (7,)
        Share of the training ticks in which |e|, |de| leave ZO under these scales.
    outcomes : tuple of str
        Each training run's outcome.
    """

    percentile: float
    training_seeds: tuple[int, ...]
    baseline: str
    duration_s: float
    e_scale_rad: NDArray[np.float64]
    de_scale_rad_s: NDArray[np.float64]
    e_floored: NDArray[np.bool_]
    de_floored: NDArray[np.bool_]
    n_ticks: int
    e_leaves_zero: NDArray[np.float64]
    de_leaves_zero: NDArray[np.float64]
    outcomes: tuple[str, ...]

    def rounded(self) -> tuple[list[float], list[float]]:
        """The scales rounded to :data:`DIGITS` significant digits (what a file holds)."""
        return _round(self.e_scale_rad), _round(self.de_scale_rad_s)

    def overrides(self) -> dict[str, Any]:
        """The rounded scales as ``Scenario.with_overrides`` keys, in every table that judges
        the same errors (:data:`SCALE_TABLES`)."""
        e, de = self.rounded()
        out: dict[str, Any] = {}
        for key in SCALE_TABLES:
            out[f"controller.{key}.e_scale_rad"] = e
            out[f"controller.{key}.de_scale_rad_per_s"] = de
        return out

    def how(self, signal: str = "|e| and |de|") -> str:
        """How the scales of ``signal`` were calibrated, in one line (the file's comments)."""
        return (
            f"calibrated: {self.percentile:g}th percentile of {signal} per joint, "
            f"{self.baseline} at Kp0/Kd0, human operators seeds "
            f"{format_seeds(self.training_seeds)}, {self.duration_s:g} s each"
        )

    #: What a calibrated file's ``name`` and ``description`` add to the base's.
    suffix: ClassVar[str] = "-calibrated"
    what: ClassVar[str] = "calibrated input scales"
    note: ClassVar[str] = "input scales calibrated"

    def tables(self, scenario: Scenario) -> dict[str, Table]:
        """The ``[controller.<key>]`` tables a calibrated file holds (:data:`SCALE_TABLES`)."""
        return {key: _scales_table(key, self, scenario) for key in SCALE_TABLES}


@dataclass(frozen=True)
class TaskCalibration:
    """Calibrated input scales of the task-space scheduler (``fuzzy-grasp``).

    Attributes
    ----------
    percentile : float
        The percentile ``p`` in (0, 100].
    training_seeds : tuple of int
        The training operators' seeds (``human-<seed>``).
    duration_s : float
        Length of each training run [s].
    scales : ndarray (4,)
        ``position_e_scale_m``, ``orientation_e_scale_rad``, ``position_de_scale_m_per_s``,
        ``orientation_de_scale_rad_per_s`` (:data:`TASK_SCALE_KEYS`), floors applied.
    floored : ndarray of bool (4,)
        Inputs whose percentile fell below the floor.
    n_ticks : int
        Pooled training ticks.
    leaves_zero : ndarray (4,)
        Share of the training ticks in which each input leaves ZO under these scales.
    outcomes : tuple of str
        Each training run's outcome.
    """

    percentile: float
    training_seeds: tuple[int, ...]
    duration_s: float
    scales: NDArray[np.float64]
    floored: NDArray[np.bool_]
    n_ticks: int
    leaves_zero: NDArray[np.float64]
    outcomes: tuple[str, ...]

    def rounded(self) -> list[float]:
        """The scales rounded to :data:`DIGITS` significant digits (what a file holds)."""
        return _round(self.scales)

    def overrides(self) -> dict[str, Any]:
        """The rounded scales as ``Scenario.with_overrides`` keys."""
        keys = (f"controller.{TASK_TABLE}.{key}" for key in TASK_SCALE_KEYS)
        return dict(zip(keys, self.rounded(), strict=True))

    def how(self, signal: str = "the four inputs") -> str:
        """How the scale of ``signal`` was calibrated, in one line (the file's comments)."""
        return (
            f"calibrated: {self.percentile:g}th percentile of {signal}, {TASK_CONTROLLER} at "
            f"kappa = delta = 1, human operators seeds {format_seeds(self.training_seeds)}, "
            f"{self.duration_s:g} s each"
        )

    suffix: ClassVar[str] = "-grasp-calibrated"
    what: ClassVar[str] = "fuzzy-grasp's calibrated input scales"
    note: ClassVar[str] = "fuzzy-grasp's input scales calibrated"

    def tables(self, scenario: Scenario) -> dict[str, Table]:
        """The ``[controller.fuzzy_grasp]`` table of a calibrated file: the four scales."""
        table = tomlkit.table()
        table.comment("the task-space scheduler's inputs: |e| / scale onto the rules' [0, 1]")
        for key, value, signal in zip(TASK_SCALE_KEYS, self.rounded(), _TASK_SIGNALS, strict=True):
            table[key] = tomlkit.item(value).comment(self.how(signal))
        return {TASK_TABLE: table}


#: What each of :data:`TASK_SCALE_KEYS` scales, for the file's comments.
_TASK_SIGNALS = ("|x_d - x|", "|e_o|", "|v_d - v|", "|omega|")


def _round(values: NDArray[np.float64]) -> list[float]:
    return [float(f"{v:.{DIGITS}g}") for v in values]


def check_seeds(training: Iterable[int], evaluation: Iterable[int] = EVALUATION_SEEDS) -> None:
    """Refuse an empty training set or one that shares a seed with the evaluation operators."""
    seeds = set(training)
    if not seeds:
        raise InputError("calibration needs at least one training seed")
    shared = sorted(seeds & set(evaluation))
    if shared:
        raise InputError(
            f"training seeds {format_seeds(shared)} are evaluation operators' seeds: "
            "use seeds disjoint from them (1000 onwards)"
        )


def check_percentile(percentile: float) -> None:
    """Refuse a percentile outside (0, 100]."""
    if not 0.0 < percentile <= 100.0:
        raise InputError(f"percentile must be in (0, 100], got {percentile:g}")


def parse_seeds(text: str) -> tuple[int, ...]:
    """``"1000-1019"``, ``"1000,1003"`` or a mix (``"1000-1004,1010"``) as sorted seeds."""
    seeds: set[int] = set()
    for part in text.split(","):
        lo, sep, hi = part.strip().partition("-")
        try:
            first, last = int(lo), int(hi) if sep else int(lo)
        except ValueError:
            raise InputError(f"seeds: expected N, N-M or a comma list, got {text!r}") from None
        if last < first:
            raise InputError(f"seeds: range {part.strip()!r} runs backwards")
        seeds.update(range(first, last + 1))
    return tuple(sorted(seeds))


def format_seeds(seeds: Iterable[int]) -> str:
    """Seeds as compact ranges: ``(1000, 1001, 1002, 1005)`` -> ``"1000-1002,1005"``."""
    runs: list[list[int]] = []
    for s in sorted(set(seeds)):
        if runs and s == runs[-1][1] + 1:
            runs[-1][1] = s
        else:
            runs.append([s, s])
    return ",".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def training_inputs(
    scenario: Scenario, seeds: Sequence[int], baseline: str = BASELINE, processes: int = 1
) -> tuple[NDArray[np.float64], NDArray[np.float64], tuple[str, ...]]:
    """Pooled |e| [rad] and |de| [rad/s] the law saw, (n_ticks, 7), and the runs' outcomes.

    With ``processes`` > 1 the training runs are spread over forked worker processes (the
    compiled loop is loaded first, so no worker compiles); the result is the same, in the
    seeds' order.
    """
    base = scenario.with_controller(baseline)
    done = _run_all(partial(_training_run, base), base, seeds, processes)
    e_all, de_all, outcomes = zip(*done, strict=True)
    return np.concatenate(e_all), np.concatenate(de_all), tuple(outcomes)


def _run_all(
    run: Callable[[int], _T], base: Scenario, seeds: Sequence[int], processes: int
) -> list[_T]:
    """``run(seed)`` for each seed, in order; forked over ``processes`` workers if > 1."""
    if processes > 1 and len(seeds) > 1:
        simulate(base.with_overrides({"time.duration_s": 0.002}))  # load the loop, then fork
        with mp.get_context("fork").Pool(processes, initializer=die_with_parent) as pool:
            return pool.map(run, seeds)
    return [run(seed) for seed in seeds]


def _training_run(
    base: Scenario, seed: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
    """|e|, |de| the law saw on the training operator ``human-<seed>``, and the outcome."""
    results = simulate(base, human_operator(base, seed))
    e, de = scheduler_inputs(results)
    return np.abs(e), np.abs(de), results.outcome


def calibrate(
    scenario: Scenario,
    training_seeds: Iterable[int] = DEFAULT_TRAINING_SEEDS,
    percentile: float = DEFAULT_PERCENTILE,
    *,
    baseline: str = BASELINE,
    evaluation_seeds: Iterable[int] = EVALUATION_SEEDS,
    e_floor_rad: float = E_FLOOR_RAD,
    de_floor_rad_s: float = DE_FLOOR_RAD_S,
    processes: int = 1,
) -> Calibration:
    """Per-joint ``e_scale_rad``, ``de_scale_rad_per_s`` at ``percentile`` of the training inputs.

    Parameters
    ----------
    scenario : Scenario
        The scenario to calibrate (its duration is each training run's; its
        ``[controller.fuzzy]`` table gives the rule bases whose ZO the shares test).
    training_seeds : iterable of int
        Seeds of the training operators ``human-<seed>``, disjoint from ``evaluation_seeds``.
    percentile : float
        ``p`` in (0, 100] (module docstring).
    baseline : str
        The registered controller of the training runs.
    evaluation_seeds : iterable of int
        Seeds reserved for evaluation.
    e_floor_rad, de_floor_rad_s : float
        Smallest scales (> 0).
    processes : int
        Worker processes for the training runs (1: in this process).

    Returns
    -------
    Calibration

    Raises
    ------
    InputError
        For overlapping or no seeds, or a percentile outside (0, 100].
    """
    seeds = tuple(sorted(set(training_seeds)))
    check_seeds(seeds, evaluation_seeds)
    check_percentile(percentile)
    abs_e, abs_de, outcomes = training_inputs(scenario, seeds, baseline, processes)
    e_p = np.percentile(abs_e, percentile, axis=0)
    de_p = np.percentile(abs_de, percentile, axis=0)
    e_scale, de_scale = np.maximum(e_p, e_floor_rad), np.maximum(de_p, de_floor_rad_s)
    fuzzy = scenario.config.controller.table("fuzzy")
    inputs = scheduler_systems(fuzzy)["dkp"].inputs
    return Calibration(
        percentile=float(percentile),
        training_seeds=seeds,
        baseline=baseline,
        duration_s=scenario.config.time.duration_s,
        e_scale_rad=e_scale,
        de_scale_rad_s=de_scale,
        e_floored=e_p < e_floor_rad,
        de_floored=de_p < de_floor_rad_s,
        n_ticks=int(abs_e.shape[0]),
        e_leaves_zero=_share_out(inputs[0], abs_e, e_scale),
        de_leaves_zero=_share_out(inputs[1], abs_de, de_scale),
        outcomes=outcomes,
    )


def task_training_inputs(
    scenario: Scenario, seeds: Sequence[int], processes: int = 1
) -> tuple[NDArray[np.float64], tuple[str, ...]]:
    r"""Pooled inputs the task-space law saw, (n_ticks, 4) in :data:`TASK_SCALE_KEYS`' order,
    on ``fuzzy-grasp`` at :math:`\kappa = \delta = 1`, and the runs' outcomes."""
    base = scenario.with_overrides({"controller.name": TASK_CONTROLLER, **_FIXED_BOX})
    done = _run_all(partial(_task_training_run, base), base, seeds, processes)
    inputs, outcomes = zip(*done, strict=True)
    return np.concatenate(inputs), tuple(outcomes)


def _task_training_run(base: Scenario, seed: int) -> tuple[NDArray[np.float64], str]:
    """The four inputs the law saw on ``human-<seed>`` (``estimate``'s rows 1..), the outcome."""
    results = simulate(base, human_operator(base, seed))
    return np.ascontiguousarray(results["estimate"][1:]), results.outcome


def calibrate_task(
    scenario: Scenario,
    training_seeds: Iterable[int] = DEFAULT_TRAINING_SEEDS,
    percentile: float = DEFAULT_PERCENTILE,
    *,
    evaluation_seeds: Iterable[int] = EVALUATION_SEEDS,
    floors: Sequence[float] = TASK_FLOORS,
    processes: int = 1,
) -> TaskCalibration:
    r"""The four input scales of ``fuzzy-grasp`` at ``percentile`` of the training inputs.

    .. math:: s_c = \max\big(P_p(\epsilon_c), s_{c,min}\big)

    Parameters
    ----------
    scenario : Scenario
        The scenario to calibrate (its duration is each training run's; its
        ``[controller.fuzzy_grasp]`` table gives the rule bases whose ZO the shares test).
    training_seeds : iterable of int
        Seeds of the training operators, disjoint from ``evaluation_seeds``.
    percentile : float
        ``p`` in (0, 100].
    evaluation_seeds : iterable of int
        Seeds reserved for evaluation.
    floors : sequence of 4 float
        Smallest scales (> 0), in :data:`TASK_SCALE_KEYS`' order.
    processes : int
        Worker processes for the training runs (1: in this process).

    Raises
    ------
    InputError
        For overlapping or no seeds, a percentile outside (0, 100], or a scenario without a
        ``[controller.fuzzy_grasp]`` table.
    """
    seeds = tuple(sorted(set(training_seeds)))
    check_seeds(seeds, evaluation_seeds)
    check_percentile(percentile)
    table = scenario.config.controller.table(TASK_TABLE)
    if table is None:
        raise InputError(f"{scenario.source}: the task-space calibration needs a "
                         f"[controller.{TASK_TABLE}] table")  # fmt: skip
    x, outcomes = task_training_inputs(scenario, seeds, processes)
    p = np.percentile(x, percentile, axis=0)
    scales = np.maximum(p, np.asarray(floors, dtype=np.float64))
    inputs = load_rule_base(table.dkp_fis, table.defuzz).inputs
    half = len(TASK_SCALE_KEYS) // 2  # the errors, then their rates
    return TaskCalibration(
        percentile=float(percentile),
        training_seeds=seeds,
        duration_s=scenario.config.time.duration_s,
        scales=scales,
        floored=p < np.asarray(floors),
        n_ticks=int(x.shape[0]),
        leaves_zero=np.concatenate(
            [
                _share_out(inputs[0], x[:, :half], scales[:half]),
                _share_out(inputs[1], x[:, half:], scales[half:]),
            ]
        ),
        outcomes=outcomes,
    )


def _share_out(
    variable: Variable, values: NDArray[np.float64], scale: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Per joint, the share of ticks in which ``values`` leave ZO under ``scale``."""
    out = leaves_zero(variable, universe_inputs(values, scale, variable.range))
    share: NDArray[np.float64] = np.mean(out, axis=0)
    return share


def calibrated_toml(
    base: Path,
    out: Path,
    calibration: Calibration | TaskCalibration,
    scenario: Scenario,
    header: Sequence[str] = (),
) -> str:
    """A scenario file that ``extends`` ``base`` and holds only the calibrated scales.

    Written to ``out``: ``extends`` is ``base``'s path relative to ``out``'s folder; ``name``
    gets a ``-calibrated`` suffix (``-grasp-calibrated`` for a :class:`TaskCalibration`) and
    ``description`` a note; every table that judges the same
    errors gets the scales (:data:`SCALE_TABLES`: the fuzzy table's and the gain schedule's),
    rounded to :data:`DIGITS` significant digits, each with a comment saying how they were
    calibrated. A gain schedule that ``base`` lacks is written whole, with the fuzzy table's
    ranges ``dkp_max_nm_per_rad``, ``dkd_max_nm_s_per_rad`` (it shares them). A
    :class:`TaskCalibration` writes ``[controller.fuzzy_grasp]``'s four scales instead.
    ``header`` lines go on top as comments.

    Parameters
    ----------
    base, out : Path
        The calibrated scenario file and the file to write.
    calibration : Calibration or TaskCalibration
        The scales.
    scenario : Scenario
        ``base`` loaded (its resolved name, description and controller tables).
    header : sequence of str
        Comment lines for the top of the file ("" for an empty comment line).
    """
    doc = tomlkit.document()
    for line in header:
        doc.add(tomlkit.comment(line) if line else tomlkit.nl())
    relative = Path(os.path.relpath(base.resolve(), out.resolve().parent)).as_posix()
    doc[EXTENDS] = tomlkit.item(relative).comment("relative to this file")
    name, description = scenario.config.name, scenario.config.description
    doc["name"] = tomlkit.item(f"{name}{calibration.suffix}").comment(
        f"{name} with {calibration.what}"
    )
    doc["description"] = f"{description}; {calibration.note}"
    controller = tomlkit.table(is_super_table=True)
    for key, table in calibration.tables(scenario).items():
        controller[key] = table
    doc["controller"] = controller
    return tomlkit.dumps(doc)


def _scales_table(key: str, calibration: Calibration, scenario: Scenario) -> Table:
    """``[controller.<key>]`` with the calibrated scales (and the fuzzy table's ranges for a
    gain schedule the scenario lacks)."""
    e, de = calibration.rounded()
    table = tomlkit.table()
    table.comment(_TABLE_NOTES[key])
    table["e_scale_rad"] = tomlkit.item(e).comment(calibration.how("|e|"))
    table["de_scale_rad_per_s"] = tomlkit.item(de).comment(calibration.how("|de|"))
    if key != "fuzzy" and scenario.config.controller.table(key) is None:
        fuzzy = scenario.config.controller.table("fuzzy")
        table["dkp_max_nm_per_rad"] = tomlkit.item(list(fuzzy.dkp_max_nm_per_rad)).comment(
            "the fuzzy table's"
        )
        table["dkd_max_nm_s_per_rad"] = tomlkit.item(list(fuzzy.dkd_max_nm_s_per_rad)).comment(
            "the fuzzy table's"
        )
    return table
