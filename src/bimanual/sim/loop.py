"""The compiled loop's handle: parameters, controller law, state and scratch in one struct.

:func:`make_loop` packs a run's :class:`~bimanual.sim.tick.TickParams`, its controller law
and its :class:`~bimanual.sim.tick.TickState` into a numba StructRef. Passing this handle into
compiled code costs a pointer, where unpacking the ~50 arrays inside would cost ~100 us a
call: that is what lets the live session call :func:`~bimanual.sim.tick.run_ticks` once per
1 ms tick.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import typeof, types
from numba.experimental import structref

from bimanual._jit import compiled
from bimanual.control.registry import LAW_TYPE
from bimanual.sim.plant import plant_buffers
from bimanual.sim.tick import TickParams, TickState, tick_loop, tick_scratch


@structref.register
class LoopType(types.StructRef):
    """numba type of :class:`Loop`."""

    def preprocess_fields(self, fields: Any) -> Any:
        """Store fields by their non-literal types."""
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class Loop(structref.StructRefProxy):
    """One run's parameters, law, state and scratch space, held on the compiled side."""


_FIELDS = ("params", "law", "state", "scratch", "buffers", "run")
structref.define_proxy(Loop, LoopType, list(_FIELDS))


@compiled
def _build(params, law, state, scratch, buffers, run):
    """A :class:`Loop` of these fields (compiled per field types; cached on disk)."""
    return Loop(params, law, state, scratch, buffers, run)


#: The rows :func:`~bimanual.sim.tick.run_ticks` reads (targets) and writes (the recording).
_ROWS = types.float64[:, ::1]


def _run_type(params: Any, state: Any, scratch: Any, buffers: Any) -> types.FunctionType:
    """The function-pointer type of :func:`~bimanual.sim.tick.tick_loop` for these fields."""
    args = (typeof(params), LAW_TYPE, typeof(state), typeof(scratch), typeof(buffers))
    return types.FunctionType(types.intp(*args, _ROWS, _ROWS, types.intp))


#: The compiled :func:`_build` entry points, by their fields' :func:`_shape_key`.
_ENTRIES: dict[Any, Any] = {}


def _shape_key(value: Any) -> Any:
    """What numba's type of ``value`` depends on, or None when that is not known here.

    An array's type is its dtype, dimensions, layout and flags, never its values or its
    shape; a (named) tuple's is its class and its items' types; a Python float's or bool's
    is its class, an int's its class and whether it fits int64. Anything else: None.
    """
    if isinstance(value, np.ndarray):
        flags = value.flags
        return (value.dtype.str, value.ndim, flags.c_contiguous, flags.f_contiguous,
                flags.writeable, flags.aligned)  # fmt: skip
    if isinstance(value, tuple):
        items = tuple(_shape_key(v) for v in value)
        return None if None in items else (type(value), items)
    if isinstance(value, bool | float):
        return type(value)
    if isinstance(value, int):
        return (int, -(2**63) <= value < 2**63)
    return None


def _entry_point(fields: tuple[Any, ...]) -> Any:
    """The compiled :func:`_build` for these fields (the law's given as ``LAW_TYPE``, the
    loop's as :func:`_run_type`).

    Remembered by the fields' :func:`_shape_key`: typing the ~200 arrays of a run's
    parameters and state and hashing their types cost ~7 ms a run, more than half the
    ticks of a 2 s run, which a sweep of thousands of short runs would pay every time.
    """
    params, _law, state, scratch, buffers, _run = fields
    key = _shape_key((params, state, scratch, buffers))
    entry = _ENTRIES.get(key) if key is not None else None
    if entry is None:
        run_type = _run_type(params, state, scratch, buffers)
        arg_types = (*run_type.signature.args[:5], run_type)
        if arg_types not in _build.overloads:
            _build.compile(arg_types)
        entry = _build.overloads[arg_types].entry_point
        if key is not None:
            _ENTRIES[key] = entry
    return entry


def make_loop(params: TickParams, law: Any, state: TickState) -> Loop:
    """A :class:`Loop` holding ``params``, the controller ``law`` and ``state`` (shared).

    The law is stored as a typed function pointer (``LAW_TYPE``), so the compiled loop does
    not depend on which controller it is and keeps one on-disk cache entry for all of them;
    the loop itself (:func:`~bimanual.sim.tick.tick_loop`) as one too, so that
    :func:`~bimanual.sim.tick.run_ticks` calls it without a copy of its code.
    """
    scratch, buffers = tick_scratch(), plant_buffers(7)
    fields = (params, law, state, scratch, buffers, tick_loop)
    # The overload's own entry point: a plain call would type the law as this one
    # dispatcher, not as the function pointer, and compile a new, uncacheable loop type.
    loop: Loop = _entry_point(fields)(*fields)
    return loop
