"""Tuning a controller with Optuna on the Dask cluster: seeded, persistent, resumable.

A *space* file (``configs/tuning/<controller>.toml``) lists the tuned parameters
(:class:`~bimanual.experiments.space.Param`, a range or choices each). A trial runs the
scenario with its parameters on every *training* operator, one task of the cluster (one warm
worker runs them all), and its value is

- the mean of the objective metric over the training operators, plus ``effort_weight`` times
  the mean of the effort metric (the penalty stated in the command), or
- with ``pareto``, the two means as two objectives (NSGA-II; the result is a Pareto front).

A run that does not complete (ball dropped or damaged, diverged) has no comparable metric: the
trial's value is then ``failure_value`` (stated in the command, default 1.0, in the metric's
unit: a metre of distance error, far above any completed run's) times one plus the share of
the planned time its runs did not run (averaged over the training operators): every failed
trial ranks below every completed one, and among them the longer the ball is kept, the
better, so that the sampler learns where it is kept instead of seeing one flat value.
Every trial runs with the base scenario's seed, so all see the same device noise.

The study lives in Optuna's RDB storage (SQLite by default, any SQLAlchemy URL). Trials are
asked in batches, ``in_flight`` running on the cluster at once (TPE with the constant liar
for the ones still running), and told in the order they were asked (a trial that finishes
early waits for the ones asked before it), so that a seeded study is the same whatever
order the cluster finishes them in. A tuning run that is killed leaves its
finished trials in the storage; the same command resumes the study: trials that were
running are marked failed, the finished ones are kept (not run again), and it asks only for
the trials still missing.

Several ``tune`` processes may share a study (one storage, the same ``--study``): each
records a heartbeat of its running trials every :data:`HEARTBEAT_S` (Optuna's heartbeat, in
a thread, as ``Study.optimize`` does it), and a process opening the study fails only the
running trials that are abandoned: those whose heartbeat is older than :data:`GRACE_S`
(``optuna.storages.fail_stale_trials``), and at once those of a process of this host that
no longer exists (a killed run resumed), or that no process has marked as its own within
:data:`MARK_WAIT_S` (killed between its ask and its mark). Each asks while the study's
finished and running trials are fewer than ``trials``, so that the processes share the
budget. A trial failed by
another process meanwhile (this one paused beyond the grace) is dropped, not told. A
locked SQLite file is waited for :data:`LOCK_TIMEOUT_S` (SQLite's busy timeout retries),
then the storage's error is one line (:func:`storage_errors`).

The sampler is seeded with the seed plus the trials already in the study, so a resumed study
is as repeatable as a fresh one.
"""

from __future__ import annotations

import functools
import logging
import math
import os
import socket
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import optuna
import tomlkit
from pydantic import Field

from bimanual.errors import InputError
from bimanual.experiments import cluster
from bimanual.experiments.defaults import EFFORT_METRIC, OBJECTIVE_METRIC
from bimanual.experiments.space import Param, check_params, overrides_of
from bimanual.experiments.sweep import (
    RUN_BYTES,
    BatchResult,
    Job,
    check_metric,
    run_batch,
    warm,
)
from bimanual.resources import check_count
from bimanual.scenario.loading import Scenario

if TYPE_CHECKING:
    from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.scenario.tables import EXTENDS
from bimanual.validation import StrictModel, Text, read_toml, validate

#: Trial states in the storage.
COMPLETE, RUNNING = optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.RUNNING


#: The columns of trials.csv that are not a parameter's (and the objectives', value0, value1).
TRIAL_COLUMNS = ("trial", "value0", "value1", "error", "effort", "failed_runs")


class SpaceFile(StrictModel):
    """A tuning space file: the controller it is for and its parameters."""

    controller: Text = Field(description="[-] the registered controller these parameters tune")
    description: Text = Field("", description="[-] what is tuned and why these ranges")
    param: list[Param] = Field(min_length=1, description="the tuned parameters")


def load_space(path: str | Path, base: Scenario, controller: str) -> list[Param]:
    """The parameters of a space file for ``controller``, checked against ``base``."""
    p = Path(path)
    space: SpaceFile = validate(SpaceFile, read_toml(p, "space"), p.name)
    if space.controller != controller:
        raise InputError(
            f"{p.name}: controller: the space is for {space.controller!r}, not {controller!r}"
        )
    check_params(base, space.param, p.name, TRIAL_COLUMNS)
    return list(space.param)


