"""``bimanual duel``: tune controllers on the same budget, compare them on held-out operators."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from bimanual.arguments import add_backend_arguments
from bimanual.commands.tune import (
    add_study_arguments,
    engine_of,
    on_plant,
    open_out,
    study_config,
)
from bimanual.experiments import cluster
from bimanual.rundir import SUMMARY
from bimanual.scenario.overrides import CONFIGS


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``duel`` command."""
    parser = subparsers.add_parser(
        "duel",
        help="tune controllers with the same budget, compare them on held-out operators",
        description="Tune every --controller with the same trials, seed, objective and "
        "training operators (its space: SPACE_DIR/NAME.toml), run each one's best on the "
        "held-out operators and report paired statistics, a Pareto figure and a verdict.",
    )
    parser.add_argument(
        "--controller",
        action="append",
        required=True,
        metavar="NAME",
        help="a tuned controller (twice or more; the first is the reference)",
    )
    parser.add_argument(
        "--space-dir",
        type=Path,
        default=CONFIGS / "tuning",
        help="folder of the space files NAME.toml (default: the packaged tuning/, "
        "configs/tuning in a checkout)",
    )
    parser.add_argument("--out", type=Path, default=Path("runs/duel"), help="output folder")
    add_study_arguments(parser)
    add_backend_arguments(parser, "every trial and held-out run")
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="clear --out first and start the studies afresh (without it, the same command "
        "resumes them; a --storage URL's studies are kept and resumed either way)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Tune each controller (resuming stored studies), evaluate, write the report."""
    from tqdm import tqdm

    from bimanual.errors import InputError
    from bimanual.experiments import tuning
    from bimanual.experiments.space import expand_operators

    if len(set(args.controller)) < 2 or len(set(args.controller)) != len(args.controller):
        raise InputError("duel needs two or more different --controller")
    engine = engine_of(args)
    # Every argument is checked before --out is touched (--overwrite clears it).
    configs = {
        c: on_plant(study_config(args, c, args.space_dir / f"{c}.toml", f"duel-{c}"), engine)
        for c in args.controller
    }
    test = expand_operators(args.test_operators, "--test-operators")
    run_dir = open_out(args, "duel", SUMMARY, "controllers")
    studies, best, held_out = {}, {}, {}
    with cluster.dask_client(args.workers, args.scheduler, args.connect_timeout) as client:
        print(cluster.describe(client))
        for c, config in configs.items():
            done = len(tuning.completed(tuning.open_study(config)))
            with tqdm(
                total=config.trials, initial=min(done, config.trials), desc=c, unit="trial"
            ) as bar:
                studies[c] = tuning.tune(
                    config, client, lambda t: bar.update(t.state == tuning.COMPLETE)
                )
            trials = tuning.best_trials(studies[c])
            best[c] = trials[0] if trials else None
            if trials:
                scenario = tuning.tuned_scenario(config, trials[0])
                held_out[c] = tuning.evaluate(client, scenario, test, engine)
    result = summarise(args, configs, studies, best, held_out, test)
    write(run_dir, result, configs, studies, best)
    print(f"\n{result['verdict']}\nwrote {args.out / 'report.md'}, summary.json, pareto.png")
    return 0


def summarise(
    args: argparse.Namespace,
    configs: dict[str, Any],
    studies: dict[str, Any],
    best: dict[str, Any],
    held_out: dict[str, Any],
    test: list[str],
) -> dict[str, Any]:
    """Everything ``summary.json`` holds."""
    from bimanual.experiments import duel

    first = next(iter(configs.values()))
    objective = first.objective
    complete = {c: r for c, r in held_out.items() if r}
    error = duel.paired(complete, objective.metric) if len(complete) == len(configs) else None
    effort = duel.paired(complete, objective.effort_metric) if error is not None else None
    return {
        "command": "duel",
        "backend": first.backend,
        **({} if first.engine is None else {"engine": first.engine.model_dump(mode="json")}),
        "controllers": list(configs),
        "scenario": str(args.scenario),
        "set": list(args.set),
        "trials": first.trials,
        "seed": first.seed,
        "objective": vars(objective),
        "train_operators": list(first.train),
        "test_operators": test,
        "storage": first.storage,
        "best": {
            c: None
            if t is None
            else {
                "trial": t.number,
                "value": t.values[0],
                "params": t.params,
                "outcomes": duel.outcomes(held_out[c]),
            }
            for c, t in best.items()
        },
        "held_out": held_out,
        "outcome_statistics": duel.outcome_statistics(complete) if complete else None,
        "error": error,
        "effort": effort,
        "verdict": duel.verdict(error, effort, len(test)),
    }


def write(
    run_dir: Any,
    result: dict[str, Any],
    configs: dict[str, Any],
    studies: dict[str, Any],
    best: dict[str, Any],
) -> None:
    """The best scenarios, ``pareto.png`` (with its CSV), ``report.md``, then
    ``summary.json`` last, each renamed into place when whole."""
    from bimanual.experiments import duel, tuning
    from bimanual.report import sweep_figures

    out = run_dir.path
    trials, chosen, held = {}, {}, {}
    metric, effort = result["objective"]["metric"], result["objective"]["effort_metric"]
    for c, study in studies.items():
        rows = [
            t.user_attrs for t in tuning.completed(study) if not t.user_attrs.get("failed_runs")
        ]
        trials[c] = ([r["error"] for r in rows], [r["effort"] for r in rows])
        if best[c] is not None:
            chosen[c] = (best[c].user_attrs["error"], best[c].user_attrs["effort"])
            done = [r for r in result["held_out"][c] if r["outcome"] == "completed"]
            if done:
                held[c] = (
                    sum(r[metric] for r in done) / len(done),
                    sum(r[effort] for r in done) / len(done),
                )
            scenario = tuning.tuned_scenario(configs[c], best[c])
            run_dir.write_text(
                f"best-{c}.toml",
                tuning.scenario_toml(
                    json_to_toml(scenario.raw), {}, "", name=f"{scenario.config.name}-duel-{c}"
                ),
            )
    sweep_figures.pareto(trials, chosen, held, (metric, effort), out / "pareto.png")
    run_dir.write_text("report.md", duel.markdown(result))
    stamped = {"run_id": run_dir.run_id, **result}
    run_dir.write_text(SUMMARY, json.dumps(stamped, indent=2, default=str) + "\n")


def json_to_toml(raw: Any) -> str:
    """A scenario's content as TOML text (comments are not kept: see the tune command's)."""
    import tomlkit

    return tomlkit.dumps(raw)
