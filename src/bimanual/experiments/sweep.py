"""Sweeps: a grid or seeded random draw over scenario keys, each point over operators.

A sweep file (``configs/sweeps/*.toml``) names the base scenario, the operators, fixed
overrides and the swept parameters (:class:`~bimanual.experiments.space.Param`)::

    name = "pd-ff gains"
    scenario = "../paper.toml"        # relative to the sweep file
    seed = 1
    mode = "grid"                     # or "random", with draws = N
    operators = ["paper", "human-1..4"]
    [set]
    "controller.name" = "pd-ff"
    "time.duration_s" = 2.0
    [[param]]
    key = "controller.kp0_nm_per_rad"
    scale = true
    low = 0.5
    high = 4.0
    num = 5
    log = true

Reproducibility: point ``i`` of a random sweep is drawn from a generator seeded by
``(seed, i)``, and every run of point ``i`` gets the scenario seed drawn from the same pair
(:func:`run_seed`), so that a run's result depends on the sweep's seed and its point's
index only: not on the number of workers, the batches or the order they finish in. The
operators are the same for every point (a seeded ``human-N`` is the same motion anywhere),
so points are paired on them. A run that fails (an invalid point, a diverged or otherwise
failed simulation) is a row with its outcome, never the sweep's end.

On MuJoCo (:attr:`Sweep.engine`, ``sweep --backend mujoco``) every run is the engine's
(:class:`EngineRuns`), its row of the same columns.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
import time
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds
from pydantic import Field, model_validator

from bimanual.errors import InputError
from bimanual.experiments import cluster
from bimanual.experiments import comparison as cmp
from bimanual.experiments.space import (
    Param,
    check_params,
    expand_operators,
    overrides_of,
    source_label,
)
from bimanual.metrics.offline import METRIC_NAMES, RAMP_NAMES, WINDOWS
from bimanual.operator import Source
from bimanual.report import sweep_figures
from bimanual.report.stats import outcome_counts
from bimanual.resources import check_count
from bimanual.scenario.loading import Scenario, load_scenario
from bimanual.scenario.overrides import PAPER_SCENARIO
from bimanual.sim.run import ScenarioRuns, simulate
from bimanual.tick.step import N_COLUMNS
from bimanual.validation import Integer, KeyedError, StrictModel, Text, read_toml, validate

if TYPE_CHECKING:
    from bimanual.backends.mujoco.settings import MujocoTable
    from bimanual.sim.results import Results

#: Every metric column of a run's row: :data:`~bimanual.metrics.offline.METRIC_NAMES` and the
#: ramp of each window (the scenario's periodic operator only; null for the others).
METRIC_COLUMNS = (*METRIC_NAMES, *(f"{w}.{r}" for w in WINDOWS for r in RAMP_NAMES))
#: What one run takes in memory until the dataset is written [bytes]: its row (a dict of
#: ~180 floats and strings, ~11 kB by sys.getsizeof), its job and its share of the table.
RUN_BYTES = 13e3
#: The columns of a run's row that are not a parameter's: a parameter may not take their name.
ROW_COLUMNS = (
    "point", "operator", "seed", "controller", "outcome", "cause", "error", "duration_s",
    *METRIC_COLUMNS,
)  # fmt: skip
#: The outcome of a point the scenario refuses, and of a run that raised.
INVALID, FAILED = "invalid", "failed"


class PlotTable(StrictModel):
    """``[plot]``: the figure of a sweep, a metric against one or two swept parameters."""

    metric: Text = Field(description="[-] a metric column, e.g. steady.mean_abs_distance_error_m")
    x: Text | None = Field(None, description="[-] the parameter on x (default: the first)")
    y: Text | None = Field(None, description="[-] a second one: a heat map (default: the second)")


class SweepSpec(StrictModel):
    """A sweep file."""

    name: Text = Field(description="[-] the sweep's name")
    description: Text = Field("", description="[-] what it asks")
    scenario: Text | None = Field(None, description="[-] base scenario, relative to this file")
    seed: Integer = Field(ge=0, description="[-] seeds the draws and every run")
    mode: Literal["grid", "random"] = Field(description="[-] every combination, or draws")
    draws: Integer | None = Field(None, ge=1, description="[-] random points (mode = random)")
    operators: list[Text] = Field(min_length=1, description="[-] 'paper', 'human-N', 'human-A..B'")
    set: dict[str, Any] = Field({}, description="[-] overrides of every point, dotted keys")
    param: list[Param] = Field(min_length=1, description="the swept parameters")
    plot: PlotTable | None = Field(None, description="the sweep's figure")

    @model_validator(mode="after")
    def _draws_for_random(self) -> SweepSpec:
        if self.mode == "random" and self.draws is None:
            raise KeyedError("draws", 'missing: mode = "random" needs draws')
        if self.mode == "grid" and self.draws is not None:
            raise KeyedError("draws", 'only for mode = "random"')
        return self


@dataclass(frozen=True)
class Sweep:
    """A checked sweep: its file, base scenario (with ``[set]``), operators and points."""

    spec: SweepSpec
    source: str
    base: Scenario
    operators: tuple[str, ...]
    points: tuple[dict[str, Any], ...]
    engine: MujocoTable | None = None  # the runs' plant: MuJoCo with these settings, or None

    @property
    def backend(self) -> str:
        """The runs' plant: ``"analytic"`` or ``"mujoco"``."""
        return "analytic" if self.engine is None else "mujoco"

    @property
    def n_runs(self) -> int:
        """Runs in the sweep: points times operators."""
        return len(self.points) * len(self.operators)

    def jobs(self) -> list[Job]:
        """Every run, point by point, each point's operators in the file's order."""
        params = self.spec.param
        out = []
        for i, point in enumerate(self.points):
            try:
                overrides: dict[str, Any] | str = overrides_of(self.base, params, point)
            except InputError as exc:
                overrides = str(exc)
            seed = run_seed(self.spec.seed, i)
            out += [Job(i, point, overrides, o, seed) for o in self.operators]
        return out