@dataclass(frozen=True)
class Objective:
    """What a trial minimises (see the module docstring)."""

    metric: str = OBJECTIVE_METRIC
    effort_metric: str = EFFORT_METRIC
    effort_weight: float = 0.0
    pareto: bool = False
    failure_value: float = 1.0

    def check(self) -> None:
        """Refuse unknown metrics, a weight that is not a finite number >= 0, a failure value
        that is not a finite number > 0 (a failure must score above a completion, or the
        sampler seeks failures) and a penalty with ``pareto``."""
        check_metric(self.metric, "--objective")
        check_metric(self.effort_metric, "--effort-metric")
        if not (math.isfinite(self.effort_weight) and self.effort_weight >= 0):
            raise InputError(
                f"--effort-weight must be a finite number >= 0, got {self.effort_weight:g}"
            )
        if not (math.isfinite(self.failure_value) and self.failure_value > 0):
            raise InputError(
                f"--failure-value must be a finite number > 0 (a failed trial must score above "
                f"a completed one), got {self.failure_value:g}"
            )
        if self.pareto and self.effort_weight:
            raise InputError(
                "--effort-weight and --pareto: the effort is a penalty or an objective"
            )

    @property
    def directions(self) -> list[optuna.study.StudyDirection]:
        """Optuna's directions: one or two minimised objectives."""
        return [optuna.study.StudyDirection.MINIMIZE] * (2 if self.pareto else 1)

    def values(
        self, rows: Sequence[Mapping[str, Any]], planned_s: float
    ) -> tuple[list[float], dict[str, Any]]:
        """A trial's objective values from its runs' rows (``planned_s`` the runs' planned
        duration [s]), and what it records about them."""
        done = [r for r in rows if r["outcome"] == "completed" and r[self.metric] is not None]
        failed = len(rows) - len(done)
        error = sum(r[self.metric] for r in done) / len(done) if done else None
        efforts = [r[self.effort_metric] for r in done if r[self.effort_metric] is not None]
        effort = sum(efforts) / len(efforts) if efforts else None
        attrs = {
            "error": error,
            "effort": effort,
            "failed_runs": failed,
            "outcomes": sorted({r["outcome"] for r in rows}),
        }
        if failed or error is None or effort is None:
            unrun = [1.0 - min((r.get("duration_s") or 0.0) / planned_s, 1.0) for r in rows]
            value = self.failure_value * (1.0 + sum(unrun) / len(unrun))
            return [value] * len(self.directions), attrs
        if self.pareto:
            return [error, effort], attrs
        return [error + self.effort_weight * effort], attrs


@dataclass(frozen=True)
class TuneConfig:
    """A tuning: the scenario (its controller set), the space, operators, budget, storage."""

    base: Scenario
    params: tuple[Param, ...]
    train: tuple[str, ...]
    trials: int
    objective: Objective
    storage: str
    study_name: str
    seed: int = 1
    in_flight: int | None = None
    engine: MujocoTable | None = None  # the runs' plant: MuJoCo with these settings, or None

    @property
    def backend(self) -> str:
        """The plant's name: ``"analytic"`` or ``"mujoco"``."""
        return "analytic" if self.engine is None else "mujoco"

    @property
    def controller(self) -> str:
        """The tuned controller."""
        return self.base.config.controller.name

    def identity(self) -> dict[str, Any]:
        """What a resumed study must share with the one in the storage."""
        return {
            "controller": self.controller,
            "params": [p.model_dump(mode="json") for p in self.params],
            "train": list(self.train),
            "objective": vars(self.objective),
            "base_scenario": dict(self.base.raw),
            **({} if self.engine is None else {"engine": self.engine.model_dump(mode="json")}),
        }


#: How often a running trial's heartbeat is recorded [s] (Optuna takes whole seconds).
HEARTBEAT_S = 10
#: A running trial whose last heartbeat is older than this is abandoned [s]: a process that
#: shares the study marks it failed.
GRACE_S = 60
#: How long a locked SQLite study waits for the lock before the one-line error [s].
LOCK_TIMEOUT_S = 30.0
#: The user attribute of a trial naming the process that runs it (host, pid).
PROCESS_ATTR = "process"
#: How long an unmarked running trial is given to get its mark before it is failed [s].
MARK_WAIT_S = 1.0


