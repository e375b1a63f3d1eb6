"""``bimanual compare``: any scenario variants, paired over seeded operators, with statistics."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from bimanual import arguments
from bimanual.arguments import add_overrides
from bimanual.rundir import RunDir
from bimanual.scenario.overrides import PAPER, add_scenario, parse_overrides

#: The plants ``--backend`` names (``both`` runs each).
BACKENDS = ("analytic", "mujoco")
#: The metric that ranks the variants on each plant (``--backend both``).
DEFAULT_RANK_METRIC = "steady_mean_abs_distance_error_m"

_EPILOG = """\
variants: 'LABEL: KEY=VALUE; KEY=VALUE' (values in TOML syntax), a controller's name, or
a control of the scenario's fuzzy controller (its [controller.fuzzy] table):
  fuzzy-floor           fixed gains at the fuzzy floor, Kp0 + dKp_max y_min (likewise Kd)
  fuzzy-max             fixed gains at the fuzzy maximum, Kp0 + dKp_max y_max
  fuzzy-mean            fixed gains at the fuzzy gains' time mean on the calibration's
                        training operators (human-1000..1009, run first)
  fuzzy-range-schedule  gain-schedule from the fuzzy floor over the fuzzy range
                        (dKp_max (y_max - y_min)), with the fuzzy table's input scales
(y_min, y_max: the rule bases' output range, computed from the rules and the
defuzzification). The first variant is the reference. Examples:
  bimanual compare --variant fuzzy-pd-ff --variant pd-ff
  bimanual compare --variant fuzzy-pd-ff --variant fuzzy-mean --variant fuzzy-range-schedule
  bimanual compare --variant fuzzy-pd-ff \\
      --variant 'fuzzy, centre of sets: controller.fuzzy.defuzz="centre-of-sets"' \\
      --set follower.plant.payload_kg=0.1 --humans 20
  bimanual compare --backend both --variant fuzzy-pd-ff --variant pd-ff --variant impedance
--backend both runs the comparison on each plant (OUT/analytic/, OUT/mujoco/, each a whole
comparison) and writes OUT/report.md: what carries over, the variants ranked on both plants
over the same operators, the rank correlation and the pairs whose order flips.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``compare`` command."""
    parser = subparsers.add_parser(
        "compare",
        help="compare scenario variants (controllers, rules, ball, operator) over operators",
        description="Run every variant on the same seeded human-like operators and report "
        "paired statistics against the first variant.",
        epilog=_EPILOG,
    )
    add_scenario(parser, PAPER)  # the published comparisons' base
    parser.add_argument(
        "--variant", action="append", default=[], metavar="VARIANT", help="a compared variant"
    )
    add_overrides(parser, "for every variant")
    parser.add_argument(
        "--humans", type=arguments.integer(2), default=10, help="seeded operators (default 10)"
    )
    parser.add_argument(
        "--no-scenario-operator",
        action="store_true",
        help="leave out the scenario's own operator (the paper's back-and-forth)",
    )
    parser.add_argument(
        "--reactive",
        action="store_true",
        help="the seeded humans as reactive-human-N: the same plans held by seeded arms that "
        "feel the rendered force (the scenario's [human_arm], [channel], [device.passivity]); "
        "runs.csv adds the human's effort (analytic backend only)",
    )
    parser.add_argument(
        "--processes", type=arguments.count, help="worker processes (default: CPU count)"
    )
    parser.add_argument(
        "--backend",
        choices=(*BACKENDS, "both"),
        default="analytic",
        help="the plant of every run: the analytic model (default), MuJoCo with the official "
        "iCub (needs the [mujoco] extra), or both, with what carries over between them",
    )
    parser.add_argument(
        "--rank-metric",
        default=DEFAULT_RANK_METRIC,
        metavar="COLUMN",
        help="with --backend both: the runs.csv column the plants' rankings use "
        "(default steady_mean_abs_distance_error_m; a metric of the comparison)",
    )
    parser.add_argument(
        "--engine", type=Path, help="MuJoCo engine file (default: configs/engine/mujoco.toml)"
    )
    parser.add_argument(
        "--save-runs",
        action="append",
        default=[],
        metavar="OPERATOR",
        help="also write every variant's whole run on OPERATOR ('paper back-and-forth', "
        "'human-3') as a run directory under OUT/runs/, for `bimanual view`",
    )
    parser.add_argument("--out", type=Path, default=Path("runs/compare"), help="output folder")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the comparison already in --out"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the comparison with a progress bar, print the main tables, write the files.

    With ``--backend both`` each plant's comparison goes into its own folder (``OUT/analytic``,
    ``OUT/mujoco``), then ``OUT/report.md`` says what carries over between them
    (:mod:`bimanual.experiments.carryover`) and ``OUT/summary.json`` is written last.
    """
    from tqdm import tqdm

    from bimanual.experiments.variants import compare, markdown, paired_overview, write
    from bimanual.sim.run import check_run_size

    configs = _configs(args)
    n_runs = 0
    for config in configs.values():
        n_runs += len(config.scenarios) * len(config.operators())  # checks every variant first
        for scenario in config.scenarios.values():  # a run too big is refused before the bar
            check_run_size(scenario)
        config.check_keep()
    # --out is checked (a writable folder, no other run's files, room for the saved runs)
    # before any run.
    run_dir = RunDir.open(
        args.out,
        args.overwrite,
        need_bytes=sum(_saved_runs_need(c) for c in configs.values()),
        need_fix="save fewer runs (--save-runs) or shorten time.duration_s",
    )
    saved: list[Path] = []
    results: dict[str, dict[str, Any]] = {}
    with tqdm(total=n_runs, desc="compare", unit="run") as bar:
        for plant, config in configs.items():
            out = run_dir if len(configs) == 1 else run_dir.sub(plant)

            def save(operator: str, variant: str, results: Any, out: RunDir = out) -> None:
                saved.append(results.save(out.sub(f"runs/{_slug(operator)}/{_slug(variant)}")))

            results[plant] = compare(config, lambda _run: bar.update(1), save)
            write(results[plant], out)
    for plant, result in results.items():
        if len(results) > 1:
            print(f"\n## {plant}\n")
        print(markdown(result, metrics=("mean_abs_m",)), end="")
        print("\n" + paired_overview(result), end="")
    if len(results) > 1:
        print("\n" + _write_carry_over(results, run_dir, args.rank_metric), end="")
        print(f"\nwrote {args.out / 'report.md'} (what carries over), summary.json and")
        print(f"  each plant's comparison under {args.out / 'analytic'}, {args.out / 'mujoco'}")
    else:
        print(f"\nwrote {args.out / 'report.md'}, runs.csv and summary.json")
    if saved:
        print(f"wrote {len(saved)} run directories under {args.out}: bimanual view them")
    return 0


