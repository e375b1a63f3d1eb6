"""The ``bimanual`` command line: discovers the subcommands in :mod:`bimanual.commands`."""

from __future__ import annotations

import argparse
import difflib
import importlib
import pkgutil
import re
import sys
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

from bimanual import __version__, commands
from bimanual.errors import InputError

#: An example for each command's ``--help`` (its epilog) that does not write its own.
EXAMPLES = {
    "bimanual arm": "bimanual arm --pose zero --dq 0",
    "bimanual compile": "bimanual compile --set all",
    "bimanual crosscheck": "bimanual crosscheck --duration 2 --out runs/crosscheck",
    "bimanual duel": "bimanual duel --controller pd-ff --controller fuzzy-pd-ff --trials 20 "
    "--out runs/duel",
    "bimanual fuzzy calibrate": "bimanual fuzzy calibrate --scenario paper "
    "--out my-calibrated.toml",
    "bimanual fuzzy": "bimanual fuzzy surface paper_dkp --out dkp.png",
    "bimanual fuzzy eval": "bimanual fuzzy eval paper_dkp 0.2,0.5 0.9,0.1",
    "bimanual fuzzy surface": "bimanual fuzzy surface paper_dkp --out dkp.png",
    "bimanual ik-check": "bimanual ik-check --trials 10",
    "bimanual reproduce": "bimanual reproduce --quick --out runs/reproduce-quick",
    "bimanual scenario": "bimanual scenario list",
    "bimanual scenario check": "bimanual scenario check paper icub-realistic",
    "bimanual scenario list": "bimanual scenario list",
    "bimanual scenario schema": "bimanual scenario schema --out scenario.schema.json",
    "bimanual scenario show": "bimanual scenario show paper-calibrated",
    "bimanual simulate": "bimanual simulate --controller pd-ff --set time.duration_s=5 "
    "--out runs/fixed",
    "bimanual sweep": "bimanual sweep pd-ff-gains --out runs/sweep",
    "bimanual teleop": "bimanual teleop --scenario paper --duration 60",
    "bimanual tune": "bimanual tune --controller pd-ff --space pd-ff --trials 20 --out runs/tune",
    "bimanual view": "bimanual view runs/fixed runs/fuzzy",
}


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Every option's default after its help text, unless the text already states it.

    Raw descriptions keep the examples' lines; a default of None or False (a flag, or "the
    scenario's") says nothing, so it is left to the help text.
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "default" in text or action.default in (None, False, [], argparse.SUPPRESS):
            return text
        if not action.option_strings and action.nargs not in ("?", "*"):
            return text
        return f"{text} (default: %(default)s)"


class _Parser(argparse.ArgumentParser):
    """A parser whose usage errors are one line (its subparsers are of this class too),
    naming the closest valid choice when a choice is mistyped."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)
        if self.epilog is None and self.prog in EXAMPLES:
            self.epilog = f"example:\n  {EXAMPLES[self.prog]}"

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}{_choice_hint(message)}\n")


def _choice_hint(message: str) -> str:
    """``; did you mean 'X'?`` for argparse's ``invalid choice: 'Y' (choose from ...)``."""
    found = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
    if found is None:
        return ""
    close = difflib.get_close_matches(found[1], re.findall(r"'([^']*)'", found[2]), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with one subparser per module in ``bimanual.commands``."""
    parser = _Parser(
        prog="bimanual",
        description="Human-robot collaborative bimanual manipulation on a virtual iCub.",
        epilog="example:\n  bimanual simulate --out runs/fuzzy\n"
        "  bimanual COMMAND --help   (each command's options and an example)",
    )
    parser.add_argument("--version", action="version", version=f"bimanual {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def subparsers(parser: argparse.ArgumentParser) -> Iterator[argparse.ArgumentParser]:
    """``parser``'s subcommands' parsers, depth first (each parser once)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in dict.fromkeys(action.choices.values()):
                yield child
                yield from subparsers(child)


def _chosen(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The innermost subcommand's parser that ``args`` chose (``parser`` if none)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            child = action.choices.get(getattr(args, action.dest, None) or "")
            if child is not None:
                return _chosen(child, args)
    return parser


def _unknown_options(parser: argparse.ArgumentParser, extras: list[str]) -> str:
    """argparse's ``unrecognized arguments`` message, with the closest option for each."""
    options = [o for a in parser._actions for o in a.option_strings if o.startswith("--")]
    hints = []
    for token in extras:
        name = token.partition("=")[0]
        close = difflib.get_close_matches(name, options, n=1) if name.startswith("-") else []
        if close:
            hints.append(f"{name}: did you mean {close[0]}?")
    return f"unrecognized arguments: {' '.join(extras)}" + (
        f" ({'; '.join(hints)})" if hints else ""
    )


def parse(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """``parser.parse_args``, an unknown option's error naming the closest valid one."""
    args, extras = parser.parse_known_args(argv)
    if extras:
        _chosen(parser, args).error(_unknown_options(_chosen(parser, args), extras))
    return args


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
        args = parse(parser, argv)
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