@contextmanager
def storage_errors(url: str) -> Iterator[None]:
    """Turn the storage's operational errors (a lock held too long, a lost server) into
    one-line InputErrors naming ``--storage``."""
    from sqlalchemy.exc import OperationalError

    try:
        yield
    except OperationalError as exc:
        reason = str(exc.orig).splitlines()[0] if exc.orig is not None else type(exc).__name__
        raise InputError(
            f"--storage {url}: {reason} (waited {LOCK_TIMEOUT_S:g} s; another process holds it)"
            if "locked" in reason
            else f"--storage {url}: {reason}"
        ) from None


@contextmanager
def _quiet() -> Iterator[None]:
    """Optuna's warnings that its heartbeat is experimental and meant for optimize()."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed")
        yield


def _storage(url: str) -> optuna.storages.RDBStorage:
    engine: dict[str, Any] = {}
    if url.startswith("sqlite"):
        engine["connect_args"] = {"timeout": LOCK_TIMEOUT_S}
    with _quiet():
        return optuna.storages.RDBStorage(
            url, engine_kwargs=engine, heartbeat_interval=HEARTBEAT_S, grace_period=GRACE_S
        )


def open_study(config: TuneConfig) -> optuna.Study:
    """The study in the storage (created if new), its abandoned running trials failed."""
    optuna.logging.set_verbosity(logging.WARNING)
    try:
        storage = _storage(config.storage)
    except Exception as exc:  # SQLAlchemy's errors name the URL's problem
        raise InputError(f"--storage {config.storage}: {str(exc).splitlines()[0]}") from None
    with storage_errors(config.storage):
        return _open(config, storage)


def _open(config: TuneConfig, storage: optuna.storages.RDBStorage) -> optuna.Study:
    study = optuna.create_study(
        storage=storage,
        study_name=config.study_name,
        directions=config.objective.directions,
        load_if_exists=True,
    )
    identity = _jsonable(config.identity())
    stored = study.user_attrs.get("identity")
    if stored is None:
        study.set_user_attr("identity", identity)
    elif stored != identity:
        raise InputError(
            f"--study {config.study_name}: the storage holds a study of other "
            "settings (controller, space, operators, objective or scenario); "
            "give another --study or --storage"
        )
    _fail_abandoned(study)
    study.sampler = _sampler(config, len(study.trials))
    return study


def _fail_abandoned(study: optuna.Study) -> None:
    """Fail the running trials no live process runs (see the module docstring)."""
    with _quiet():
        optuna.storages.fail_stale_trials(study)
    running = study.get_trials(deepcopy=False, states=(RUNNING,))
    if any(PROCESS_ATTR not in t.user_attrs for t in running):
        # Unmarked: asked a moment ago by a live process (its mark follows the ask within
        # milliseconds), or by a process killed between the two (or a run before the mark).
        time.sleep(MARK_WAIT_S)
        running = study.get_trials(deepcopy=False, states=(RUNNING,))
    host = socket.gethostname()
    for trial in running:
        owner = trial.user_attrs.get(PROCESS_ATTR)
        if owner is None or (owner.get("host") == host and not _alive(owner.get("pid"))):
            try:  # killed mid-way
                study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
            except ValueError:  # another process failed it first
                continue


def _alive(pid: Any) -> bool:
    """A process of this host with id ``pid`` exists."""
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def _ask(study: optuna.Study) -> optuna.Trial:
    """A new trial, marked with this process and its first heartbeat."""
    with _quiet():
        trial = study.ask()
    trial.set_user_attr(PROCESS_ATTR, {"host": socket.gethostname(), "pid": os.getpid()})
    _beat(study, [trial])
    return trial


def _beat(study: optuna.Study, trials: Sequence[optuna.Trial]) -> None:
    # The study's storage (an RDBStorage behind Optuna's cache) records the heartbeats.
    record = getattr(study._storage, "record_heartbeat", None)
    if record is not None:
        for trial in trials:
            record(trial._trial_id)


@contextmanager
def _heartbeats(study: optuna.Study, running: list[optuna.Trial]) -> Iterator[None]:
    """Record the heartbeat of every trial in ``running`` every :data:`HEARTBEAT_S`."""
    stop = threading.Event()

    def beat() -> None:
        while not stop.wait(HEARTBEAT_S):
            try:
                _beat(study, list(running))
            except Exception:  # a storage hiccup: the next beat tries again
                logging.getLogger(__name__).debug("heartbeat not recorded", exc_info=True)

    thread = threading.Thread(target=beat, name="tune-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def _jsonable(value: Any) -> Any:
    """``value`` as JSON gives it back (tuples as lists), to compare with a stored attribute."""
    import json

    return json.loads(json.dumps(value, default=str))


def _sampler(config: TuneConfig, n_trials: int) -> optuna.samplers.BaseSampler:
    seed = config.seed + n_trials  # a resumed study continues as repeatably as a new one
    if config.objective.pareto:
        return optuna.samplers.NSGAIISampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed, constant_liar=True)


def completed(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    """The study's finished trials."""
    return study.get_trials(deepcopy=False, states=(COMPLETE,))


