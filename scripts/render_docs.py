"""Render the numbers and tables that README.md and docs/*.md quote from their results files.

A number in the text is bound to a value of a committed results file (JSON, CSV or TOML) by
two HTML comments around it, invisible in rendered Markdown and kept by MkDocs::

    a tick of <!-- value: tick.json#rows[case=pd-ff].us_per_tick | .1f -->10.2<!-- /value --> us

Inside a Markdown table's cell the format's bar is escaped, ``<!-- value: FILE#PATH \\| .3g -->``,
or the table would take it for a cell's end.

A document may name a results file once, ``<!-- results: tick = benchmarks/results/tick.json -->``,
and then write ``tick#PATH`` for ``benchmarks/results/tick.json#PATH``.

A whole table is bound to a list of rows of a results file; each column is
``HEADER: PATH FORMAT`` (PATH inside a row, FORMAT optional), columns separated by ``|``::

    <!-- table: benchmarks/results/env.json#rows
      | case: case
      | env steps/s: env_steps_per_s ,.0f
    -->

    | case | env steps/s |
    ...

    <!-- /table -->

A path is dot-separated keys and list indices; ``[key=value]`` picks the row of a list whose
``key`` is ``value``, ``[key~value]`` every such row, ``[?key]`` the rows that have a ``key``;
``[*]`` maps the rest of the path over a list, ``'key'`` is a key written whole (one that
holds dots: ``runs.'steady.mean_abs_distance_error_m'``), and a last segment ``@min``, ``@max``,
``@median``, ``@sum`` or ``@len`` reduces it. A format is a format spec of
:func:`format` (``.3g``, ``,.0f``, ``.0%``, ``.7s``), optionally scaled first: ``.1f *1e6``
writes micrometres from metres. A missing value (JSON null, an empty CSV cell) is written ``-``,
a list as its items, formatted, separated by commas. A table's rows may also be a dict of
rows, its keys then the column ``_key``.

``python scripts/render_docs.py`` rewrites the text from the results files; ``--check`` rewrites
nothing and exits 1 listing every number and table that differs from its file (CI runs it
through ``tests/test_published_numbers.py``). Only the standard library is used.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import statistics
import sys
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

ALIAS = re.compile(r"<!-- results: (?P<name>[\w-]+) = (?P<file>\S+) -->")
# A marker's spec never crosses its own ``-->``, a value's text never holds a comment: a
# marker quoted in prose (without its closing comment) matches nothing.
VALUE = re.compile(r"<!-- value: (?P<spec>[^\n]*?) -->(?P<text>(?:(?!<!--)[^\n])*?)<!-- /value -->")
TABLE = re.compile(
    r"(?P<open>^<!-- table: (?P<spec>(?:(?!-->).)*?)-->\n)(?P<text>(?:(?!<!--).)*?)"
    r"(?P<close><!-- /table -->)",
    re.DOTALL | re.MULTILINE,
)
SEGMENT = re.compile(r"'[^']*'|\[[^\]]*\]|@\w+|[^.\[\]@']+")
REDUCERS: dict[str, Callable[[list[Any]], Any]] = {
    "min": min,
    "max": max,
    "median": statistics.median,
    "sum": sum,
    "len": len,
}


class BindingError(ValueError):
    """A marker that names a missing file, path or an unusable format."""


def documents(root: Path = ROOT) -> list[Path]:
    """The Markdown files whose numbers are bound: README.md and docs/*.md."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def load(path: Path) -> Any:
    """A results file's content: JSON as is, TOML as a table, CSV as a list of row dicts."""
    if path.suffix == ".json":
        return json.loads(path.read_text())
    if path.suffix == ".toml":
        return tomllib.loads(path.read_text())
    if path.suffix == ".csv":
        with path.open(newline="") as f:
            return [{k: _csv_cell(v) for k, v in row.items()} for row in csv.DictReader(f)]
    raise BindingError(f"{path}: results files are .json, .csv or .toml")


def _csv_cell(text: str) -> Any:
    if text == "":
        return None
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


def lookup(data: Any, path: str) -> Any:
    """The value at ``path`` in ``data`` (see the module's docstring for the syntax)."""
    return _walk(data, SEGMENT.findall(path), path)


def _walk(data: Any, segments: list[str], path: str) -> Any:
    for n, seg in enumerate(segments):
        if seg == "[*]":
            rest = segments[n + 1 :]
            end = next((i for i, s in enumerate(rest) if s.startswith("@")), len(rest))
            mapped = [_walk(item, rest[:end], path) for item in _as_list(data, path)]
            return _walk(mapped, rest[end:], path)
        if seg.startswith("@"):
            if seg[1:] not in REDUCERS or n != len(segments) - 1:
                raise BindingError(f"{path!r}: {seg} is not a last @min/@max/@median/@sum/@len")
            return REDUCERS[seg[1:]](_as_list(data, path))
        data = _step(data, seg, path)
    return data


def _as_list(data: Any, path: str) -> list[Any]:
    if not isinstance(data, list):
        raise BindingError(f"{path!r}: [*] or @ on a value that is not a list")
    return data


def _step(data: Any, seg: str, path: str) -> Any:
    if seg.startswith("[?"):
        return [row for row in _as_list(data, path) if row.get(seg[2:-1]) is not None]
    if seg.startswith("[") and "~" in seg:
        key, _, want = seg[1:-1].partition("~")
        return [row for row in _as_list(data, path) if str(row.get(key.strip())) == want.strip()]
    if seg.startswith("[") and "=" in seg:
        key, _, want = seg[1:-1].partition("=")
        rows = [row for row in _as_list(data, path) if str(row.get(key.strip())) == want.strip()]
        if len(rows) != 1:
            raise BindingError(f"{path!r}: {len(rows)} rows have {seg}")
        return rows[0]
    if seg.startswith("'"):
        seg = seg[1:-1]
    elif isinstance(data, list):
        try:
            return data[int(seg.strip("[]"))]
        except (ValueError, IndexError):
            raise BindingError(f"{path!r}: no item {seg}") from None
    if not isinstance(data, dict) or seg not in data:
        raise BindingError(f"{path!r}: no key {seg!r}")
    return data[seg]


def formatted(value: Any, fmt: str) -> str:
    """``value`` written with ``fmt``: a format spec, optionally followed by ``*SCALE``."""
    spec, _, scale = fmt.partition("*")
    if value is None:
        return "-"
    if isinstance(value, list):
        return ", ".join(formatted(item, fmt) for item in value)
    if scale:
        value = value * float(scale)
    try:
        return format(value, spec.strip())
    except (TypeError, ValueError) as exc:
        raise BindingError(f"format {fmt!r} on {value!r}: {exc}") from None


@dataclass(frozen=True)
class Mismatch:
    """One bound number or table whose text differs from what its results file gives."""

    document: Path
    line: int
    binding: str
    text: str
    expected: str

    def __str__(self) -> str:
        where = f"{self.document.relative_to(ROOT)}:{self.line}"
        if self.binding == "table":  # the rows that differ, not the whole table
            old, new = self.text.splitlines(), self.expected.splitlines()
            pairs = [(o, n) for o, n in zip(old, new, strict=False) if o != n]
            pairs += [(o, "") for o in old[len(new) :]] + [("", n) for n in new[len(old) :]]
            return "\n".join(
                f"{where}: table row: text {o!r}, results file {n!r}" for o, n in pairs
            )
        return f"{where}: {self.binding}: text {self.text!r}, results file {self.expected!r}"


class Renderer:
    """Renders bound values and tables, loading each results file once."""

    def __init__(self, root: Path = ROOT) -> None:
        self.root = root
        self._files: dict[str, Any] = {}

    def value(self, spec: str, aliases: dict[str, str]) -> str:
        """The text of a ``value`` marker: ``FILE#PATH | FORMAT`` (``\\|`` in a table's cell)."""
        ref, _, fmt = spec.replace("\\|", "|").partition("|")
        return formatted(self._resolve(ref.strip(), aliases), fmt.strip())

    def table(self, spec: str, aliases: dict[str, str]) -> str:
        """The Markdown table of a ``table`` marker: ``FILE#PATH | HEADER: PATH FORMAT | ...``."""
        ref, *columns = (part.strip() for part in spec.split("|"))
        rows = self._resolve(ref, aliases)
        if isinstance(rows, dict):  # a table keyed by name: the name is the column ``_key``
            rows = [{"_key": key, **row} for key, row in rows.items()]
        if not isinstance(rows, list) or not columns:
            raise BindingError(f"{ref}: a table needs a list of rows and at least one column")
        parsed = [_column(c) for c in columns]
        lines = [
            _row(header for header, _, _ in parsed),
            _row("---" for _ in parsed),
            *(_row(formatted(lookup(r, p), f) for _, p, f in parsed) for r in rows),
        ]
        return "\n" + "\n".join(lines) + "\n\n"

    def _resolve(self, ref: str, aliases: dict[str, str]) -> Any:
        name, sep, path = ref.partition("#")
        if not sep:
            raise BindingError(f"{ref!r}: write FILE#PATH")
        name = aliases.get(name, name)
        if name not in self._files:
            file = self.root / name
            if not file.is_file():
                raise BindingError(f"{name}: no such results file")
            self._files[name] = load(file)
        return lookup(self._files[name], path)


def _column(spec: str) -> tuple[str, str, str]:
    header, sep, rest = spec.partition(":")
    if not sep or not rest.strip():
        raise BindingError(f"column {spec!r}: write HEADER: PATH FORMAT")
    path, _, fmt = rest.strip().partition(" ")
    return header.strip(), path, fmt.strip()


def _row(cells: Iterable[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def render(text: str, renderer: Renderer) -> tuple[str, list[tuple[int, str, str, str]]]:
    """``text`` with every bound value and table rendered, and the differences found.

    Each difference is ``(line, binding, text, expected)``.
    """
    differences: list[tuple[int, str, str, str]] = []
    aliases = {m["name"]: m["file"] for m in ALIAS.finditer(text)}

    def line_of(match: re.Match[str]) -> int:
        return text.count("\n", 0, match.start()) + 1

    def table(match: re.Match[str]) -> str:
        expected = renderer.table(match["spec"], aliases)
        if match["text"] != expected:
            differences.append((line_of(match), "table", match["text"], expected))
        return match["open"] + expected + match["close"]

    def value(match: re.Match[str]) -> str:
        expected = renderer.value(match["spec"], aliases)
        if match["text"] != expected:
            differences.append((line_of(match), match["spec"], match["text"], expected))
        return f"<!-- value: {match['spec']} -->{expected}<!-- /value -->"

    text = TABLE.sub(table, text)
    return VALUE.sub(value, text), differences


def misplaced_markers(text: str) -> list[int]:
    """Lines that open with a value marker (Python-Markdown would take them for raw HTML), and
    table rows with a marker whose format bar is not escaped (``|`` splits the cell: write
    ``\\|`` there)."""
    return [
        n
        for n, line in enumerate(text.splitlines(), 1)
        if line.startswith("<!-- value:")
        or (line.startswith("|") and any(_bare_bar(m) for m in _SPECS.findall(line)))
    ]


_SPECS = re.compile(r"<!-- value: ([^\n]*?) -->")


def _bare_bar(spec: str) -> bool:
    """Whether a marker's spec holds a ``|`` that no backslash escapes."""
    return re.search(r"(?<!\\)\|", spec) is not None


def unclosed_markers(text: str) -> list[int]:
    """Lines of markers that bind nothing (no closing comment), unless quoted in backticks."""
    bound = {m.start() for pattern in (VALUE, TABLE) for m in pattern.finditer(text)}
    opened = re.finditer(r"(?<!`)<!-- (?:value|table): ", text)
    return [text.count("\n", 0, m.start()) + 1 for m in opened if m.start() not in bound]


def check(root: Path = ROOT) -> list[Mismatch | str]:
    """Every mismatch between the documents and their results files, and every bad marker."""
    renderer = Renderer(root)
    problems: list[Mismatch | str] = []
    for doc in documents(root):
        text = doc.read_text()
        try:
            _, differences = render(text, renderer)
        except BindingError as exc:
            problems.append(f"{doc.relative_to(root)}: {exc}")
            continue
        problems += [Mismatch(doc, *d) for d in differences]
        where = doc.relative_to(root)
        problems += [
            f"{where}:{n}: a value marker opens the line, or its bar is not escaped in a table row"
            for n in misplaced_markers(text)
        ]
        problems += [
            f"{where}:{n}: a marker without its closing comment" for n in unclosed_markers(text)
        ]
    return problems


def main(argv: list[str] | None = None) -> int:
    """Rewrite the documents from their results files, or with ``--check`` list what differs."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="list mismatches, rewrite nothing")
    args = parser.parse_args(argv)
    if args.check:
        problems = check()
        for problem in problems:
            print(problem, file=sys.stderr)
        return 1 if problems else 0
    renderer = Renderer()
    for doc in documents():
        text = doc.read_text()
        try:
            new, differences = render(text, renderer)
        except BindingError as exc:
            print(f"{doc.relative_to(ROOT)}: {exc}", file=sys.stderr)
            return 1
        if differences:
            doc.write_text(new)
            print(f"{doc.relative_to(ROOT)}: {len(differences)} updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
