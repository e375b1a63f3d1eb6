"""``bimanual compile``: compile the numba kernels ahead of time, after an install."""

from __future__ import annotations

import argparse
import time

from bimanual import arguments
from bimanual.experiments.ahead import SETS, compile_ahead
from bimanual.scenario.overrides import CONFIGS, PAPER_SCENARIO


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``compile`` command."""
    parser = subparsers.add_parser(
        "compile",
        help="compile the numba kernels ahead of time (once after an install)",
        description="Compile, into numba's disk cache, the kernels that the reproduction "
        "(default) or every command runs, so that no later command compiles on its first "
        "run. A warm cache only loads them.",
    )
    parser.add_argument(
        "--set",
        dest="which",
        choices=SETS,
        default="reproduce",
        help="reproduce: what `bimanual reproduce` runs (default); all: also every "
        "controller, servo and IK mode, and the MuJoCo loop if its extra is installed",
    )
    parser.add_argument("--processes", type=arguments.count, default=2, help="processes (2)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compile the chosen set; say how many kernels it compiled and where they are kept."""
    from bimanual.compile_stage import CompileWatch, cache_folder
    from bimanual.errors import InputError

    if args.processes < 1:
        raise InputError(f"--processes must be >= 1, got {args.processes}")
    start = time.perf_counter()
    realistic = CONFIGS / "icub-realistic.toml"  # reproduce's defaults, with the paper's
    with CompileWatch() as watch:
        done = compile_ahead(args.which, args.processes, PAPER_SCENARIO, realistic)
    wall = time.perf_counter() - start
    print(
        f"compile --set {args.which}: {watch.compiled} kernels compiled in {wall:.0f} s "
        f"({', '.join(done)}); numba's cache: {cache_folder()}"
    )
    return 0
