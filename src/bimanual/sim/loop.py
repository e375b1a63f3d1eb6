"""The compiled loop's handle: parameters, controller law, state and scratch in one struct.

:func:`make_loop` packs a run's :class:`~bimanual.sim.tick.TickParams`, its controller law
and its :class:`~bimanual.sim.tick.TickState` into a numba StructRef. Passing this handle into
compiled code costs a pointer, where unpacking the ~50 arrays inside would cost ~100 us a
call: that is what lets the live session call :func:`~bimanual.sim.tick.run_ticks` once per
1 ms tick.
"""

from __future__ import annotations

from typing import Any

from numba import njit, typeof, types
from numba.experimental import structref

from bimanual.control.registry import LAW_TYPE
from bimanual.robot.dynamics import work_size
from bimanual.sim.plant import plant_buffers
from bimanual.sim.tick import TickParams, TickState, _scratch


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


_new_struct: Any = structref.new  # typed Any: mypy cannot see numba's intrinsic signature


def _loop_builder(arg_types: tuple[Any, ...]) -> Any:
    """A compiled constructor of the :class:`Loop` type with these field types."""
    loop_type = LoopType(list(zip(_FIELDS, arg_types, strict=True)))

    @njit(loop_type(*arg_types))
    def build(params, law, state, scratch, buffers):
        loop = _new_struct(loop_type)
        loop.params = params
        loop.law = law
        loop.state = state
        loop.scratch = scratch
        loop.buffers = buffers
        return loop

    return build


_BUILDERS: dict[Any, Any] = {}


def make_loop(params: TickParams, law: Any, state: TickState) -> Loop:
    """A :class:`Loop` holding ``params``, the controller ``law`` and ``state`` (shared).

    The law is stored as a typed function pointer (``LAW_TYPE``), so the compiled loop does
    not depend on which controller it is and keeps one on-disk cache entry for all of them.
    """
    scratch, buffers = _scratch(work_size()), plant_buffers(7)
    arg_types = (typeof(params), LAW_TYPE, typeof(state), typeof(scratch), typeof(buffers))
    if arg_types not in _BUILDERS:
        _BUILDERS[arg_types] = _loop_builder(arg_types)
    loop: Loop = _BUILDERS[arg_types](params, law, state, scratch, buffers)
    return loop
