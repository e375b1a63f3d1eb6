"""Every command and example that README.md and docs/*.md show is run, as shown.

A shell block's commands run in a scratch folder that sees the repository's ``configs/``,
``scripts/``, ``examples/`` and ``benchmarks/``; each must exit 0. Commands that cannot end
by themselves are parsed, not run: the servers (``bimanual teleop``, ``bimanual view``,
``dask scheduler``, ``dask worker``) and the installs (``pip install``, whose extra must exist).
A block too long for CI says so just before it, with the reason and the test that runs the
same command on a short case::

    <!-- doc-test: not run: each duel takes minutes; tests/experiments/test_duel.py runs one -->

Its commands are still parsed (``bimanual``'s own parser takes their arguments, the files they
name exist). The README's Quickstart is tests/test_readme.py's.
"""

from __future__ import annotations

import functools
import os
import re
import shlex
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(
    r"(?P<marker><!-- doc-test: (?P<spec>.*?) -->\n)?```(?P<lang>sh|python)\n(?P<body>.*?)```",
    re.DOTALL,
)
SERVERS = {("bimanual", "teleop"), ("bimanual", "view"), ("dask", "scheduler"), ("dask", "worker")}
LINKED = ("configs", "scripts", "examples", "benchmarks")


@dataclass(frozen=True)
class Block:
    """One fenced block of a document."""

    document: str
    line: int
    lang: str
    body: str
    not_run: str | None  # the reason, when the document says it is not run

    @property
    def id(self) -> str:
        return f"{self.document}:{self.line}"


def _blocks() -> list[Block]:
    found = []
    for doc in DOCUMENTS:
        text = doc.read_text()
        if doc.name == "README.md":
            quick = text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
            text = text.replace(quick, "\n" * quick.count("\n"))
        for m in BLOCK.finditer(text):
            spec = m["spec"] or ""
            if m["marker"] and not spec.startswith("not run: "):
                raise AssertionError(f"{doc.name}: doc-test marker {spec!r}: write 'not run: WHY'")
            line = text.count("\n", 0, m.start("lang")) + 1
            reason = spec.removeprefix("not run: ") if spec else None
            found.append(Block(str(doc.relative_to(ROOT)), line, m["lang"], m["body"], reason))
    return found


BLOCKS = _blocks()
SHELL = [b for b in BLOCKS if b.lang == "sh"]
PYTHON = [b for b in BLOCKS if b.lang == "python"]


def commands(body: str) -> list[list[str]]:
    """The commands of a shell block: continuations joined, comments dropped, ``V="..."``
    assignments expanded into the lines after them, ``&&`` chains split."""
    lines = body.replace("\\\n", " ").splitlines()
    variables: dict[str, str] = {}
    out = []
    for line in lines:
        words = shlex.split(line, comments=True)
        if not words:
            continue
        if len(words) == 1 and re.fullmatch(r"[A-Z]+=.*", words[0]):
            name, _, value = words[0].partition("=")
            variables[name] = value
            continue
        expanded = []
        for word in words:
            expanded += variables[word[1:]].split() if word.startswith("$") else [word]
        chain: list[str] = []
        for word in [*expanded, "&&"]:
            if word == "&&":
                out.append(chain)
                chain = []
            else:
                chain.append(word)
    return [c for c in out if c]


def _program(command: list[str]) -> list[str]:
    """``command`` without environment assignments and with ``.venv/bin/`` dropped."""
    while command and re.fullmatch(r"[A-Z_]+=.*", command[0]):
        command = command[1:]
    return [command[0].removeprefix(".venv/bin/"), *command[1:]]


def _is_run(command: list[str]) -> bool:
    program = _program(command)
    return tuple(program[:2]) not in SERVERS and program[:2] != ["pip", "install"]


def check_parses(command: list[str]) -> None:
    """The command's program exists and takes its arguments; the files it names exist."""
    program = _program(command)
    name, args = program[0], program[1:]
    if name == "bimanual":
        from bimanual.cli import build_parser

        try:
            build_parser().parse_args(args)
        except SystemExit as exc:
            pytest.fail(f"bimanual does not take {shlex.join(args)} (exit {exc.code})")
    elif name in ("python", "python3"):
        assert (ROOT / args[0]).is_file(), f"{args[0]}: no such file"
    elif name == "pip":
        extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
        for extra in re.findall(r"\.\[(\w+)\]", " ".join(args)):
            assert extra in extras["optional-dependencies"], f"no extra [{extra}]"
    elif name == "dask":
        assert args[0] in ("scheduler", "worker")
    else:
        pytest.fail(f"{shlex.join(command)}: a program the docs test does not know")
    for arg in args:
        if arg.startswith(LINKED) and not arg.startswith("benchmarks/results/"):
            assert (ROOT / arg).exists(), f"{arg}: no such file"


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder that sees the repository's inputs; each run writes its outputs here."""
    where = tmp_path_factory.mktemp("doc-commands")
    for name in LINKED:
        (where / name).symlink_to(ROOT / name)
    return where


@functools.cache
def _run(command: tuple[str, ...], cwd: str) -> subprocess.CompletedProcess[str]:
    """Run ``command`` once per test session (a command shown twice runs once)."""
    program = _program(list(command))
    if program[0] == "bimanual":
        argv = [sys.executable, "-m", "bimanual.cli", *program[1:]]
    else:
        argv = [sys.executable, *program[1:]]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, env=env, timeout=600)


@pytest.mark.parametrize("block", SHELL, ids=[b.id for b in SHELL])
def test_every_shell_command_in_the_docs_runs(block: Block, scratch: Path) -> None:
    chain = commands(block.body)
    assert chain, f"{block.id}: an empty block"
    for command in chain:
        check_parses(command)
    if block.not_run is not None:
        assert re.search(r"tests/\S+|needs ", block.not_run), (
            f"{block.id}: say which test runs it on a short case, or what it needs"
        )
        return
    for command in filter(_is_run, chain):
        done = _run(tuple(command), str(scratch))
        assert done.returncode == 0, f"{shlex.join(command)}:\n{done.stderr[-2000:]}"


@pytest.mark.parametrize("block", PYTHON, ids=[b.id for b in PYTHON])
def test_every_python_example_in_the_docs_runs(block: Block, tmp_path: Path, scratch: Path) -> None:
    if block.not_run is not None:
        compile(block.body, block.id, "exec")  # at least valid Python
        return
    example = tmp_path / "example.py"  # numba's cache needs a real source file
    example.write_text(block.body)
    done = subprocess.run(
        [sys.executable, str(example)], cwd=scratch, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]


def test_the_command_splitter() -> None:
    body = 'V="--a 1 \\\n  --b"\nx $V --c  # note\n\n# only a comment\ny && .venv/bin/z w\n'
    assert commands(body) == [["x", "--a", "1", "--b", "--c"], ["y"], [".venv/bin/z", "w"]]


def test_a_changed_option_in_a_doc_command_is_caught() -> None:
    with pytest.raises(pytest.fail.Exception, match="does not take"):
        check_parses(["bimanual", "simulate", "--no-such-option"])


LINK = re.compile(r"\]\((?!https?://|#)(?P<target>[^)\s#]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("doc", DOCUMENTS, ids=[d.name for d in DOCUMENTS])
def test_every_relative_link_resolves(doc: Path) -> None:
    broken = [m["target"] for m in LINK.finditer(doc.read_text())]
    broken = [t for t in broken if not (doc.parent / t).exists()]
    assert not broken, f"{doc.name}: links to missing files: {broken}"
