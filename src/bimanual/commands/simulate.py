"""``bimanual simulate``: run one scenario and write its run directory."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from bimanual.arguments import add_overrides
from bimanual.interrupts import Interrupts
from bimanual.rundir import RunDir
from bimanual.sim.overrides import DEFAULT_SCENARIO, parse_overrides


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` command."""
    parser = subparsers.add_parser(
        "simulate",
        help="run a scenario and write timeseries.parquet and summary.json",
        description="Run the bimanual closed loop for one scenario and save a run directory.",
    )
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO, help="TOML file")
    parser.add_argument("--controller", help="a registered controller (default: the scenario's)")
    parser.add_argument(
        "--operator",
        help="a CSV recording (t,x,y,z) or a named source, e.g. 'human:seed=3' or "
        "'back-and-forth:amplitude=0.03,period=3'",
    )
    add_overrides(parser, "e.g. --set follower.plant.payload_kg=0.3")
    parser.add_argument(
        "--backend",
        choices=("analytic", "mujoco"),
        default="analytic",
        help="the plant: the analytic model (default) or MuJoCo with the official iCub "
        "(needs the [mujoco] extra)",
    )
    parser.add_argument(
        "--engine", type=Path, help="MuJoCo engine file (default: configs/engine/mujoco.toml)"
    )
    parser.add_argument("--out", type=Path, default=Path("runs/simulate"), help="run directory")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the run already in --out, if any"
    )
    parser.add_argument("--plot", action="store_true", help="also save overview.png")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the scenario; the run directory is written whatever the outcome.

    SIGINT, SIGTERM and SIGHUP, from the command's start on, end the run between chunks of
    the compiled loop; it is then saved (outcome ``interrupted``) and the command exits with
    128 + the signal's number.
    """
    with Interrupts() as interrupts:
        return _run(args, interrupts)


def _run(args: argparse.Namespace, interrupts: Interrupts) -> int:
    from bimanual.compile_stage import CompileWatch
    from bimanual.operator import parse_operator_spec
    from bimanual.report.figures import overview
    from bimanual.sim.results import Results
    from bimanual.sim.run import check_run_size, simulate
    from bimanual.sim.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    if args.set:
        scenario = scenario.with_overrides(parse_overrides(args.set))
    if args.controller:
        scenario = scenario.with_controller(args.controller)
    source = None if args.operator is None else parse_operator_spec(args.operator)
    check_run_size(scenario)
    # --out is checked (a writable directory, room for the recording, no other run's files)
    # before anything is computed.
    run_dir = RunDir.open(args.out, args.overwrite, need_bytes=scenario_disk_need(scenario))
    results: Results
    if args.backend == "mujoco":
        from bimanual.engine import load_engine_config, simulate_engine

        results = simulate_engine(scenario, load_engine_config(args.engine), source)
    else:
        with CompileWatch():  # shown on the first run only, while the tick compiles
            results = simulate(scenario, source, stop=interrupts.requested)
    if args.plot:  # before the summary, which is written last
        run_dir.write("overview.png", lambda p: overview(results).savefig(p, dpi=120, format="png"))
    out = results.save(run_dir)
    summary = results.summary()
    err = summary["distance_error"]
    print(
        f"{args.backend}, {summary['controller']}: {summary['outcome']} "
        f"after {summary['duration_s']:.3f} s; "
        f"distance error mean |e| {err['mean_abs_m']:.3e} m, max {err['max_abs_m']:.3e} m; "
        f"{summary['real_time_factor']:.0f}x real time"
    )
    print(f"wrote {out / 'timeseries.parquet'} and {out / 'summary.json'}")
    if summary["outcome"] != "completed":
        print(json.dumps(summary["events"]))
    if interrupts.signum is not None:
        print(f"bimanual simulate: interrupted by {interrupts.name}", file=sys.stderr)
        return 128 + interrupts.signum
    return 0


def scenario_disk_need(scenario: Any) -> float:
    """Disk for the run's recording: its raw size, a bound of the compressed parquet [bytes]."""
    from bimanual.sim.tick import N_COLUMNS

    return (scenario.n_ticks + 1) * N_COLUMNS * 8.0
