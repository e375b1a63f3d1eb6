"""The toolchain is pinned: a fresh clone installs the versions the suite last passed with."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]


def _pins() -> dict[str, str]:
    """``constraints.txt`` as {canonical name: version}; every line must be ``name==version``."""
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if not line or line.startswith("#"):
            continue
        match = re.fullmatch(r"([A-Za-z0-9_.\-]+)==([^\s;]+)", line)
        assert match, f"constraints.txt: not an exact pin: {line!r}"
        pins[canonicalize_name(match[1])] = match[2]
    return pins


def _requirements() -> list[Requirement]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        reqs += extra
    return [Requirement(r) for r in reqs]


def test_every_declared_dependency_is_pinned_within_its_bounds() -> None:
    pins = _pins()
    for req in _requirements():
        name = canonicalize_name(req.name)
        assert name in pins, f"{req.name} is a dependency but constraints.txt does not pin it"
        assert req.specifier.contains(pins[name], prereleases=True), (
            f"constraints.txt pins {req.name}=={pins[name]}, outside pyproject's {req.specifier}"
        )


def test_linters_and_type_checker_are_pinned_exactly_in_pyproject() -> None:
    exact = {
        canonicalize_name(r.name): r
        for r in _requirements()
        if r.name in ("ruff", "mypy", "import-linter")
    }
    assert set(exact) == {"ruff", "mypy", "import-linter"}
    for name, req in exact.items():
        (spec,) = req.specifier
        assert spec.operator == "==", f"{name} must be pinned exactly, not {req.specifier}"
        assert _pins()[name] == spec.version, f"{name}: pyproject and constraints.txt disagree"


def test_quickstart_and_ci_install_from_the_constraints() -> None:
    quickstart = (ROOT / "README.md").read_text().split("## Quickstart", 1)[1].split("\n## ")[0]
    ci = (ROOT / ".ci" / "run").read_text()
    installs = [
        command
        for text in (quickstart, ci)
        for line in text.splitlines()
        if not line.lstrip().startswith("#")
        for command in line.split("&&")
        if "pip install" in command
    ]
    assert len(installs) >= 4  # the two Quickstart commands, CI's torch and [learn] installs
    for command in installs:
        assert "-c constraints.txt" in command, f"installs without the pins: {command}"