@dataclass(frozen=True)
class Job:
    """One run of a sweep: the point, its overrides (or why it has none), the operator."""

    point: int
    values: dict[str, Any]
    overrides: dict[str, Any] | str
    operator: str
    seed: int


@dataclass
class BatchResult:
    """A batch's rows and its timing (worker-side, for the benchmark)."""

    rows: list[dict[str, Any]]
    ticks: int = 0  # ticks run
    loop_s: float = 0.0  # wall time inside the compiled loops [s]
    wall_s: float = 0.0  # wall time of the whole batch in the worker [s]
    timings: dict[str, float] = field(default_factory=dict)


def run_seed(seed: int, point: int) -> int:
    """The scenario seed of point ``point``'s runs: drawn from ``(seed, point)``."""
    return int(np.random.SeedSequence([seed, point]).generate_state(1)[0])


def load_sweep(
    path: str | Path, scenario: str | Path | None = None, engine: MujocoTable | None = None
) -> Sweep:
    """Read and check a sweep file; one-line InputError naming the file and key at fault.

    ``scenario`` replaces the file's base scenario (a path from the working directory);
    ``engine``: the runs are on MuJoCo with these settings (a base scenario the engine does
    not model is refused here).
    """
    p = Path(path)
    spec: SweepSpec = validate(SweepSpec, read_toml(p, "sweep"), p.name)
    if scenario is None:
        scenario = p.parent / spec.scenario if spec.scenario else PAPER_SCENARIO
    base = load_scenario(scenario)
    try:
        base = base.with_overrides(spec.set)
    except InputError as exc:
        raise InputError(f"{p.name}: set: {exc}") from None
    check_params(base, spec.param, p.name, ROW_COLUMNS)
    _check_plot(spec, p.name)
    operators = tuple(expand_operators(spec.operators, f"{p.name}: operators"))
    n_runs = n_points(spec) * len(operators)
    check_count(
        n_runs,
        RUN_BYTES,
        f"{p.name}: {n_runs:.3g} runs ({n_points(spec):.3g} points x {len(operators)} operators)",
        "fewer points (num, values, draws) or operators",
    )
    if engine is not None:
        from bimanual.backends.mujoco.closed_loop import check_supported

        check_supported(base)
    return Sweep(spec, p.name, base, operators, tuple(points(spec)), engine)


def _check_plot(spec: SweepSpec, where: str) -> None:
    """Refuse a ``[plot]`` of an unknown metric or of a column that is not swept, now."""
    if spec.plot is None:
        return
    check_metric(spec.plot.metric, f"{where}: plot")
    columns = [p.column for p in spec.param]
    for name in (spec.plot.x, spec.plot.y):
        if name is not None and name not in columns:
            raise InputError(f"{where}: plot: {name!r} is not a swept parameter")


