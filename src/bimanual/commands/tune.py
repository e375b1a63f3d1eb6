"""``bimanual tune``: tune a controller's parameters with Optuna on the Dask cluster."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path
from typing import Any

from bimanual.arguments import add_backend_arguments, add_overrides, check_engine_option
from bimanual.experiments import cluster
from bimanual.scenario.overrides import PAPER, add_scenario, packaged_or_path

#: The tuning's summary, written last.
TUNE_JSON = "tune.json"


def add_study_arguments(parser: argparse.ArgumentParser) -> None:
    """The options ``tune`` and ``duel`` share: scenario, operators, objective, storage."""
    from bimanual.experiments import defaults

    add_scenario(parser, PAPER)  # the published duels' base
    add_overrides(parser)
    parser.add_argument("--trials", type=int, default=100, help="finished trials wanted")
    parser.add_argument(
        "--train-operators",
        nargs="+",
        default=[defaults.TRAIN_OPERATORS],
        metavar="OP",
        help=f"default {defaults.TRAIN_OPERATORS}",
    )
    parser.add_argument(
        "--test-operators",
        nargs="+",
        default=[defaults.TEST_OPERATORS],
        metavar="OP",
        help=f"held out (default {defaults.TEST_OPERATORS})",
    )
    parser.add_argument(
        "--objective",
        default=defaults.OBJECTIVE_METRIC,
        metavar="METRIC",
        help="mean over the training operators (default %(default)s)",
    )
    parser.add_argument(
        "--effort-metric",
        default=defaults.EFFORT_METRIC,
        metavar="METRIC",
        help="the effort (default %(default)s)",
    )
    parser.add_argument(
        "--effort-weight",
        type=float,
        default=0.0,
        metavar="W",
        help="objective + W x effort (default 0: no penalty)",
    )
    parser.add_argument(
        "--pareto", action="store_true", help="effort as a 2nd objective (NSGA-II): a Pareto front"
    )
    parser.add_argument(
        "--failure-value",
        type=float,
        default=1.0,
        metavar="X",
        help="a failed training run makes a trial's value X (1 + share of time not run)",
    )
    parser.add_argument("--storage", help="an SQLAlchemy URL (default sqlite:///OUT/study.db)")
    parser.add_argument("--seed", type=int, default=1, help="the sampler's seed (default 1)")
    parser.add_argument("--in-flight", type=int, help="trials running at once (default: workers)")
    cluster.add_arguments(parser)


def engine_of(args: argparse.Namespace) -> Any:
    """The MuJoCo engine's settings with ``--backend mujoco`` (None: the analytic model);
    ``--engine`` without it, the extra's absence or a bad engine file refused in one line."""
    check_engine_option(args)
    if args.backend != "mujoco":
        return None
    from bimanual.backends.mujoco import load_engine_config
    from bimanual.backends.mujoco.library import mujoco

    mujoco()  # the extra's one-line error before any work
    return load_engine_config(args.engine)


