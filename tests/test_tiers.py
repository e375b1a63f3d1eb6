"""The suite's tiers name real tests: a renamed slow test cannot drift into the fast tier."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from file_module import load_file

ROOT = Path(__file__).resolve().parents[1]
# The suite's own conftest, by path: each test folder has a conftest of that module name.
_suite = load_file(ROOT / "tests" / "conftest.py", "suite_conftest")
FILE_MARKERS, SLOW = _suite.FILE_MARKERS, _suite.SLOW
#: The markers the fast tier leaves out (tests/conftest.py's module docstring).
HEAVY = ("slow", "browser", "mujoco", "learn")


def _whole_suite_here(config: pytest.Config) -> bool:
    """Whether this session collected the whole suite, unfiltered (as CI runs it)."""
    return (
        config.args_source is pytest.Config.ArgsSource.TESTPATHS
        and not config.option.markexpr
        and not config.option.keyword
        and not config.getoption("deselect")
    )


@pytest.fixture(scope="module")
def suite(request: pytest.FixtureRequest) -> dict[str, set[str]]:
    """Every collected test (``file::function``) with the tier markers of its items.

    Read from this session's own collection when it holds the whole suite (each xdist worker
    collects all of it), else from a ``pytest --collect-only`` of the whole suite, which
    reports the fast tier through pytest's own ``-m`` selection.
    """
    if _whole_suite_here(request.config):
        tiers: dict[str, set[str]] = {}
        for item in request.session.items:
            marks = {m.name for m in item.iter_markers() if m.name in HEAVY}
            tiers.setdefault(item.nodeid.split("[", 1)[0], set()).update(marks)
        return tiers
    every, fast = _collect(), _collect("-m", " and ".join(f"not {m}" for m in HEAVY))
    return {test: set() if test in fast else {"heavy"} for test in every}


def _collect(*select: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
         *select],
        cwd=ROOT, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return {line.split("[", 1)[0] for line in out.stdout.splitlines() if "::" in line}


def test_every_slow_name_and_marked_file_is_collected(suite: dict[str, set[str]]) -> None:
    missing = sorted(SLOW - set(suite))
    assert not missing, f"tests/conftest.py SLOW names tests that do not exist: {missing}"
    for prefix in FILE_MARKERS:  # on disk: a file whose extra is missing collects nothing
        assert (ROOT / prefix).exists(), f"tests/conftest.py FILE_MARKERS names no {prefix}"


def test_the_fast_tier_leaves_out_the_slow_and_the_heavy(suite: dict[str, set[str]]) -> None:
    fast = {test for test, marks in suite.items() if not marks}
    assert fast and not fast & SLOW
    assert not any(t.startswith(tuple(FILE_MARKERS)) for t in fast)