def n_points(spec: SweepSpec) -> int:
    r"""The sweep's points, counted without making them: :math:`\prod_k n_k` or ``draws``.

    :math:`n_k` is parameter :math:`k`'s number of values (``len(values)`` or ``num``).
    """
    if spec.mode == "random":
        assert spec.draws is not None
        return spec.draws
    return math.prod(_grid_length(p, spec.name) for p in spec.param)


def _grid_length(p: Param, where: str) -> int:
    if p.values is not None:
        return len(p.values)
    if p.num is None:
        raise InputError(f"{where}: param {p.key}: a grid over a range needs num")
    return p.num


def points(spec: SweepSpec) -> list[dict[str, Any]]:
    """The sweep's points, ``{column: value}``: the grid's product, or seeded draws."""
    columns = [p.column for p in spec.param]
    if spec.mode == "grid":
        return [dict(zip(columns, c, strict=True)) for c in itertools.product(*_grids(spec))]
    assert spec.draws is not None
    out = []
    for i in range(spec.draws):
        rng = np.random.default_rng([spec.seed, i])  # point i's values depend on (seed, i)
        out.append({p.column: p.draw(rng) for p in spec.param})
    return out


def _grids(spec: SweepSpec) -> list[list[Any]]:
    grids = []
    for p in spec.param:
        try:
            grids.append(p.grid())
        except InputError as exc:
            raise InputError(f"{spec.name}: {exc}") from None
    return grids


class EngineRuns:
    """Runs of one scenario on MuJoCo (``engine``'s settings), as :class:`~bimanual.sim.run
    .ScenarioRuns` gives them on the analytic model: each run builds its world here, in the
    process that runs it (a cluster's worker)."""

    def __init__(self, scenario: Scenario, engine: MujocoTable) -> None:
        from bimanual.backends.mujoco.closed_loop import check_supported

        check_supported(scenario)
        self.scenario = scenario
        self.engine = engine

    def simulate(self, source: Source | None = None, out: np.ndarray | None = None) -> Results:
        """One run with ``source`` (``out`` is the analytic runs' buffer: not used here)."""
        from bimanual.backends.mujoco.closed_loop import simulate_engine

        return simulate_engine(self.scenario, self.engine, source)


def run_batch(
    base: Scenario, jobs: Sequence[Job], engine: MujocoTable | None = None
) -> BatchResult:
    """Run ``jobs`` here, one after the other (a task of the cluster); one row per run.

    The runs of one point share its scenario and set-up (:class:`~bimanual.sim.run
    .ScenarioRuns`), and every run records into the batch's one buffer (its metrics are
    taken before the next run): the rows are those of :func:`run_job` to the bit.
    ``engine``: the runs are on MuJoCo with these settings (:class:`EngineRuns`; None: on
    the analytic model), their rows of the same columns.
    """
    start = time.perf_counter()
    out = BatchResult([])
    points: dict[int, ScenarioRuns | EngineRuns | _SetUpFailed | str] = {}
    buffers = _Buffers()
    for job in jobs:
        if job.point not in points:
            points[job.point] = _point_runs(base, job, engine)
        row, ticks, loop_s = _run(points[job.point], job, buffers)
        out.rows.append(row)
        out.ticks += ticks
        out.loop_s += loop_s
    out.wall_s = time.perf_counter() - start
    return out


def _point_scenario(base: Scenario, job: Job) -> Scenario | str:
    """The point's scenario, or why the scenario refuses it."""
    if isinstance(job.overrides, str):
        return job.overrides
    overrides = {"seed": job.seed, **job.overrides}  # a swept seed wins
    try:
        return base.with_overrides(overrides)
    except InputError as exc:
        return str(exc)


def _point_runs(
    base: Scenario, job: Job, engine: MujocoTable | None = None
) -> ScenarioRuns | EngineRuns | _SetUpFailed | str:
    """The runs of the point's scenario, or why the scenario (or its size) is refused."""
    scenario = _point_scenario(base, job)
    if isinstance(scenario, str):
        return scenario
    try:
        return ScenarioRuns(scenario) if engine is None else EngineRuns(scenario, engine)
    except Exception as exc:  # its runs fail, each a row with the reason, as run_job's would
        return _SetUpFailed(scenario, f"{type(exc).__name__}: {exc}")


@dataclass(frozen=True)
class _SetUpFailed:
    """A point whose scenario is valid but whose runs could not be set up (e.g. too long)."""

    scenario: Scenario
    error: str


