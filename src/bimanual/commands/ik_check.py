"""``bimanual ik-check``: the paper's IK precision experiment (Fig. 5), paper or CLIK form."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from bimanual import arguments
from bimanual.experiments.ik_precision import (
    MODES,
    IkPrecisionConfig,
    check_size,
    run,
    write_results,
)
from bimanual.rundir import RunDir


def register(subparsers: Any) -> None:
    """Add the ``ik-check`` parser."""
    defaults = IkPrecisionConfig()
    parser = subparsers.add_parser(
        "ik-check",
        help="IK precision on back-and-forth Y commands (paper Fig. 5)",
        description=(
            "Drive the left arm's IK with device-sampled back-and-forth Y commands and report "
            "the Cartesian error between commanded and achieved hand positions."
        ),
    )
    parser.add_argument(
        "--trials", type=arguments.count, default=defaults.trials, help="number of trials"
    )
    parser.add_argument("--mode", choices=MODES, default=defaults.mode, help="IK form")
    parser.add_argument(
        "--seed", type=arguments.seed, default=defaults.seed, help="seed of the draws"
    )
    parser.add_argument("--out", type=Path, default=Path("runs/ik-check"), help="output dir")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the run already in --out, if any"
    )
    parser.add_argument(
        "--duration", type=arguments.positive, default=defaults.duration_s, help="trial length [s]"
    )
    parser.add_argument(
        "--velocity-cutoff-hz",
        type=arguments.nonnegative,
        default=defaults.velocity_cutoff_hz,
        help="low-pass cut-off of the velocity estimate [Hz]; 0 = raw backward difference",
    )
    parser.add_argument(
        "--noise-std-m",
        type=arguments.nonnegative,
        default=defaults.noise_std_m,
        help="device noise [m]",
    )
    parser.add_argument(
        "--quantum-m",
        type=arguments.nonnegative,
        default=defaults.quantum_m,
        help="device count [m]; 0 = off",
    )
    parser.set_defaults(func=run_command)


def run_command(args: argparse.Namespace) -> int:
    """Run the experiment, write ``summary.json`` and the figure, print the headline."""
    config = IkPrecisionConfig(
        trials=args.trials,
        mode=args.mode,
        seed=args.seed,
        duration_s=args.duration,
        velocity_cutoff_hz=args.velocity_cutoff_hz,
        noise_std_m=args.noise_std_m,
        quantum_m=args.quantum_m,
    )
    check_size(config)
    run_dir = RunDir.open(args.out, args.overwrite)  # checked before computing
    summary, trials = run(config)
    paths = write_results(summary, trials, run_dir)
    print(
        f"ik-check {config.mode}: {config.trials} trials, "
        f"max error {summary['max_error_m']:.3e} m, "
        f"mean error {summary['mean_error_m']:.3e} m, joints within limits: "
        f"{summary['all_joints_within_limits']}, clipped samples: {summary['n_clipped']}"
    )
    print(decomposition_lines(summary))
    for path in paths:
        print(f"wrote {path}")
    return 0


def decomposition_lines(summary: dict[str, Any]) -> str:
    """The Fig. 5 decomposition: filtered-command error, the filter's lag, predicted error."""
    d, lag = summary["decomposition"], summary["decomposition"]["lag_filter_measured_s"]
    open_loop = summary["mode"] == "paper"
    own = (
        "(the IK's own integration error)"
        if open_loop
        else "(CLIK feeds the raw command back: this is the filter's lag)"
    )
    predicted = f"predicted max error A w tau_g {d['predicted_max_error_m']:.3e} m"
    verdict = (
        f"against {summary['max_error_m']:.3e} m measured (worst trial off by "
        f"{d['max_abs_error_minus_prediction_m']:.1e} m)"
        if open_loop
        else "for the open loop; CLIK's raw-command error does not carry the lag"
    )
    return (
        f"  error against the filtered command {own}: max {d['max_error_vs_filtered_m']:.3e} m\n"
        f"  velocity filter lag measured {1e3 * lag['mean']:.3f} ms "
        f"({1e3 * lag['min']:.3f}-{1e3 * lag['max']:.3f} over trials), 1/(2 pi f_c) = "
        f"{1e3 * d['lag_time_constant_s']:.3f} ms; hand behind the raw command "
        f"{1e3 * d['lag_hand_measured_s']['mean']:.3f} ms\n"
        f"  {predicted} {verdict}"
    )
