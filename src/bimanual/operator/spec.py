"""Sources by name: the registry, ``--operator SPEC`` text, and the scenario's table.

A spec is either a path to a CSV recording or ``name[:key=value,...]`` with ``name`` in
:data:`SOURCES`, e.g. ``back-and-forth:amplitude=0.04,period=4`` or ``human:seed=3``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bimanual.errors import InputError
from bimanual.operator.replay import CsvReplay
from bimanual.operator.source import Source, params_from_mapping
from bimanual.operator.synthetic import BackAndForth, HumanOperator

#: Every source by name; the name is the spec's prefix and the scenario table's ``kind``.
SOURCES: dict[str, type] = {
    "back-and-forth": BackAndForth,
    "human": HumanOperator,
    "csv": CsvReplay,
}


def make_source(kind: str, params: Mapping[str, Any], where: str = "operator") -> Source:
    """Build the source registered as ``kind`` from its parameters (checked, converted)."""
    if kind not in SOURCES:
        raise InputError(f"{where}: unknown source {kind!r}; known: {', '.join(sorted(SOURCES))}")
    cls = SOURCES[kind]
    source: Source = cls(**params_from_mapping(cls, params, f"{where} {kind}"))
    return source


def _split_params(text: str, where: str) -> dict[str, str]:
    """Parse ``key=value,key=value`` into a dict, refusing empty or repeated keys."""
    params: dict[str, str] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise InputError(f"{where}: expected key=value, got {item.strip()!r}")
        if key in params:
            raise InputError(f"{where}: parameter {key!r} given twice")
        params[key] = value
    return params


def parse_operator_spec(text: str) -> Source:
    """Turn ``--operator`` text into a source.

    Parameters
    ----------
    text : str
        A CSV path (``*.csv`` or an existing file), or ``name`` or ``name:key=value,...``.

    Raises
    ------
    InputError
        For an unknown name, an unknown or malformed parameter, or a malformed file.
    """
    spec = text.strip()
    where = f"--operator {spec!r}"
    if not spec:
        raise InputError("--operator: empty spec")
    name, sep, rest = spec.partition(":")
    if name in SOURCES:
        params = _split_params(rest, where) if sep else {}
        return make_source(name, params, where)
    if spec.lower().endswith(".csv") or Path(spec).is_file():
        if not Path(spec).is_file():
            raise InputError(f"{where}: no such file")
        return CsvReplay(spec)
    raise InputError(
        f"{where}: not a CSV file nor a known source; known: {', '.join(sorted(SOURCES))}"
    )


def from_mapping(table: Mapping[str, Any]) -> Source:
    """Build a source from the scenario's ``[operator]`` table: ``kind`` plus its parameters."""
    if "kind" not in table:
        raise InputError(f"[operator]: missing 'kind'; known: {', '.join(sorted(SOURCES))}")
    params = {k: v for k, v in table.items() if k != "kind"}
    return make_source(str(table["kind"]), params, "[operator]")