def on_plant(config: Any, engine: Any) -> Any:
    """The tuning ``config`` on MuJoCo with ``engine``'s settings (unchanged if None); a
    scenario the engine does not model is refused here, before any trial."""
    if engine is None:
        return config
    import dataclasses

    from bimanual.backends.mujoco.closed_loop import check_supported

    check_supported(config.base)
    return dataclasses.replace(config, engine=engine)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``tune`` command."""
    parser = subparsers.add_parser(
        "tune",
        help="tune a controller with Optuna over training operators (resumable)",
        description="Tune the parameters of SPACE for a controller on training operators; "
        "the study is stored (SQLite by default) and the same command resumes it.",
    )
    parser.add_argument("--controller", required=True, help="a registered controller")
    parser.add_argument(
        "--space",
        type=packaged_or_path("tuning"),
        required=True,
        help="space file (TOML), or a packaged one's name (pd-ff, fuzzy-pd-ff, ...)",
    )
    parser.add_argument("--study", help="the study's name (default tune-CONTROLLER)")
    parser.add_argument("--out", type=Path, default=Path("runs/tune"), help="output folder")
    add_study_arguments(parser)
    add_backend_arguments(parser, "every trial and held-out run")
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="clear --out first and start the study afresh (without it, the same command "
        "resumes the study in --out; a --storage URL's study is kept and resumed either way)",
    )
    parser.set_defaults(func=run)


def open_out(args: argparse.Namespace, command: str, own_summary: str, study_key: str) -> Any:
    """``--out`` of a resumable study command, checked before any work.

    The study's database (``study.db``) and the command's own summary (``own_summary``,
    naming its study under ``study_key``) are this command's: a rerun of the same command
    resumes the study and replaces the results. Another command's run files, or a summary of
    another study, are refused unless ``--overwrite``, which clears ``--out`` now, the default
    SQLite study with it, so the study starts afresh.
    """
    from bimanual.errors import InputError
    from bimanual.rundir import RunDir

    run_dir = RunDir.open(args.out, args.overwrite, own=(own_summary, "study.db"))
    summary = args.out / own_summary
    if args.overwrite:
        run_dir.clear()
    elif summary.exists():
        try:
            held = json.loads(summary.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError):
            held = None
        wanted = _study_names(args, command)
        if not isinstance(held, dict) or held.get(study_key) not in wanted:
            raise InputError(
                f"--out {args.out}: holds another run's {own_summary}, not {command}'s of "
                f"{', '.join(map(str, wanted))}; choose another directory or pass --overwrite"
            )
    return run_dir


def _study_names(args: argparse.Namespace, command: str) -> list[Any]:
    """What the command's summary names (tune: the study; duel: the controllers)."""
    if command == "tune":
        return [args.study or f"tune-{args.controller}"]
    return [list(args.controller)]


def study_config(args: argparse.Namespace, controller: str, space: Path, study: str) -> Any:
    """The :class:`~bimanual.experiments.tuning.TuneConfig` the options describe."""
    from bimanual.errors import InputError
    from bimanual.experiments import tuning
    from bimanual.experiments.space import expand_operators
    from bimanual.scenario.loading import load_scenario
    from bimanual.scenario.overrides import parse_overrides

    cluster.check_arguments(args)
    if args.trials < 1:
        raise InputError(f"--trials must be >= 1, got {args.trials}")
    if args.in_flight is not None and args.in_flight < 1:
        raise InputError(f"--in-flight must be >= 1, got {args.in_flight}")
    base = load_scenario(args.scenario)
    if args.set:
        base = base.with_overrides(parse_overrides(args.set))
    base = base.with_controller(controller)
    objective = tuning.Objective(
        args.objective, args.effort_metric, args.effort_weight, args.pareto, args.failure_value
    )
    objective.check()
    train = expand_operators(args.train_operators, "--train-operators")
    test = expand_operators(args.test_operators, "--test-operators")
    tuning.check_disjoint(train, test)
    tuning.check_budget(args.trials, len(train), len(test))
    storage = args.storage or f"sqlite:///{args.out / 'study.db'}"
    return tuning.TuneConfig(
        base,
        tuple(tuning.load_space(space, base, controller)),
        tuple(train),
        args.trials,
        objective,
        storage,
        study,
        args.seed,
        args.in_flight,
    )


def run(args: argparse.Namespace) -> int:
    """Tune (or resume), evaluate the best on the held-out operators, write the files."""

    from bimanual.experiments import tuning
    from bimanual.experiments.space import expand_operators

    # Every argument is checked before --out is touched (--overwrite clears it).
    engine = engine_of(args)
    config = on_plant(
        study_config(args, args.controller, args.space, args.study or f"tune-{args.controller}"),
        engine,
    )
    test = expand_operators(args.test_operators, "--test-operators")
    run_dir = open_out(args, "tune", TUNE_JSON, "study")
    with tuning.storage_errors(config.storage):
        _tune(args, config, test, run_dir)
    return 0


