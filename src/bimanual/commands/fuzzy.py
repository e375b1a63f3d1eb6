"""``bimanual fuzzy``: control surfaces and evaluation of ``.fis`` rule bases, and the
calibration of the scheduler's input scales (``fuzzy calibrate``)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bimanual import arguments
from bimanual.errors import InputError
from bimanual.fuzzy.fis_io import read_fis, resolve_fis
from bimanual.fuzzy.surface import save_surface
from bimanual.fuzzy.system import DEFUZZ_METHODS, FuzzySystem
from bimanual.rundir import check_file_out, write_atomic
from bimanual.scenario.overrides import PAPER, add_scenario

if TYPE_CHECKING:
    from collections.abc import Sequence

    from bimanual.experiments.calibration import Calibration, TaskCalibration


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``fuzzy surface``, ``fuzzy eval`` and ``fuzzy calibrate``."""
    parser = subparsers.add_parser("fuzzy", help="fuzzy rule bases: surfaces, evaluation")
    sub = parser.add_subparsers(dest="fuzzy_command", metavar="SUBCOMMAND", required=True)
    surf = sub.add_parser("surface", help="save the control surface of a .fis as a PNG")
    surf.add_argument("fis", help="a .fis file or a shipped name (paper_dkp, paper_dkd)")
    surf.add_argument("--out", help="PNG path (default: <name>_surface.png)")
    surf.add_argument("--output", type=arguments.count, default=1, help="1-based output number")
    surf.add_argument(
        "--points",
        type=arguments.integer(2, arguments.MAX_GRID_POINTS),
        default=61,
        help="grid points per input",
    )
    surf.add_argument("--defuzz", choices=DEFUZZ_METHODS, help="override the file's method")
    surf.set_defaults(func=run_surface)
    ev = sub.add_parser("eval", help="evaluate a .fis at input vectors")
    ev.add_argument("fis", help="a .fis file or a shipped name")
    ev.add_argument("inputs", nargs="+", help="input vectors, comma-separated, e.g. 0.2,0.5")
    ev.add_argument("--defuzz", choices=DEFUZZ_METHODS, help="override the file's method")
    ev.set_defaults(func=run_eval)
    _register_calibrate(sub)


def _register_calibrate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    cal = sub.add_parser(
        "calibrate",
        help="set a fuzzy scheduler's input scales from a fixed-gain run's errors; write a "
        "scenario",
        description="Joint space (fuzzy-pd-ff): run pd-ff at Kp0/Kd0 on seeded human-like "
        "training operators and set e_scale_rad and de_scale_rad_per_s per joint at a "
        "percentile of |e| and |de|, in controller.fuzzy and controller.gain_schedule. Task "
        "space (fuzzy-grasp): run fuzzy-grasp at kappa = delta = 1 (grasp-impedance) and set "
        "controller.fuzzy_grasp's four *_scale_* at a percentile of the palm's position and "
        "orientation errors and their rates. Write a scenario file that extends the given one "
        "and holds only these differences.",
    )
    add_scenario(cal, PAPER)  # the paper's scales are what it calibrates
    cal.add_argument(
        "--controller",
        choices=CALIBRATED,
        help="the scheduler to calibrate (default: the scenario's controller.name if it is "
        "fuzzy-grasp, else fuzzy-pd-ff)",
    )
    cal.add_argument(
        "--training-seeds",
        default="1000-1009",
        help="training operators' seeds, N-M or a comma list, disjoint from the evaluation "
        "operators' 1..999 (default 1000-1009)",
    )
    cal.add_argument("--percentile", type=float, default=90.0, help="in (0, 100] (default 90)")
    cal.add_argument(
        "--duration", type=arguments.positive, help="seconds per training run (default: scenario)"
    )
    cal.add_argument(
        "--out",
        type=Path,
        help="scenario to write (default: <scenario>-calibrated, or <scenario>-grasp-calibrated "
        "for fuzzy-grasp)",
    )
    cal.set_defaults(func=run_calibrate)


def _load(name: str, defuzz: str | None) -> FuzzySystem:
    system = read_fis(resolve_fis(name))
    return system.with_defuzz(defuzz) if defuzz else system


def run_surface(args: argparse.Namespace) -> int:
    """Write the PNG and print its path."""
    system = _load(args.fis, args.defuzz)
    name = f"{Path(args.fis).stem}_surface.png"
    out = Path(args.out) if args.out else Path(name)
    if out.is_dir():  # a folder: the figure under its default name in it
        out = out / name
    check_file_out(out)  # before computing; the PNG is renamed into place when whole
    print(save_surface(system, out, output=args.output - 1, n=args.points))
    return 0


def run_eval(args: argparse.Namespace) -> int:
    """Print one line of outputs per input vector."""
    system = _load(args.fis, args.defuzz)
    try:
        x = np.array([[float(v) for v in item.split(",")] for item in args.inputs])
    except ValueError:
        raise InputError("inputs must be comma-separated numbers, e.g. 0.2,0.5") from None
    for row, y in zip(x, system.evaluate(x), strict=True):
        print(" ".join(f"{v:g}" for v in row), "->", " ".join(f"{v:.10g}" for v in y))
    return 0