class _Buffers:
    """One recording buffer per run length, for every run of a batch (see run_batch)."""

    def __init__(self) -> None:
        self._by_ticks: dict[int, np.ndarray] = {}

    def get(self, n_ticks: int) -> np.ndarray:
        """The buffer of ``n_ticks``-tick runs (its contents: whatever the last run left)."""
        if n_ticks not in self._by_ticks:
            self._by_ticks[n_ticks] = np.empty((n_ticks + 1, N_COLUMNS))
        return self._by_ticks[n_ticks]


def run_job(scenario: Scenario | str, job: Job) -> tuple[dict[str, Any], int, float]:
    """One run's row (its outcome, every metric), its ticks and its loop's wall time."""
    if isinstance(scenario, str):
        return _run(scenario, job, None)
    try:
        runs: ScenarioRuns | _SetUpFailed = ScenarioRuns(scenario)
    except Exception as exc:  # a failed run is a row with its outcome, never the sweep's end
        runs = _SetUpFailed(scenario, f"{type(exc).__name__}: {exc}")
    return _run(runs, job, None)


def _run(
    runs: ScenarioRuns | EngineRuns | _SetUpFailed | str, job: Job, buffers: _Buffers | None
) -> tuple[dict[str, Any], int, float]:
    """:func:`run_job` on the point's runs, recording into ``buffers`` if given."""
    row: dict[str, Any] = {
        "point": job.point,
        **job.values,
        "operator": job.operator,
        "seed": job.seed,
    }
    if isinstance(runs, str):
        return {**row, "controller": None, "outcome": INVALID, "error": runs}, 0, 0.0
    scenario = runs.scenario
    row["controller"] = scenario.config.controller.name
    try:
        source = shared_source(cmp.operator_source(scenario, source_label(job.operator)))
        if isinstance(runs, _SetUpFailed):  # what simulate raises, after the source is made
            return {**row, "outcome": FAILED, "error": runs.error}, 0, 0.0
        out = None if buffers is None else buffers.get(scenario.n_ticks)
        results = runs.simulate(source, out=out)
        metrics = results.flat_metrics()
    except Exception as exc:  # a failed run is a row with its outcome, never the sweep's end
        return {**row, "outcome": FAILED, "error": f"{type(exc).__name__}: {exc}"}, 0, 0.0
    row.update(outcome=results.outcome, error=None, duration_s=results.duration_s)
    row["cause"] = cmp.end_cause(results)
    row.update({m: metrics.get(m) for m in METRIC_COLUMNS})
    return row, len(results.data) - 1, results.wall_time_s


def shared_source(source: Source) -> Source:
    """The first source equal to ``source`` this process has run, or ``source`` itself.

    Every point of a sweep runs the same operators: with one instance per operator, the
    positions it keeps (:meth:`~bimanual.operator.synthetic.HumanOperator.positions`) serve
    every point a worker runs, instead of being evaluated again each run. A source that
    cannot be hashed is its own.
    """
    if not isinstance(source, Hashable):
        return source
    try:
        return _shared(source)
    except TypeError:  # hashable by type, not by value (an unhashable field)
        return source


@functools.lru_cache(maxsize=256)
def _shared(source: Hashable) -> Any:
    return source


def schema(sweep: Sweep) -> pa.Schema:
    """The results' columns: point, parameters, operator, seed, outcome, every metric."""
    params = []
    for p in sweep.spec.param:
        values = p.values if p.values is not None else [0.0]
        kinds = {type(v) for v in values}
        kind = pa.string() if str in kinds else pa.bool_() if kinds == {bool} else pa.float64()
        params.append(pa.field(p.column, kind))
    return pa.schema(
        [
            pa.field("point", pa.int64()),
            *params,
            pa.field("operator", pa.string()),
            pa.field("seed", pa.int64()),
            pa.field("controller", pa.string()),
            pa.field("outcome", pa.string()),
            pa.field("cause", pa.string()),  # why a lost ball was lost; null otherwise
            pa.field("error", pa.string()),
            pa.field("duration_s", pa.float64()),
            *(pa.field(m, pa.float64()) for m in METRIC_COLUMNS),
        ]
    )


def table(sweep: Sweep, rows: Sequence[Mapping[str, Any]]) -> pa.Table:
    """The rows as one table in job order (point, then operator), whatever order they ran."""
    order = {o: k for k, o in enumerate(sweep.operators)}
    ordered = sorted(rows, key=lambda r: (r["point"], order[r["operator"]]))
    return pa.Table.from_pylist(ordered, schema=schema(sweep))


