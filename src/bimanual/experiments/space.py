"""Swept and tuned scenario keys: one parameter model for sweep files and tuning spaces.

A parameter names a dotted scenario key and the values it takes, in one of two forms:

- ``values = [...]``: these values (a grid's points, a random draw's choices, a tuner's
  categories);
- ``low``, ``high`` (``log = true`` for a log scale): a range, cut into ``num`` points on a
  grid, drawn uniformly (in the log if ``log``) at random, searched by the tuner.

With ``scale = true`` the value multiplies the base scenario's value of the key, every entry
of a per-joint list alike, so that ``controller.kp0_nm_per_rad`` scaled by 2 doubles every
joint's gain: the tuned quantity is then one number per list, the shape of the paper's gains
(a 3 Hz servo per joint) kept.

Operators are named as in :mod:`bimanual.experiments.comparison`: ``paper`` (the scenario's
own operator) and ``human-N`` (seeded human-like operators), with ``human-A..B`` for a range.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from pydantic import Field, model_validator

from bimanual.errors import InputError
from bimanual.experiments import comparison as cmp
from bimanual.resources import check_count
from bimanual.scenario.loading import Scenario
from bimanual.scenario.tables import scenario_model
from bimanual.validation import (
    Finite,
    Flag,
    Integer,
    KeyedError,
    StrictModel,
    Text,
    former_key,
    renamed_message,
)

#: A parameter's value: a number, a string or a flag (a controller's name, a mode).
Value = Finite | Text | Flag
#: The scenario's own operator, as a sweep or a tuning names it.
SCENARIO_OPERATOR = "paper"


class Param(StrictModel):
    """``[[param]]``: one swept or tuned scenario key and the values it takes."""

    key: Text = Field(description="[-] the dotted scenario key, e.g. ball.stiffness_n_per_m")
    name: Text | None = Field(None, description="[-] its column in the results (default: key)")
    scale: Flag = Field(False, description="[-] the value multiplies the base scenario's value")
    values: list[Value] | None = Field(None, description="[-] the values, or choices")
    low: Finite | None = Field(None, description="[key's unit, or factor] lower end of a range")
    high: Finite | None = Field(None, description="[key's unit, or factor] upper end of a range")
    log: Flag = Field(False, description="[-] a log-scale range (low > 0)")
    num: Integer | None = Field(None, ge=1, description="[-] grid points of a range")

    @model_validator(mode="after")
    def _one_form(self) -> Param:
        ranged = self.low is not None or self.high is not None
        if self.values is not None:
            if ranged:
                raise KeyedError("values", "give values or low/high, not both")
            if not self.values:
                raise KeyedError("values", "empty: give at least one value")
            if self.scale and not all(_is_number(v) for v in self.values):
                raise KeyedError("values", "a scale takes numbers")
            kinds = sorted({_kind(v) for v in self.values})
            if len(kinds) > 1:  # one column of one type in the results
                raise KeyedError("values", f"mixes {' and '.join(kinds)}: give values of one type")
            return self
        if self.low is None or self.high is None:
            raise KeyedError("low" if self.low is None else "high", "missing (or give values)")
        if not self.low < self.high:
            raise KeyedError(
                "high", f"empty range: must be > low = {self.low:g}, got {self.high:g}"
            )
        if self.log and self.low <= 0.0:
            raise KeyedError("low", f"a log range needs low > 0, got {self.low:g}")
        return self

    @property
    def column(self) -> str:
        """The parameter's column in a results table: ``name``, or the key (``key*`` scaled)."""
        if self.name is not None:
            return self.name
        return f"{self.key}*" if self.scale else self.key

    def grid(self) -> list[Any]:
        """The grid's values: ``values``, or ``num`` points over the range (ends included)."""
        if self.values is not None:
            return list(self.values)
        assert self.low is not None and self.high is not None
        if self.num is None:
            raise InputError(f"param {self.key}: a grid over a range needs num")
        space = np.geomspace if self.log else np.linspace
        # 12 digits: a log grid's 2.0 is not 1.9999999999999998 in the dataset's column
        return [float(f"{v:.12g}") for v in space(self.low, self.high, self.num)]

    def draw(self, rng: np.random.Generator) -> Any:
        """One random value: a choice of ``values`` or uniform over the range (in the log)."""
        if self.values is not None:
            return self.values[int(rng.integers(len(self.values)))]
        assert self.low is not None and self.high is not None
        if self.log:
            return float(np.exp(rng.uniform(np.log(self.low), np.log(self.high))))
        return float(rng.uniform(self.low, self.high))


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _kind(value: Any) -> str:
    """A value's type as its results column holds it: numbers, strings or flags."""
    if isinstance(value, bool):
        return "flags"
    return "numbers" if _is_number(value) else "strings"


def _lookup(raw: Mapping[str, Any], key: str) -> Any:
    """The value of the dotted ``key`` in the scenario's content (KeyError if absent)."""
    node: Any = raw
    for part in key.split("."):
        if not isinstance(node, Mapping):
            raise KeyError(key)
        node = node[part]
    return node


