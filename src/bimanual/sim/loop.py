"""The compiled loop's handle: parameters, controller law, state and scratch in one struct.

:func:`make_loop` packs a run's :class:`~bimanual.sim.tick.TickParams`, its controller law
and its :class:`~bimanual.sim.tick.TickState` into a numba StructRef. Passing this handle into
compiled code costs a pointer, where unpacking the ~50 arrays inside would cost ~100 us a
call: that is what lets the live session call :func:`~bimanual.sim.tick.run_ticks` once per
1 ms tick.
"""

from __future__ import annotations

from typing import Any

from numba import typeof, types
from numba.experimental import structref

from bimanual._jit import compiled
from bimanual.control.registry import LAW_TYPE
from bimanual.sim.plant import plant_buffers
from bimanual.sim.tick import TickParams, TickState, tick_scratch


@structref.register
class LoopType(types.StructRef):
    """numba type of :class:`Loop`."""

    def preprocess_fields(self, fields: Any) -> Any:
        """Store fields by their non-literal types."""
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class Loop(structref.StructRefProxy):
    """One run's parameters, law, state and scratch space, held on the compiled side."""


_FIELDS = ("params", "law", "state", "scratch", "buffers")
structref.define_proxy(Loop, LoopType, list(_FIELDS))


@compiled
def _build(params, law, state, scratch, buffers):
    """A :class:`Loop` of these fields (compiled per field types; cached on disk)."""
    return Loop(params, law, state, scratch, buffers)


def make_loop(params: TickParams, law: Any, state: TickState) -> Loop:
    """A :class:`Loop` holding ``params``, the controller ``law`` and ``state`` (shared).

    The law is stored as a typed function pointer (``LAW_TYPE``), so the compiled loop does
    not depend on which controller it is and keeps one on-disk cache entry for all of them.
    """
    scratch, buffers = tick_scratch(), plant_buffers(7)
    arg_types = (typeof(params), LAW_TYPE, typeof(state), typeof(scratch), typeof(buffers))
    if arg_types not in _build.overloads:
        _build.compile(arg_types)
    # The overload's own entry point: a plain call would type the law as this one
    # dispatcher, not as the function pointer, and compile a new, uncacheable loop type.
    loop: Loop = _build.overloads[arg_types].entry_point(params, law, state, scratch, buffers)
    return loop