def write_dataset(results: pa.Table, out: Path) -> Path:
    """The results as a Parquet dataset partitioned by operator (``runs/operator=human-1/``)."""
    root = out / "runs"
    ds.write_dataset(
        results,
        root,
        format="parquet",
        partitioning=ds.partitioning(pa.schema([("operator", pa.string())]), flavor="hive"),
        basename_template="part-{i}.parquet",
        existing_data_behavior="delete_matching",
    )
    return root


def read_dataset(root: Path) -> pa.Table:
    """A sweep's dataset back as one table in job order (the operator column last)."""
    dataset = ds.dataset(
        root,
        format="parquet",
        partitioning=ds.partitioning(pa.schema([("operator", pa.string())]), flavor="hive"),
    )
    return dataset.to_table().sort_by([("point", "ascending"), ("operator", "ascending")])


def summary(sweep: Sweep, results: pa.Table, timing: Mapping[str, Any]) -> dict[str, Any]:
    """What ``sweep.json`` holds: the file, the base scenario, outcomes and timing.

    ``outcome_statistics``: the runs' outcomes with the lost balls by cause and the 95%
    Wilson interval of the completions (:func:`~bimanual.report.stats.outcome_counts`).
    """
    outcomes: dict[str, int] = {}
    for o in results.column("outcome").to_pylist():
        outcomes[o] = outcomes.get(o, 0) + 1
    keys = [
        f"{p}|{o}"
        for p, o in zip(
            results.column("point").to_pylist(), results.column("operator").to_pylist(), strict=True
        )
    ]
    by_run = dict(zip(keys, results.column("outcome").to_pylist(), strict=True))
    cause = (
        results.column("cause").to_pylist()
        if "cause" in results.column_names
        else [None] * results.num_rows  # a dataset written before the column
    )
    causes = dict(zip(keys, cause, strict=True))
    engine = {} if sweep.engine is None else {"engine": sweep.engine.model_dump(mode="json")}
    return {
        "sweep": sweep.spec.model_dump(mode="json"),
        "source": sweep.source,
        "backend": sweep.backend,
        **engine,
        "operators": list(sweep.operators),
        "points": len(sweep.points),
        "runs": results.num_rows,
        "outcomes": outcomes,
        "outcome_statistics": outcome_counts(by_run, causes),
        "timing": dict(timing),
        "base_scenario": sweep.base.raw,
    }


def write_summary(out: Path, content: Mapping[str, Any]) -> None:
    """``sweep.json``."""
    (out / "sweep.json").write_text(json.dumps(content, indent=2, default=str) + "\n")


def check_metric(metric: str, where: str) -> None:
    """Refuse a metric that is not a column of the rows."""
    if metric not in METRIC_COLUMNS:
        raise InputError(
            f"{where}: unknown metric {metric!r} (e.g. steady.mean_abs_distance_error_m; "
            "all in bimanual.metrics.offline.METRIC_NAMES)"
        )


def warm(scenarios: Sequence[Scenario], engine: MujocoTable | None = None) -> None:
    """Load (or compile) the loop and every law of ``scenarios``: a 2-tick run of each (on
    MuJoCo with ``engine``'s settings if given)."""
    for scenario in scenarios:
        short = scenario.with_overrides({"time.duration_s": 2 * scenario.dt})
        if engine is None:
            simulate(short)
        else:
            EngineRuns(short, engine).simulate()


def warm_scenarios(sweep: Sweep) -> list[Scenario]:
    """One scenario per controller the sweep's points run (the base's when none is swept)."""
    names = {sweep.base.config.controller.name}
    for p in sweep.spec.param:
        if p.key == "controller.name" and p.values is not None:
            names.update(str(v) for v in p.values)
    out = []
    for name in sorted(names):
        try:
            out.append(sweep.base.with_controller(name))
        except InputError:
            continue  # an unknown controller: its points are rows with outcome "invalid"
    return out


def warm_workers(sweep: Sweep, client: Any) -> float:
    """Load the sweep's kernels in every worker (:func:`warm`); the wall time [s]."""
    scenarios = warm_scenarios(sweep)
    return cluster.warm_up(client, lambda: warm(scenarios, sweep.engine))


