"""The ``bimanual`` command line: discovers the subcommands in :mod:`bimanual.commands`."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence
from typing import NoReturn

from bimanual import __version__, commands
from bimanual.errors import InputError


class _Parser(argparse.ArgumentParser):
    """A parser whose usage errors are one line (its subparsers are of this class too)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with one subparser per module in ``bimanual.commands``."""
    parser = _Parser(
        prog="bimanual",
        description="Human-robot collaborative bimanual manipulation on a virtual iCub.",
    )
    parser.add_argument("--version", action="version", version=f"bimanual {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def error_line(exc: BaseException) -> str | None:
    """The one line a user sees for ``exc``, or None if it is a bug (shown as a traceback).

    This is the one place that decides what is the user's error: the project's
    :class:`InputError`, an OS error on a path the user named (``--out`` on a full disk, a
    read-only folder), a file that is not text, input nested too deep to parse, and a run
    too large for this machine's memory.
    """
    if isinstance(exc, InputError):
        return str(exc)
    if isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else "error"
        return f"{where}: {exc.strerror or exc}"
    if isinstance(exc, UnicodeDecodeError):
        return f"not UTF-8 text: {exc.reason} at offset {exc.start}"
    if isinstance(exc, RecursionError):
        return "input nested too deep to read"
    if isinstance(exc, MemoryError):
        return f"out of memory ({exc}); try a shorter or smaller run"
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; bad input ends with a one-line message on stderr and exit status 2."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a usage error (one line, status 2), --help or --version
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"bimanual {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        line = error_line(exc)
        if line is None:
            raise
        print(f"bimanual {args.command}: error: {line}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
