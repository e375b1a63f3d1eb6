"""Command-line value types: a bad value is refused by the parser, naming the option.

Each function here is an ``argparse`` ``type=``: it converts the text or raises
:class:`argparse.ArgumentTypeError`, which the parser reports as one line with exit status 2
(``bimanual CMD: error: argument --seed: must be an integer >= 0, got '-1'``), before any
work starts.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

#: Most grid points per input of a plotted surface (a 1000 x 1000 grid is 1e6 inferences).
MAX_GRID_POINTS = 1000


def integer(low: int, high: int | None = None) -> Callable[[str], int]:
    """An integer in ``[low, high]`` (``high`` None: no upper bound)."""
    bound = f">= {low}" if high is None else f"in {low}..{high}"

    def convert(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer {bound}, got {text!r}") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be an integer {bound}, got {text!r}")
        return value

    convert.__name__ = "integer"  # argparse names the type in its own messages
    return convert


def real(
    low: float = -math.inf, high: float = math.inf, *, strict: bool = False
) -> Callable[[str], float]:
    """A finite float ``>= low`` (``> low`` with ``strict``) and ``<= high``."""
    bound = "" if low == -math.inf else f" {'>' if strict else '>='} {low:g}"
    if high != math.inf:
        bound += f"{' and' if bound else ''} <= {high:g}"

    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number{bound}, got {text!r}") from None
        bad = value < low or (strict and value == low) or value > high
        if not math.isfinite(value) or bad:
            raise argparse.ArgumentTypeError(f"must be a finite number{bound}, got {text!r}")
        return value

    convert.__name__ = "real"
    return convert


#: A seed of numpy's generators: an integer >= 0.
seed = integer(0)
#: A count of at least one (trials, operators, processes).
count = integer(1)
#: A TCP/UDP port; 0 lets the system choose one.
port = integer(0, 65535)
#: A finite float > 0 (a duration, a rate).
positive = real(0.0, strict=True)
#: A finite float >= 0 (a cut-off where 0 is off, a noise).
nonnegative = real(0.0)


def add_overrides(parser: argparse.ArgumentParser, what: str = "") -> None:
    """The commands' ``--set KEY=VALUE`` option (repeatable; values in TOML syntax).

    ``what`` ends the help text (``"for every variant"``, an example...).
    """
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value (TOML syntax)" + (f" {what}" if what else ""),
    )


def add_backend_arguments(parser: argparse.ArgumentParser, runs: str) -> None:
    """``--backend`` and ``--engine``: the plant of ``runs`` (a phrase, for the help)."""
    parser.add_argument(
        "--backend",
        choices=("analytic", "mujoco"),
        default="analytic",
        help=f"the plant of {runs}: the analytic model (default) or MuJoCo with the official "
        "iCub (needs the [mujoco] extra)",
    )
    parser.add_argument(
        "--engine", type=Path, help="MuJoCo engine file (default: configs/engine/mujoco.toml)"
    )


def check_engine_option(args: argparse.Namespace) -> None:
    """Refuse ``--engine`` without ``--backend mujoco``, in one line."""
    if args.backend != "mujoco" and args.engine is not None:
        from bimanual.errors import InputError

        raise InputError("--engine: the MuJoCo backend's option (with --backend mujoco)")
