"""The ``bimanual`` command line: discovers the subcommands in :mod:`bimanual.commands`."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

from bimanual import __version__, commands
from bimanual.errors import InputError


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with one subparser per module in ``bimanual.commands``."""
    parser = argparse.ArgumentParser(
        prog="bimanual",
        description="Human-robot collaborative bimanual manipulation on a virtual iCub.",
    )
    parser.add_argument("--version", action="version", version=f"bimanual {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; bad input ends with a one-line message on stderr and exit status 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (InputError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        print(f"bimanual {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"bimanual {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
