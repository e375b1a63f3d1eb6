"""The suite's tiers name real tests: a renamed slow test cannot drift into the fast tier."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from file_module import load_file

ROOT = Path(__file__).resolve().parents[1]
# The suite's own conftest, by path: each test folder has a conftest of that module name.
_suite = load_file(ROOT / "tests" / "conftest.py", "suite_conftest")
FILE_MARKERS, SLOW = _suite.FILE_MARKERS, _suite.SLOW


def _collected() -> set[str]:
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return {line.split("[", 1)[0] for line in out.stdout.splitlines() if "::" in line}


def test_every_slow_name_and_marked_file_is_collected() -> None:
    collected = _collected()
    missing = sorted(SLOW - collected)
    assert not missing, f"tests/conftest.py SLOW names tests that do not exist: {missing}"
    for prefix in FILE_MARKERS:  # on disk: a file whose extra is missing collects nothing
        assert (ROOT / prefix).exists(), f"tests/conftest.py FILE_MARKERS names no {prefix}"


def test_the_fast_tier_leaves_out_the_slow_and_the_heavy() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
         "-m", "not slow and not browser and not mujoco and not learn"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    )  # fmt: skip
    fast = {line.split("[", 1)[0] for line in out.stdout.splitlines() if "::" in line}
    assert fast and not fast & SLOW
    assert not any(t.startswith(tuple(FILE_MARKERS)) for t in fast)
