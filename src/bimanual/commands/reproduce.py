"""``bimanual reproduce``: the paper's experiments, figures and report in one command."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from bimanual import arguments
from bimanual.rundir import RunDir
from bimanual.scenario.overrides import PAPER, add_scenario, scenario_file


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` command."""
    parser = subparsers.add_parser(
        "reproduce",
        help="reproduce the paper: IK precision, controller comparison, figures, report",
        description="Run the paper's experiments and write report.html, report.md, figures "
        "and summary.json.",
    )
    add_scenario(parser, PAPER)  # the paper's experiment as printed, whatever the default
    parser.add_argument("--out", type=Path, default=Path("runs/reproduce"), help="output folder")
    parser.add_argument(
        "--overwrite", action="store_true", help="clear the reproduction already in --out"
    )
    parser.add_argument("--quick", action="store_true", help="a small smoke-test version")
    parser.add_argument(
        "--humans", type=arguments.integer(2), help="seeded human-like operators (default 10)"
    )
    parser.add_argument(
        "--reactive",
        action="store_true",
        help="the seeded humans as reactive-human-N: arms that feel the rendered force "
        "(the scenario's [human_arm], [channel], [device.passivity]); the rows and the paired "
        "statistics add the human's effort",
    )
    parser.add_argument(
        "--processes", type=arguments.count, help="worker processes (default: CPU count)"
    )
    parser.add_argument(
        "--realistic",
        type=scenario_file,
        default="icub-realistic",
        help="the realistic follower's scenario, compared the same way (default %(default)s)",
    )
    parser.add_argument(
        "--no-realistic", action="store_true", help="skip the realistic follower's comparison"
    )
    parser.add_argument(
        "--no-contact",
        action="store_true",
        help="skip the section on contact physics (the comparison on MuJoCo)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the reproduction with a progress bar; print where the report is and the wall time."""
    from tqdm import tqdm

    from bimanual.compile_stage import CompileWatch
    from bimanual.errors import InputError
    from bimanual.experiments import comparison as cmp
    from bimanual.experiments.contact_section import mujoco_missing, planned_runs
    from bimanual.experiments.reproduction import (
        WRITES,
        ReproduceConfig,
        compile_kernels,
        phase_times,
        reproduce,
    )

    if args.humans is not None and args.humans < 2:
        raise InputError(f"--humans must be >= 2 for paired statistics, got {args.humans}")
    if args.processes is not None and args.processes < 1:
        raise InputError(f"--processes must be >= 1, got {args.processes}")
    if not args.scenario.is_file():
        raise InputError(f"{args.scenario}: no such scenario file")
    realistic = None if args.no_realistic else args.realistic
    if realistic is not None and not realistic.is_file():
        raise InputError(f"{realistic}: no such scenario file (or --no-realistic)")
    config = (
        ReproduceConfig.quick(args.scenario, args.out, realistic)
        if args.quick
        else ReproduceConfig(args.scenario, args.out, realistic=realistic)
    )
    if args.humans is not None:
        config = replace(config, n_humans=args.humans)
    if args.processes is not None:
        config = replace(config, processes=args.processes)
    if args.no_contact:
        config = replace(config, contact=False)
    if args.reactive:
        config = replace(config, reactive=True)
    total = (config.n_humans + 1) * len(cmp.CONTROLLERS) + 3  # + calibration, the IK pair
    if realistic is not None:  # the same comparison on the realistic follower
        total += (config.n_humans + 1) * len(cmp.CONTROLLERS)
    if config.contact and mujoco_missing() is None:  # the comparison on MuJoCo
        total += planned_runs(config.n_humans, config.smoke_test)
    # --out is checked before computing; an earlier reproduction there is refused, or with
    # --overwrite cleared first, so no old report stays beside new files.
    run_dir = RunDir.open(args.out, args.overwrite)
    run_dir.declare(*WRITES)  # cleared first with --overwrite
    with CompileWatch():  # a stage of its own on the first run, so the run bar's ETA is sane
        compile_kernels(config)
    with tqdm(total=total, desc="reproduce", unit="run") as bar:
        summary = reproduce(config, bar)
    run_dir.record()  # the report, figures and summary, so a later --overwrite removes them
    print(f"report: {config.out / 'report.html'} (and report.md, figures/, summary.json)")
    phases = phase_times(summary["phase_wall_times_s"])
    print(f"wall time: {summary['wall_time_s']:.1f} s ({phases})")
    return 0