def run_sweep(
    sweep: Sweep,
    client: Any,
    batch: int,
    on_runs: Callable[[int], None] | None = None,
) -> tuple[pa.Table, dict[str, Any]]:
    """Run every job of ``sweep`` on the cluster of ``client`` in batches of ``batch`` runs.

    ``on_runs(n)`` is told of every ``n`` runs done (the progress bar). Returns the results
    table (:func:`table`) and the timing: wall time, the workers' loop and batch time, ticks.
    The workers should be warm (:func:`warm_workers`), or the first batches load the kernels.
    """
    work = cluster.batches(sweep.jobs(), batch)
    start = time.perf_counter()

    def done(_i: int, result: BatchResult) -> None:
        if on_runs is not None:
            on_runs(len(result.rows))

    run = functools.partial(run_batch, engine=sweep.engine)
    results = cluster.map_batches(client, run, sweep.base, work, done)
    wall = time.perf_counter() - start
    timing = {
        "wall_s": wall,
        "batch_size": batch,
        "tasks": len(work),
        "ticks": sum(r.ticks for r in results),
        "loop_s": sum(r.loop_s for r in results),
        "worker_batch_s": sum(r.wall_s for r in results),
    }
    return table(sweep, [row for r in results for row in r.rows]), timing


def plot(sweep: Sweep, results: pa.Table, out: Path, metric: str | None = None) -> Path | None:
    """The figure of ``metric`` (default: the file's ``[plot]``) over the swept keys.

    One parameter: a line of the mean over the operators (completed runs), each operator
    faint. Two or more: a heat map over the first two (``[plot]`` x and y), the others
    averaged with the operators; for random draws a scatter of the points.
    """
    spec = sweep.spec
    chosen = metric or (spec.plot.metric if spec.plot else None)
    if chosen is None:
        return None
    check_metric(chosen, sweep.source)
    columns = [p.column for p in spec.param]
    x = spec.plot.x if spec.plot and spec.plot.x else columns[0]
    rest = [c for c in columns if c != x]
    y = spec.plot.y if spec.plot and spec.plot.y else (rest[0] if rest else None)
    for name in (x, y):
        if name is not None and name not in columns:
            raise InputError(f"{sweep.source}: plot: {name!r} is not a swept parameter")
    rows = results.to_pylist()
    done = [r for r in rows if r["outcome"] == "completed" and r[chosen] is not None]
    path = out / f"{chosen}.png"
    if y is None:
        return _line(sweep, rows, done, x, chosen, path)
    if spec.mode == "random":
        labels = (x, y, chosen)
        return sweep_figures.scatter(
            [r[x] for r in done], [r[y] for r in done], [r[chosen] for r in done], labels, path
        )
    return _heat_map(rows, done, x, y, chosen, path)


def _mean_by(rows: Sequence[Mapping[str, Any]], keys: Sequence[str], metric: str) -> dict:
    groups: dict[tuple[Any, ...], list[float]] = {}
    for r in rows:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r[metric])
    return {k: float(np.mean(v)) for k, v in groups.items()}


def _line(
    sweep: Sweep,
    rows: Sequence[Mapping[str, Any]],
    done: Sequence[Mapping[str, Any]],
    x: str,
    metric: str,
    path: Path,
) -> Path:
    """Mean over the completed runs at each value of ``x`` (a gap where none completed)."""
    xs = sorted({r[x] for r in rows})
    mean = _mean_by(done, [x], metric)
    by_op = _mean_by(done, [x, "operator"], metric)
    per_operator = {o: [by_op.get((v, o), np.nan) for v in xs] for o in sweep.operators}
    log_x = next(p.log for p in sweep.spec.param if p.column == x)
    means = [mean.get((v,), np.nan) for v in xs]  # NaN: no run of v completed
    return sweep_figures.line(xs, means, per_operator, (x, metric), path, log_x)


def _heat_map(
    rows: Sequence[Mapping[str, Any]],
    done: Sequence[Mapping[str, Any]],
    x: str,
    y: str,
    metric: str,
    path: Path,
) -> Path:
    """Mean over the completed runs of each cell (blank where none completed)."""
    xs, ys = sorted({r[x] for r in rows}), sorted({r[y] for r in rows})
    mean = _mean_by(done, [x, y], metric)
    grid = np.array([[mean.get((vx, vy), np.nan) for vx in xs] for vy in ys])
    return sweep_figures.heat_map(xs, ys, grid, (x, y, metric), path)
