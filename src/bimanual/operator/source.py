"""What an operator source is, and how its parameters are read from text or a table.

A source yields the leader's commanded hand position over time in the haptic device's frame
(metres). It is a pure function of time: ``positions(t)`` for any array of times, so the same
source serves an offline run, a resampled replay and a recording.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from bimanual.errors import InputError


@runtime_checkable
class Source(Protocol):
    """An operator source: a commanded device position for every time in ``[0, duration_s]``."""

    @property
    def duration_s(self) -> float:
        """Length of the motion [s]."""
        ...

    def positions(self, t: np.ndarray) -> np.ndarray:
        """Device-frame positions [m], shape ``(n, 3)``, at the times ``t`` [s], shape ``(n,)``."""
        ...


def as_times(t: np.ndarray | float) -> np.ndarray:
    """Return ``t`` as a 1-D float64 array of times [s]."""
    return np.atleast_1d(np.asarray(t, dtype=np.float64)).ravel()


def _coerce(name: str, value: Any, kind: type, where: str) -> Any:
    """Convert one parameter value (text from a spec, or a TOML value) to the field's type."""
    if kind is str:
        return str(value)
    if kind is int:
        if isinstance(value, bool):
            raise InputError(f"{where}: parameter {name!r} must be an integer, got {value!r}")
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise InputError(
                f"{where}: parameter {name!r} must be an integer, got {value!r}"
            ) from None
        if not number.is_integer():
            raise InputError(f"{where}: parameter {name!r} must be an integer, got {value!r}")
        return int(number)
    if isinstance(value, bool):
        raise InputError(f"{where}: parameter {name!r} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{where}: parameter {name!r} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise InputError(f"{where}: parameter {name!r} must be finite, got {value!r}")
    return number


def params_from_mapping(cls: type, params: Mapping[str, Any], where: str) -> dict[str, Any]:
    """Check and convert the keyword arguments of dataclass ``cls`` from a mapping.

    Unknown keys are refused, naming them; values are converted to each field's annotated
    type (``float``, ``int`` or ``str``). Range checks belong to the class itself.
    """
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(params) - set(fields))
    if unknown:
        raise InputError(
            f"{where}: unknown parameter(s) {', '.join(unknown)}; "
            f"known: {', '.join(sorted(fields))}"
        )
    missing = sorted(
        name
        for name, f in fields.items()
        if name not in params
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    )
    if missing:
        raise InputError(f"{where}: missing parameter(s) {', '.join(missing)}")
    kinds = {"float": float, "int": int, "str": str}
    out: dict[str, Any] = {}
    for name, value in params.items():
        annotation = fields[name].type
        kind = kinds.get(annotation if isinstance(annotation, str) else annotation.__name__, float)
        out[name] = _coerce(name, value, kind, where)
    return out


def require(condition: bool, message: str) -> None:
    """Raise :class:`InputError` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise InputError(message)