def overrides_of(base: Scenario, params: Sequence[Param], point: Mapping[str, Any]) -> dict:
    """The scenario overrides of a point (``point[param.column]`` for each parameter).

    A scaled parameter multiplies the base scenario's value (each entry of a list).
    """
    out: dict[str, Any] = {}
    for p in params:
        value = point[p.column]
        if p.scale:
            try:
                current = _lookup(base.raw, p.key)
            except KeyError:
                raise InputError(
                    f"param {p.key}: scale needs the key in the base scenario"
                ) from None
            if isinstance(current, list):
                value = [float(value) * float(c) for c in current]
            elif _is_number(current):
                value = float(value) * float(current)
            else:
                raise InputError(f"param {p.key}: cannot scale {current!r}")
        out[p.key] = value
    return out


def check_params(
    base: Scenario, params: Sequence[Param], where: str, reserved: Iterable[str] = ()
) -> None:
    """Refuse repeated columns, columns the results already have (``reserved``: a sweep's
    ``seed``, ``operator``, its metrics) and keys the scenario does not know (tried at the
    first values).

    The scenario's own check names the key (``unknown key ball.stifness_n_per_m``); a
    key's former name is refused first, naming the new one (``operator.amplitude`` was
    renamed ``operator.amplitude_m``), scaled or not.
    """
    for p in params:
        new = former_key(scenario_model(), p.key)
        if new is not None:
            old = p.key.rsplit(".", 1)[-1]
            table = p.key.split(".")[:-1]
            raise InputError(renamed_message(f"{where}: param", table, old, new.rsplit(".")[-1]))
    taken = set(reserved)
    seen: set[str] = set()
    for p in params:
        if p.column in taken:
            raise InputError(
                f"{where}: param {p.column}: a column of the results already has this name; "
                'give the parameter another (name = "...")'
            )
        if p.column in seen:
            raise InputError(f"{where}: param {p.column} is given twice")
        seen.add(p.column)
    first = {p.column: (p.grid()[0] if p.values is not None else p.low) for p in params}
    try:
        base.with_overrides(overrides_of(base, params, first))
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


#: What one operator name takes in memory, with its entries in the duplicate check [bytes]
#: (a ~60-byte str, a list slot, a set entry; measured ~150 with sys.getsizeof): the bound of
#: :func:`expand_operators`, before any name is made.
OPERATOR_BYTES = 200.0
#: Digits of a ``human-N`` seed at most (an int64 seed; Python refuses to parse > 4300).
MAX_SEED_DIGITS = 18


def expand_operators(items: Iterable[str], where: str = "operators") -> list[str]:
    """Operator names, ``human-A..B`` expanded: ``["paper", "human-1", "human-2"]``.

    Refuses an unknown name, a reversed range, a list too large for the memory (counted
    before it is made, :func:`~bimanual.resources.check_count`) and a repeated operator (in
    linear time, one set).
    """
    named = [_named_range(t.strip(), where) for item in items for t in item.split(",")]
    ranges = [r for _, r in named]
    total = sum(1 if r is None else r.stop - r.start for r in ranges)
    check_count(
        total,
        OPERATOR_BYTES,
        f"{where}: {total} operators",
        "name fewer operators (a shorter human-A..B)",
    )
    out: list[str] = []
    for prefix, r in named:
        out += [SCENARIO_OPERATOR] if r is None else [f"{prefix}{s}" for s in r]
    if not out:
        raise InputError(f"{where}: no operator given")
    seen: set[str] = set()
    for o in out:
        if o in seen:
            raise InputError(f"{where}: operator {o} is given twice")
        seen.add(o)
    return out


def _named_range(text: str, where: str) -> tuple[str, range | None]:
    """``(prefix, seeds)`` of ``human-A..B`` or ``reactive-human-A..B`` (the seeded human
    operators, open-loop or reactive: :mod:`bimanual.operator.reactive`)."""
    reactive = "reactive-"
    if text.startswith(reactive):
        return reactive + "human-", _operator_range(text.removeprefix(reactive), where)
    return "human-", _operator_range(text, where)


def _operator_range(text: str, where: str) -> range | None:
    """The seeds of ``human-N`` or ``human-A..B`` (None for ``paper``); InputError otherwise."""
    if text == SCENARIO_OPERATOR:
        return None
    head, sep, seeds = text.partition("-")
    first, dots, last = seeds.partition("..")
    if head != "human" or not sep or not _digits(first) or (dots and not _digits(last)):
        raise InputError(
            f"{where}: {text!r}: expected 'paper', 'human-N' or 'human-A..B' "
            "(or reactive-human-N, reactive-human-A..B)"
        )
    if max(len(first), len(last)) > MAX_SEED_DIGITS:
        raise InputError(f"{where}: {text[:40]!r}: a seed has at most {MAX_SEED_DIGITS} digits")
    stop = int(last) if dots else int(first)
    if stop < int(first):
        raise InputError(f"{where}: {text!r}: empty range")
    return range(int(first), stop + 1)


def _digits(text: str) -> bool:
    """ASCII digits only (``str.isdigit`` also takes ``²``, which ``int`` refuses)."""
    return text.isascii() and text.isdigit()


def source_label(operator: str) -> str:
    """The comparison module's label of an operator name (``paper`` is the scenario's own)."""
    return cmp.PAPER_OPERATOR if operator == SCENARIO_OPERATOR else operator


def human_seeds(operators: Iterable[str]) -> set[int]:
    """The seeds of the ``human-N`` operators (to check training and test sets are disjoint)."""
    return {int(o.removeprefix("human-")) for o in operators if o.startswith("human-")}