def _configs(args: argparse.Namespace) -> dict[str, Any]:
    """The comparison of each plant ``--backend`` names, every option checked."""
    from bimanual.errors import InputError
    from bimanual.experiments.variants import CompareConfig, parse_variant
    from bimanual.scenario.loading import load_scenario

    if args.humans < 2:
        raise InputError(f"--humans must be >= 2 for paired statistics, got {args.humans}")
    if args.processes is not None and args.processes < 1:
        raise InputError(f"--processes must be >= 1, got {args.processes}")
    plants = BACKENDS if args.backend == "both" else (args.backend,)
    _check_rank_metric(args)
    if args.reactive and "mujoco" in plants:
        raise InputError("--reactive: the analytic backend's (MuJoCo makes its targets first)")
    if "mujoco" not in plants and args.engine is not None:
        raise InputError("--engine: the MuJoCo backend's option (with --backend mujoco or both)")
    engine = None
    if "mujoco" in plants:
        from bimanual.backends.mujoco import load_engine_config
        from bimanual.backends.mujoco.library import mujoco

        mujoco()  # the extra's one-line error before any work
        engine = load_engine_config(args.engine)
    base = load_scenario(args.scenario)
    if args.set:
        base = base.with_overrides(parse_overrides(args.set))
    variants = tuple(parse_variant(v) for v in args.variant)
    return {
        plant: CompareConfig(
            base,
            variants,
            args.humans,
            not args.no_scenario_operator,
            args.processes,
            tuple(args.save_runs),
            engine if plant == "mujoco" else None,
            args.reactive,
        )
        for plant in plants
    }


def _check_rank_metric(args: argparse.Namespace) -> None:
    """Refuse a ``--rank-metric`` that is not a compared metric, or without both plants."""
    from bimanual.errors import InputError
    from bimanual.experiments.variants import METRICS

    if args.rank_metric not in METRICS:
        raise InputError(
            f"--rank-metric {args.rank_metric!r}: not a compared metric ({', '.join(METRICS)})"
        )
    if args.backend != "both" and args.rank_metric != DEFAULT_RANK_METRIC:
        raise InputError("--rank-metric: ranks the two plants (with --backend both)")


def _write_carry_over(results: dict[str, dict[str, Any]], run_dir: RunDir, metric: str) -> str:
    """``report.md`` (what carries over, then where each plant's comparison is) and
    ``summary.json`` last; returns the section."""
    import json

    from bimanual.experiments.carryover import carry_over, markdown
    from bimanual.experiments.variants import provenance_markdown
    from bimanual.rundir import SUMMARY

    carry = carry_over(results, metric)
    section = markdown(carry)
    links = "\n".join(f"- {plant}: [{plant}/report.md]({plant}/report.md)" for plant in results)
    head = "# Paired comparison on both plants\n\nEach plant's whole comparison:\n\n"
    tail = "\n".join(provenance_markdown(results["analytic"]))
    run_dir.write_text("report.md", head + links + "\n\n" + section + "\n" + tail + "\n")
    summary = {
        "run_id": run_dir.run_id,
        "backend": "both",
        "carry_over": carry,
        "engine": results["mujoco"].get("engine"),
        "plants": {plant: f"{plant}/summary.json" for plant in results},
    }
    run_dir.write_text(SUMMARY, json.dumps(summary, indent=2, default=float) + "\n")
    return section


def _saved_runs_need(config: Any) -> float:
    """The disk the ``--save-runs`` directories take [bytes], a bound, checked before the runs;
    their recordings are held until every run is done, so their memory is checked too."""
    from bimanual.resources import check_memory
    from bimanual.sim.run import memory_need
    from bimanual.sim.stream import disk_need

    kept = len(set(config.keep))
    if not kept:
        return 0.0
    scenarios = list(config.scenarios.values())
    check_memory(
        kept * sum(memory_need(s) for s in scenarios),
        f"compare --save-runs: {kept * len(scenarios)} whole runs held until the end",
        "save fewer runs (--save-runs) or shorten time.duration_s",
    )
    return kept * sum(disk_need(s) for s in scenarios)


def _slug(label: str) -> str:
    """A folder name for a label: runs of other characters become one ``-``."""
    return re.sub(r"[^A-Za-z0-9._+-]+", "-", label).strip("-") or "run"