def run_calibrate(args: argparse.Namespace) -> int:
    """Calibrate, print the scales and ZO shares, write the calibrated scenario."""
    from bimanual.experiments import calibration as cal
    from bimanual.scenario.loading import load_scenario

    seeds = cal.parse_seeds(args.training_seeds)
    cal.check_seeds(seeds)
    cal.check_percentile(args.percentile)
    if args.duration is not None and not args.duration > 0.0:
        raise InputError(f"--duration must be > 0, got {args.duration:g}")
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = scenario.with_overrides({"time.duration_s": args.duration})
    task = _calibrated(args, scenario.config.controller.name) == cal.TASK_CONTROLLER
    suffix = "-grasp-calibrated" if task else "-calibrated"
    out = args.out or args.scenario.with_name(f"{args.scenario.stem}{suffix}.toml")
    check_file_out(out)  # before the training runs
    result: Calibration | TaskCalibration
    if task:
        result = cal.calibrate_task(scenario, seeds, args.percentile)
        _print_task_calibration(result)
        header = _task_header(args, seeds, out, result)
    else:
        result = cal.calibrate(scenario, seeds, args.percentile)
        _print_calibration(result, scenario.follower.joint_names)
        header = _header(args, seeds, out, result)
    text = cal.calibrated_toml(args.scenario, out, result, scenario, header)

    def write(path: Path) -> None:
        path.write_text(text, encoding="utf-8")
        load_scenario(path)  # what is written must load, before it replaces the file

    write_atomic(out, write)
    print(f"wrote {out}")
    return 0


#: The schedulers ``fuzzy calibrate`` calibrates: joint space, task space.
CALIBRATED = ("fuzzy-pd-ff", "fuzzy-grasp")


def _calibrated(args: argparse.Namespace, scenario_controller: str) -> str:
    """The scheduler to calibrate: ``--controller``, else the scenario's own if it is
    fuzzy-grasp, else fuzzy-pd-ff."""
    if args.controller is not None:
        return str(args.controller)
    return scenario_controller if scenario_controller == CALIBRATED[1] else CALIBRATED[0]


def _command(args: argparse.Namespace, seeds: tuple[int, ...], out: Path) -> str:
    """The command line that writes ``out`` again."""
    from bimanual.experiments.calibration import format_seeds

    duration = f" --duration {args.duration:g}" if args.duration is not None else ""
    controller = f" --controller {args.controller}" if args.controller is not None else ""
    return (
        f"bimanual fuzzy calibrate --scenario {args.scenario}{controller} --training-seeds "
        f"{format_seeds(seeds)} --percentile {args.percentile:g}{duration} --out {out}"
    )


def _task_header(
    args: argparse.Namespace, seeds: tuple[int, ...], out: Path, result: TaskCalibration
) -> list[str]:
    e, de = result.leaves_zero[:2], result.leaves_zero[2:]
    return [
        f"{args.scenario.name} with fuzzy-grasp's input scales calibrated, written by",
        f"  {_command(args, seeds, out)}",
        "It extends that file and holds only its differences: name, description and",
        "controller.fuzzy_grasp's four *_scale_* inputs. `bimanual scenario show` resolves it.",
        f"Training ticks outside ZO: errors {float(np.mean(e)):.0%}, rates "
        f"{float(np.mean(de)):.0%} (mean of position and orientation).",
        "",
    ]


def _print_task_calibration(result: TaskCalibration) -> None:
    """One line per input: its key, scale, and the share of training ticks outside ZO."""
    from bimanual.experiments.calibration import TASK_SCALE_KEYS

    print(
        f"{result.how()}; {result.n_ticks} ticks; outcomes: "
        + ", ".join(sorted(set(result.outcomes)))
    )
    print(f"{'controller.fuzzy_grasp.':<40}{'scale':>10}{'out of ZO':>11}")
    rounded = result.rounded()
    for k, key in enumerate(TASK_SCALE_KEYS):
        floor = " (floor)" if result.floored[k] else ""
        print(f"{key:<40}{rounded[k]:>10.3g}{result.leaves_zero[k]:>11.1%}{floor}")


def _header(
    args: argparse.Namespace, seeds: tuple[int, ...], out: Path, result: Calibration
) -> list[str]:
    e, de = float(np.mean(result.e_leaves_zero)), float(np.mean(result.de_leaves_zero))
    return [
        f"{args.scenario.name} with the input scales calibrated, written by",
        f"  {_command(args, seeds, out)}",
        "It extends that file and holds only its differences: name, description and the",
        "scales of every table that judges the same errors (controller.fuzzy and",
        "controller.gain_schedule: e_scale_rad, de_scale_rad_per_s). `bimanual scenario show`",
        "resolves it.",
        f"Training ticks outside ZO (joint mean): |e| {e:.0%}, |de| {de:.0%}.",
        "",
    ]


def _print_calibration(result: Calibration, names: Sequence[str]) -> None:
    """One line per joint: scales, and the share of training ticks outside ZO."""
    print(
        f"{result.how()}; {result.n_ticks} ticks; outcomes: "
        + ", ".join(sorted(set(result.outcomes)))
    )
    print(f"{'joint':<18}{'e_scale [rad]':>14}{'de_scale [rad/s]':>18}{'|e| out of ZO':>15}"
          f"{'|de| out of ZO':>16}")  # fmt: skip
    e, de = result.rounded()
    for j, name in enumerate(names):
        floor = " (floor)" if result.e_floored[j] or result.de_floored[j] else ""
        print(
            f"{name:<18}{e[j]:>14.3g}{de[j]:>18.3g}{result.e_leaves_zero[j]:>15.1%}"
            f"{result.de_leaves_zero[j]:>16.1%}{floor}"
        )
    print(
        f"{'mean':<18}{'':>14}{'':>18}{np.mean(result.e_leaves_zero):>15.1%}"
        f"{np.mean(result.de_leaves_zero):>16.1%}"
    )
