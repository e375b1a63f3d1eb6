"""``bimanual simulate``: run one scenario and write its run directory."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from bimanual.arguments import add_backend_arguments, add_overrides, check_engine_option, count
from bimanual.errors import InputError
from bimanual.interrupts import Interrupts
from bimanual.rundir import RunDir
from bimanual.scenario.overrides import add_scenario, parse_overrides

#: The scenario key of a run's length.
DURATION = "time.duration_s"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` command."""
    parser = subparsers.add_parser(
        "simulate",
        help="run a scenario and write timeseries.parquet and summary.json",
        description="Run the bimanual closed loop for one scenario and save a run directory.",
    )
    add_scenario(parser)
    parser.add_argument("--controller", help="a registered controller (default: the scenario's)")
    parser.add_argument(
        "--operator",
        help="a CSV recording (t,x,y,z), run for its length unless --set time.duration_s, or "
        "a named source, e.g. 'human:seed=3' or "
        "'back-and-forth:amplitude_m=0.03,period_s=3'",
    )
    add_overrides(parser, "e.g. --set follower.plant.payload_kg=0.3")
    add_backend_arguments(parser, "the run")
    parser.add_argument("--out", type=Path, default=Path("runs/simulate"), help="run directory")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the run already in --out, if any"
    )
    parser.add_argument(
        "--record-every",
        type=count,
        default=1,
        metavar="N",
        help="write every N-th tick (and the last) to timeseries.parquet; the summary's "
        "metrics are computed on every tick whatever N (default 1)",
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
    from bimanual.operator import parse_operator_spec
    from bimanual.scenario.loading import load_scenario
    from bimanual.sim.run import check_run_size
    from bimanual.sim.stream import disk_need

    overrides = parse_overrides(args.set)
    source = None if args.operator is None else parse_operator_spec(args.operator)
    scenario = _replay_length(load_scenario(args.scenario), source, overrides)
    if overrides:
        scenario = scenario.with_overrides(overrides)
    if args.controller:
        scenario = scenario.with_controller(args.controller)
    mujoco = args.backend == "mujoco"
    if mujoco and args.record_every != 1:
        raise InputError(
            "--record-every: the analytic backend's option (mujoco records every tick)"
        )
    check_engine_option(args)
    check_run_size(scenario, streamed=not mujoco, record_every=args.record_every)
    # --out is checked (a writable directory, room for the recording, no other run's files)
    # before anything is computed.
    run_dir = RunDir.open(
        args.out,
        args.overwrite,
        need_bytes=disk_need(scenario, args.record_every),
        need_fix="decimate it (--record-every N) or shorten time.duration_s",
    )
    if mujoco:
        summary = _run_engine(args, scenario, source, run_dir, interrupts)
    else:
        summary = _run_analytic(args, scenario, source, run_dir, interrupts)
    err = summary["distance_error"]
    print(
        f"{args.backend}, {summary['controller']}: {summary['outcome']} "
        f"after {summary['duration_s']:.3f} s; "
        f"distance error mean |e| {err['mean_abs_m']:.3e} m, max {err['max_abs_m']:.3e} m; "
        f"{summary['real_time_factor']:.0f}x real time"
    )
    print(f"wrote {run_dir.path / 'timeseries.parquet'} and {run_dir.path / 'summary.json'}")
    if summary["outcome"] != "completed":
        print(json.dumps(summary["events"]))
    if interrupts.signum is not None:
        print(f"bimanual simulate: interrupted by {interrupts.name}", file=sys.stderr)
        return 128 + interrupts.signum
    return 0


def _replay_length(scenario: Any, source: Any, overrides: dict[str, Any]) -> Any:
    """A recorded operator (a CSV file) lasts its recording unless ``--set`` says otherwise.

    A replayed session then runs as long as it was recorded, so its metrics are the
    session's; a synthetic source keeps the scenario's ``time.duration_s``.
    """
    from bimanual.operator.replay import CsvReplay

    if not isinstance(source, CsvReplay) or DURATION in overrides:
        return scenario
    print(
        f"duration: the recording's {source.duration_s:.3f} s "
        f"(--set {DURATION}=SECONDS to run another length)"
    )
    return scenario.with_overrides({DURATION: source.duration_s})


def _run_analytic(
    args: argparse.Namespace, scenario: Any, source: Any, run_dir: RunDir, interrupts: Interrupts
) -> dict[str, Any]:
    """The compiled loop, its recording streamed into ``run_dir``; the summary written last."""
    from bimanual.compile_stage import CompileWatch
    from bimanual.report.figures import overview
    from bimanual.sim.stream import TIMESERIES, read_results, simulate_streamed

    with CompileWatch():  # shown on the first run only, while the tick compiles
        run = simulate_streamed(scenario, run_dir, source, interrupts.requested, args.record_every)
    if args.plot:  # from the file (strided: a long run's figure never holds it all)
        results = read_results(run_dir.path / TIMESERIES, scenario, run.outcome)
        run_dir.write("overview.png", lambda p: overview(results).savefig(p, dpi=120, format="png"))
    return run.save_summary(run_dir)


def _run_engine(
    args: argparse.Namespace, scenario: Any, source: Any, run_dir: RunDir, interrupts: Interrupts
) -> dict[str, Any]:
    """MuJoCo (in chunks, so an interrupt keeps its data); the run directory written after."""
    from bimanual.backends.mujoco import load_engine_config, simulate_engine
    from bimanual.compile_stage import CompileWatch
    from bimanual.report.figures import overview

    config = load_engine_config(args.engine)
    with CompileWatch():  # shown on the first run only, while the compiled loop compiles
        results = simulate_engine(scenario, config, source, stop=interrupts.requested)
    if args.plot:  # before the summary, which is written last
        run_dir.write("overview.png", lambda p: overview(results).savefig(p, dpi=120, format="png"))
    results.save(run_dir)
    return results.summary()