def _tune(args: argparse.Namespace, config: Any, test: list[str], run_dir: Any) -> None:
    """The study opened, tuned, its best evaluated on ``test``, the files written."""
    from tqdm import tqdm

    from bimanual.experiments import tuning

    study = tuning.open_study(config)
    done = len(tuning.completed(study))
    if done:
        print(f"resuming study {config.study_name}: {done} of {config.trials} trials done")
    with cluster.dask_client(args.workers, args.scheduler, args.connect_timeout) as client:
        print(cluster.describe(client))
        with tqdm(
            total=config.trials, initial=min(done, config.trials), desc="tune", unit="trial"
        ) as bar:
            study = tuning.tune(config, client, lambda t: bar.update(t.state == tuning.COMPLETE))
        best = tuning.best_trials(study)
        held_out = {
            t.number: tuning.evaluate(client, tuning.tuned_scenario(config, t), test, config.engine)
            for t in best
        }
    write(run_dir, args, config, study, best, held_out)


def write(
    run_dir: Any,
    args: argparse.Namespace,
    config: Any,
    study: Any,
    best: list[Any],
    held_out: dict[int, list[dict[str, Any]]],
) -> None:
    """``trials.csv``, ``best.toml`` (and ``pareto/trial-N.toml``), then ``tune.json`` last,
    each renamed into place when whole; earlier Pareto files not among ``best`` removed."""
    from bimanual.experiments import tuning

    rows = tuning.trial_rows(study, config.params)
    run_dir.write("trials.csv", lambda p: _write_csv(p, rows))
    text = Path(args.scenario).read_text()
    text = tuning.scenario_toml(text, _set_overrides(args), "--set of the tuning command")
    names = ["best.toml" if t is best[0] else f"pareto/trial-{t.number}.toml" for t in best]
    for t, name in zip(best, names, strict=True):
        own = tuning.rebase_extends(text, Path(args.scenario), args.out / name)
        run_dir.write_text(name, _tuned_toml(config, t, own))
    for stale in sorted((args.out / "pareto").glob("trial-*.toml")):
        if f"pareto/{stale.name}" not in names:
            stale.unlink()
    files = [str(args.out / name) for name in names]
    metric = config.objective.metric
    summary = {
        "run_id": run_dir.run_id,
        "study": config.study_name,
        "storage": config.storage,
        "controller": config.controller,
        "backend": config.backend,
        **({} if config.engine is None else {"engine": config.engine.model_dump(mode="json")}),
        "trials": len(rows),
        "train_operators": list(config.train),
        "objective": vars(config.objective),
        "best": [
            {
                "trial": t.number,
                "params": t.params,
                "values": t.values,
                "held_out": held_out[t.number],
            }
            for t in best
        ],
        "files": files,
    }
    run_dir.write_text(TUNE_JSON, json.dumps(summary, indent=2, default=str) + "\n")
    if not best:
        print("no trial completed every training run: no best parameters")
        return
    t = best[0]
    done = [r[metric] for r in held_out[t.number] if r["outcome"] == "completed"]
    shown = f"{sum(done) / len(done):.4g}" if done else "-"
    print(f"best trial {t.number}: {t.params}; training value {t.values[0]:.4g}")
    print(f"held out: {len(done)}/{len(held_out[t.number])} completed, mean {metric} {shown}")
    print(f"wrote {files[0]}, trials.csv and tune.json in {args.out}")


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """The trials' rows as CSV, a header first."""
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _tuned_toml(config: Any, trial: Any, text: str) -> str:
    """The scenario file of ``trial``'s parameters (``text``: the base with the --set)."""
    from bimanual.experiments import tuning
    from bimanual.experiments.space import overrides_of

    point = tuning.point_of(trial, config.params)
    overrides = {
        "controller.name": config.controller,
        **overrides_of(config.base, config.params, point),
    }
    return tuning.scenario_toml(
        text, overrides, f"tuned: study {config.study_name}, trial {trial.number}"
    )


def _set_overrides(args: argparse.Namespace) -> dict[str, Any]:
    from bimanual.scenario.overrides import parse_overrides

    return parse_overrides(args.set)
