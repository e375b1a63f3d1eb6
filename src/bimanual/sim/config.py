"""Strict reading of a TOML scenario: every key known, every value checked, errors named.

:class:`Table` wraps one TOML table. Each accessor consumes a key, checks its type and range,
and raises :class:`~bimanual.errors.InputError` with the file and the dotted key
(``paper.toml: ball.radius_m: must be > 0, got -1``). :meth:`Table.finish` refuses any key
that no accessor consumed, so a misspelt key never passes silently.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from bimanual.errors import InputError


class Table:
    """A TOML table being read; ``where`` names the file, ``prefix`` the table."""

    def __init__(self, data: Mapping[str, Any], where: str, prefix: str = "") -> None:
        if not isinstance(data, Mapping):
            raise InputError(f"{where}: {prefix.rstrip('.') or 'scenario'}: must be a table")
        self.data = data
        self.where = where
        self.prefix = prefix
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        """The dotted name of ``name`` in this table."""
        return f"{self.prefix}{name}"

    def error(self, name: str, problem: str) -> InputError:
        """An InputError naming the file and the key."""
        return InputError(f"{self.where}: {self.key(name)}: {problem}")

    def has(self, name: str) -> bool:
        """Whether the key is present."""
        return name in self.data

    def raw(self, name: str, default: Any = None, *, required: bool = True) -> Any:
        """The value as TOML gave it."""
        self.used.add(name)
        if name not in self.data:
            if required and default is None:
                raise self.error(name, "missing")
            return default
        return self.data[name]

    def number(
        self,
        name: str,
        default: float | None = None,
        *,
        gt: float | None = None,
        ge: float | None = None,
        le: float | None = None,
        lt: float | None = None,
    ) -> float:
        """A finite float within the given bounds."""
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(name, f"must be a number, got {value!r}")
        x = float(value)
        if not math.isfinite(x):
            raise self.error(name, f"must be finite, got {x}")
        for bound, ok, word in (
            (gt, lambda b: x > b, ">"),
            (ge, lambda b: x >= b, ">="),
            (le, lambda b: x <= b, "<="),
            (lt, lambda b: x < b, "<"),
        ):
            if bound is not None and not ok(bound):
                raise self.error(name, f"must be {word} {bound}, got {x}")
        return x

    def integer(self, name: str, default: int | None = None, *, ge: int | None = None) -> int:
        """An integer, optionally bounded below."""
        value = self.raw(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {value!r}")
        if ge is not None and value < ge:
            raise self.error(name, f"must be >= {ge}, got {value}")
        return int(value)

    def choice(self, name: str, choices: tuple[str, ...], default: str | None = None) -> str:
        """A string among ``choices``."""
        value = self.raw(name, default)
        if value not in choices:
            raise self.error(name, f"must be one of {', '.join(choices)}; got {value!r}")
        return str(value)

    def string(self, name: str, default: str | None = None) -> str:
        """Any string."""
        value = self.raw(name, default)
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {value!r}")
        return value

    def vector(
        self, name: str, n: int, default: Any = None, *, ge: float | None = None
    ) -> np.ndarray:
        """A list of ``n`` finite numbers as a float64 array."""
        value = self.raw(name, default)
        if not isinstance(value, list | tuple) or len(value) != n:
            raise self.error(name, f"must be a list of {n} numbers, got {value!r}")
        if any(isinstance(v, bool) or not isinstance(v, int | float) for v in value):
            raise self.error(name, f"must be a list of {n} numbers, got {value!r}")
        arr = np.array(value, dtype=np.float64)
        if not np.all(np.isfinite(arr)):
            raise self.error(name, f"must be finite, got {arr.tolist()}")
        if ge is not None and np.any(arr < ge):
            raise self.error(name, f"every entry must be >= {ge}, got {arr.tolist()}")
        return arr

    def table(self, name: str, *, required: bool = True) -> Table:
        """A sub-table (an empty one when optional and absent)."""
        value = self.raw(name, {} if not required else None, required=required)
        if not isinstance(value, Mapping):
            raise self.error(name, "must be a table")
        return Table(value, self.where, f"{self.key(name)}.")

    def mapping(self, name: str, *, required: bool = True) -> dict[str, Any]:
        """A sub-table as a plain dict, for a component that validates it itself."""
        return dict(self.table(name, required=required).data)

    def finish(self) -> None:
        """Refuse the keys no accessor consumed."""
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            names = ", ".join(self.key(k) for k in unknown)
            raise InputError(f"{self.where}: unknown key {names}")
