"""No module of the package uses a private name (``_name``) of another module.

``lint-imports`` checks which modules may import which (``pyproject.toml``); this test checks
what they take: ``from bimanual.x import _name``, and ``x._name`` on a module imported from
the package, are refused. A private module (``bimanual._jit``) is fine; its public names are
its interface to the package.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "bimanual"

#: Known uses, each with its reason; an entry that no longer matches must be removed.
ALLOWED: set[tuple[str, str]] = set()  # no private name crosses a module today


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _absolute(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    base = base[: len(base) - node.level + (1 if is_package else 0)]
    return ".".join([*base, *([node.module] if node.module else [])])


def _is_module(dotted: str, root: Path) -> bool:
    rel = Path(*dotted.split(".")[1:])
    return (root / rel).with_suffix(".py").is_file() or (root / rel / "__init__.py").is_file()


def private_uses(root: Path = PACKAGE) -> set[tuple[str, str]]:
    """Every ``(module, used.private_name)`` in the package at ``root``.

    Parameters
    ----------
    root : Path
        The package directory (``src/bimanual``).

    Returns
    -------
    set of (str, str)
        The importing module and the dotted private name it uses from another module.
    """
    found: set[tuple[str, str]] = set()
    for path in sorted(root.rglob("*.py")):
        module = _module_name(path, root)
        tree = ast.parse(path.read_text(), str(path))
        aliases: dict[str, str] = {}  # local name -> package module it is bound to
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                source = _absolute(node, module, path.name == "__init__.py")
                if source.split(".")[0] != root.name:
                    continue
                for alias in node.names:
                    if _is_private(alias.name):
                        found.add((module, f"{source}.{alias.name}"))
                    elif _is_module(f"{source}.{alias.name}", root):
                        aliases[alias.asname or alias.name] = f"{source}.{alias.name}"
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == root.name and alias.asname:
                        aliases[alias.asname] = alias.name
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in aliases
                and _is_private(node.attr)
            ):
                found.add((module, f"{aliases[node.value.id]}.{node.attr}"))
    return {(m, name) for m, name in found if name.rsplit(".", 1)[0] != m}


def test_no_module_uses_another_modules_private_names() -> None:
    unexpected = sorted(private_uses() - ALLOWED)
    assert not unexpected, "private names used across modules: " + ", ".join(
        f"{m} uses {name}" for m, name in unexpected
    )


def test_every_allowed_use_still_exists() -> None:
    stale = sorted(ALLOWED - private_uses())
    assert not stale, f"remove these from ALLOWED, they are gone: {stale}"


def test_the_rule_sees_both_forms(tmp_path: Path) -> None:
    pkg = tmp_path / "bimanual"
    (pkg / "sim").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sim" / "__init__.py").write_text("")
    (pkg / "sim" / "run.py").write_text("_OUTCOME = {}\nOUTCOMES = ()\n")
    (pkg / "sim" / "live.py").write_text(
        "from bimanual.sim.run import _OUTCOME, OUTCOMES\n"
        "from bimanual.sim import run\n"
        "from . import run as r\n"
        "x = run._OUTCOME, r._OUTCOME, run.OUTCOMES\n"
    )
    assert private_uses(pkg) == {("bimanual.sim.live", "bimanual.sim.run._OUTCOME")}