def _suggest(trial: optuna.Trial, params: Sequence[Param]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for p in params:
        if p.values is not None:
            out[p.column] = trial.suggest_categorical(p.column, p.values)
        else:
            assert p.low is not None and p.high is not None
            out[p.column] = trial.suggest_float(p.column, p.low, p.high, log=p.log)
    return out


def trial_jobs(config: TuneConfig, number: int, point: Mapping[str, Any]) -> list[Job]:
    """The runs of trial ``number``: the point on every training operator."""
    overrides = overrides_of(config.base, config.params, point)
    seed = config.base.config.seed
    return [Job(number, dict(point), overrides, o, seed) for o in config.train]


def tune(
    config: TuneConfig,
    client: Any,
    on_trial: Callable[[optuna.trial.FrozenTrial], None] | None = None,
) -> optuna.Study:
    """Run the trials the study still lacks on the cluster; return the study.

    ``on_trial`` sees every trial told (the progress bar).
    """
    study = open_study(config)
    with storage_errors(config.storage):
        return _tune(study, config, client, on_trial)


def _budget_left(study: optuna.Study, trials: int) -> int:
    """Trials still to ask: ``trials`` less the study's finished and running ones (this
    process's and any other's that shares the study)."""
    return trials - len(study.get_trials(deepcopy=False, states=(COMPLETE, RUNNING)))


def _tune(
    study: optuna.Study,
    config: TuneConfig,
    client: Any,
    on_trial: Callable[[optuna.trial.FrozenTrial], None] | None,
) -> optuna.Study:
    from distributed import as_completed  # imported here: see bimanual.experiments.cluster

    missing = config.trials - len(completed(study))
    if missing <= 0:
        return study
    cluster.warm_up(client, lambda: warm([config.base], config.engine))
    [base] = client.scatter([config.base], broadcast=True, hash=False)
    in_flight = config.in_flight or cluster.n_workers(client)
    planned = config.base.config.time.duration_s
    asked: list[optuna.Trial] = []  # in the order asked, not yet told
    trial_of: dict[str, optuna.Trial] = {}
    finished: dict[int, BatchResult] = {}
    queue = as_completed()

    def submit() -> None:
        trial = _ask(study)
        jobs = trial_jobs(config, trial.number, _suggest(trial, config.params))
        future = client.submit(run_batch, base, jobs, config.engine, pure=False)
        asked.append(trial)
        trial_of[future.key] = trial
        queue.add(future)

    with _heartbeats(study, asked):
        for _ in range(min(in_flight, missing)):
            if _budget_left(study, config.trials) > 0:
                submit()
        for future in queue:
            finished[trial_of.pop(future.key).number] = future.result()
            # Told in the order asked: the sampler then sees the same history at every ask
            # whatever order the cluster finishes in, so a seeded study repeats exactly.
            while asked and asked[0].number in finished:
                trial = asked.pop(0)
                result = finished.pop(trial.number)
                frozen = _tell(study, config.objective, trial, result, planned)
                if frozen is not None and on_trial is not None:
                    on_trial(frozen)
                if _budget_left(study, config.trials) > 0:
                    submit()
    return study


def _tell(
    study: optuna.Study,
    objective: Objective,
    trial: optuna.Trial,
    result: BatchResult,
    planned_s: float,
) -> optuna.trial.FrozenTrial | None:
    """Tell the study a trial's values from its runs, with what it records about them; None
    if another process sharing the study has failed it meanwhile (it missed its heartbeats)."""
    values, attrs = objective.values(result.rows, planned_s)
    if study._storage.get_trial(trial._trial_id).state.is_finished():
        return None
    for key, value in attrs.items():
        trial.set_user_attr(key, value)
    try:
        return study.tell(trial, values)
    except ValueError:  # failed by the other process between the check and the tell
        return None


def best_trials(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    """The best trial (one objective) or the Pareto front (two), all runs completed.

    The front is ordered by its first objective (the error): its first member is the most
    accurate trial of the front, the one written as ``best.toml``.
    """
    trials = [t for t in completed(study) if not t.user_attrs.get("failed_runs")]
    if not trials:
        return []
    if len(study.directions) == 1:
        return [min(trials, key=lambda t: t.values[0])]
    numbers = {t.number for t in study.best_trials}
    return sorted((t for t in trials if t.number in numbers), key=lambda t: t.values[0])


def point_of(trial: optuna.trial.FrozenTrial, params: Sequence[Param]) -> dict[str, Any]:
    """The parameters' values of a trial, ``{column: value}``."""
    return {p.column: trial.params[p.column] for p in params}


def scenario_toml(
    text: str, overrides: Mapping[str, Any], note: str, name: str | None = None
) -> str:
    """The scenario file ``text`` with ``overrides`` set, each marked with ``note``."""
    doc = tomlkit.parse(text)
    for dotted, value in overrides.items():
        *path, last = dotted.split(".")
        node: Any = doc
        for part in path:
            if part not in node:
                node[part] = tomlkit.table()
            node = node[part]
        node[last] = tomlkit.item(value).comment(note)
    if name is not None:
        doc["name"] = tomlkit.item(name).comment(note)
    return tomlkit.dumps(doc)


def rebase_extends(text: str, source: Path, dest: Path) -> str:
    """The scenario file ``text`` read from ``source``, made to be written at ``dest``.

    A file that ``extends`` another names it relative to itself, so a copy written elsewhere
    (a tuned scenario in a run folder) gets the same base by a path relative to ``dest``'s
    folder. A file without ``extends`` is returned unchanged.
    """
    doc = tomlkit.parse(text)
    if EXTENDS not in doc:
        return text
    base = (source.parent / str(doc[EXTENDS])).resolve()
    relative = Path(os.path.relpath(base, dest.resolve().parent)).as_posix()
    doc[EXTENDS] = tomlkit.item(relative).comment(f"{source.name}'s base, relative to this file")
    return tomlkit.dumps(doc)


#: What one finished trial takes in memory [bytes]: Optuna's FrozenTrial (its parameters,
#: distributions, attributes; the study's trials are read whole) and its trials.csv row.
TRIAL_BYTES = 1e4


def check_budget(trials: int, n_train: int, n_test: int) -> None:
    """Refuse a tuning whose trials, or one trial's runs, exceed the memory limit.

    The study's trials are held at once (:data:`TRIAL_BYTES` each), and so are the rows of
    one trial's training runs and of the held-out evaluation (:data:`~bimanual.experiments
    .sweep.RUN_BYTES` each): all counted before the study is opened.
    """
    check_count(trials, TRIAL_BYTES, f"--trials {trials}", "ask for fewer trials")
    runs = max(n_train, n_test)
    check_count(runs, RUN_BYTES, f"{runs} operators a trial", "name fewer operators")


def check_disjoint(train: Sequence[str], test: Sequence[str]) -> None:
    """Refuse an operator that is both a training and a held-out one."""
    shared = sorted(set(train) & set(test))
    if shared:
        raise InputError(
            f"--test-operators: {shared[0]} is a training operator too; "
            "held-out operators must be disjoint from the training ones"
        )


def evaluate(
    client: Any,
    scenario: Scenario,
    operators: Sequence[str],
    engine: MujocoTable | None = None,
) -> list[dict[str, Any]]:
    """Rows of ``scenario`` run on each of ``operators`` (one task per operator batch), on
    MuJoCo with ``engine``'s settings if given."""
    seed = scenario.config.seed
    jobs = [Job(0, {}, {}, o, seed) for o in operators]
    size = cluster.batch_size(len(jobs), cluster.n_workers(client))
    results = cluster.map_batches(
        client,
        functools.partial(run_batch, engine=engine),
        scenario,
        cluster.batches(jobs, size),
        lambda _i, _r: None,
    )
    return [row for r in results for row in r.rows]


def tuned_scenario(config: TuneConfig, trial: optuna.trial.FrozenTrial) -> Scenario:
    """The base scenario with a trial's parameters."""
    return config.base.with_overrides(
        overrides_of(config.base, config.params, point_of(trial, config.params))
    )


def trial_rows(study: optuna.Study, params: Sequence[Param]) -> list[dict[str, Any]]:
    """One row per finished trial: number, parameters, values, error, effort, failed runs."""
    rows = []
    for t in completed(study):
        row: dict[str, Any] = {"trial": t.number, **point_of(t, params)}
        row.update({f"value{i}": v for i, v in enumerate(t.values)})
        row.update({k: t.user_attrs.get(k) for k in ("error", "effort", "failed_runs")})
        rows.append(row)
    return rows
