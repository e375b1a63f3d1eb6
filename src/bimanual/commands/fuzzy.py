"""``bimanual fuzzy``: control surfaces and evaluation of ``.fis`` rule bases."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bimanual.errors import InputError
from bimanual.fuzzy.fis_io import read_fis, resolve_fis
from bimanual.fuzzy.surface import save_surface
from bimanual.fuzzy.system import DEFUZZ_METHODS, FuzzySystem


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``fuzzy surface`` and ``fuzzy eval``."""
    parser = subparsers.add_parser("fuzzy", help="fuzzy rule bases: surfaces, evaluation")
    sub = parser.add_subparsers(dest="fuzzy_command", metavar="SUBCOMMAND", required=True)
    surf = sub.add_parser("surface", help="save the control surface of a .fis as a PNG")
    surf.add_argument("fis", help="a .fis file or a shipped name (paper_dkp, paper_dkd)")
    surf.add_argument("--out", help="PNG path (default: <name>_surface.png)")
    surf.add_argument("--output", type=int, default=1, help="1-based output number")
    surf.add_argument("--points", type=int, default=61, help="grid points per input")
    surf.add_argument("--defuzz", choices=DEFUZZ_METHODS, help="override the file's method")
    surf.set_defaults(func=run_surface)
    ev = sub.add_parser("eval", help="evaluate a .fis at input vectors")
    ev.add_argument("fis", help="a .fis file or a shipped name")
    ev.add_argument("inputs", nargs="+", help="input vectors, comma-separated, e.g. 0.2,0.5")
    ev.add_argument("--defuzz", choices=DEFUZZ_METHODS, help="override the file's method")
    ev.set_defaults(func=run_eval)


def _load(name: str, defuzz: str | None) -> FuzzySystem:
    system = read_fis(resolve_fis(name))
    return system.with_defuzz(defuzz) if defuzz else system


def run_surface(args: argparse.Namespace) -> int:
    """Write the PNG and print its path."""
    system = _load(args.fis, args.defuzz)
    out = Path(args.out) if args.out else Path(f"{Path(args.fis).stem}_surface.png")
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
