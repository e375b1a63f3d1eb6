r"""MuJoCo's C library, as the compiled loop calls it: functions by address, mjData by offset.

The compiled closed loop (:mod:`bimanual.backends.mujoco.compiled_loop`) calls
``mj_step`` (and its parts), ``mj_fwdPosition``, ``mj_fwdVelocity`` and ``mj_contactForce``
of the ``libmujoco`` that the
``mujoco`` package ships and has already loaded (``ctypes.CDLL`` of the same file returns
that same library), on the ``mjModel*`` and ``mjData*`` that the Python bindings hold
(``MjModel._address``, ``MjData._address``). The calls are made by address
(:func:`call_model_data`, :func:`call_contact_force`: numba intrinsics that call a function
pointer passed in as an integer), so the compiled code holds no process-specific constant
and stays in numba's disk cache.

The state arrays that live in mjData's main buffer (``qpos``, ``qvel``, ``ctrl``,
``site_xpos``...) never move, so the bindings' numpy views of them are read and written
from compiled code as they are. Three things are not such arrays:

- ``ncon``, an ``int`` of mjData's header, right after ``timer[mjNTIMER]`` (``mjdata.h``);
- the contacts, an array of ``mjContact`` at the start of mjData's arena (``d->contact ==
  d->arena``, which is allocated once with the mjData);
- the warning counters, ``warning[mjNWARNING].number``, which the bindings expose as a
  strided view of the header.

:func:`data_layout` finds the first two on a small model of its own by their values (an
``ncon`` that the bindings report, the address of contact 0's ``dist`` that they report, with
the contact field offsets), checks them on a second state, and raises if this library's
layout is not the one read here; :func:`data_views` makes numpy views of them for one mjData.
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from bimanual.backends.mujoco.library import mujoco

#: Contacts the compiled loop can read at once (the two palm-ball pairs make at most one
#: each: box-sphere collisions give a single contact); more ends the run with an error.
MAX_CONTACTS = 16

#: MuJoCo's warnings that mean the state went bad (``mjtWarning``): it then resets the
#: data, so a run must stop on them, not read the reset state as the plant's.
BAD_STATE_WARNINGS = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")


@functools.cache
def library() -> ctypes.CDLL:
    """The ``libmujoco`` shared library of the installed ``mujoco`` package."""
    folder = Path(str(mujoco().__file__)).parent
    found = sorted(
        p for p in folder.glob("libmujoco.so*") if p.name[len("libmujoco") :][:3] == ".so"
    )
    found += sorted(folder.glob("libmujoco*.dylib")) + sorted(folder.glob("mujoco*.dll"))
    if not found:
        raise RuntimeError(f"no libmujoco shared library in {folder}")
    return ctypes.CDLL(str(found[0]))


def function_address(name: str) -> int:
    """Address of the C function ``name`` of :func:`library`."""
    address = ctypes.cast(getattr(library(), name), ctypes.c_void_p).value
    assert address is not None
    return int(address)


@dataclass(frozen=True)
class DataLayout:
    """Byte offsets in mjData and mjContact that the compiled loop reads.

    Attributes
    ----------
    ncon : int
        Offset of ``ncon`` in mjData.
    arena : int
        Offset of the ``arena`` pointer in mjData (contact 0 is there).
    contact_size : int
        ``sizeof(mjContact)``.
    dist, frame, geom : int
        Offsets of ``dist`` (float64), ``frame[9]`` (float64) and ``geom[2]`` (int32) in
        mjContact.
    """

    ncon: int
    arena: int
    contact_size: int
    dist: int
    frame: int
    geom: int


_PROBE = """<mujoco><worldbody>
<body><freejoint/><geom name="a" size="0.1"/></body>
<body pos="0.15 0 0"><freejoint/><geom name="b" size="0.1"/></body>
</worldbody><option gravity="0 0 0"/></mujoco>"""


def _int32(address: int) -> int:
    return int(ctypes.c_int32.from_address(address).value)


def _pointer(address: int) -> int:
    return int(ctypes.c_uint64.from_address(address).value)


@functools.cache
def data_layout() -> DataLayout:
    """The offsets of :class:`DataLayout` for this library (module docstring), checked."""
    mj = mujoco()
    model = mj.MjModel.from_xml_string(_PROBE)
    data = mj.MjData(model)
    mj.mj_forward(model, data)
    if data.ncon != 1:
        raise RuntimeError(f"MuJoCo layout probe: 1 contact expected, {data.ncon} found")
    base = int(data._address)
    timer = data.timer.number
    # ncon follows timer[mjNTIMER] (mjTimerStat: a double and an int, 16 bytes)
    ncon = int(timer.ctypes.data) - base - 8 + timer.strides[0] * timer.shape[0]
    contacts = data.contact
    dist_address = int(contacts.dist.ctypes.data)
    # the arena pointer sits shortly after ncon (the sizes, the flags, time, energy, buffer)
    arena = next(
        (off for off in range(ncon, ncon + 512, 8) if _pointer(base + off) == dist_address), -1
    )
    layout = DataLayout(
        ncon=ncon,
        arena=arena,
        contact_size=int(contacts.dist.strides[0]) if contacts.dist.strides else 0,
        dist=0,
        frame=int(contacts.frame.ctypes.data) - dist_address,
        geom=int(contacts.geom.ctypes.data) - dist_address,
    )
    ok = arena > 0 and _int32(base + ncon) == 1 and layout.contact_size > 0
    data.qpos[7] = 1.0  # the spheres apart: no contact
    mj.mj_forward(model, data)
    ok = ok and _int32(base + ncon) == data.ncon == 0 and _pointer(base + arena) == dist_address
    if not ok:
        raise RuntimeError(
            f"this MuJoCo ({mj.__version__}) has an mjData layout the compiled loop does not read"
        )
    return layout


class DataViews:
    """numpy views of one mjData's header and contacts (:func:`data_views`).

    Attributes
    ----------
    ncon : ndarray (1,) int32
    contact_f : ndarray (MAX_CONTACTS, contact_size / 8) float64
    contact_i : ndarray (MAX_CONTACTS, contact_size / 4) int32
    warnings : ndarray (mjNWARNING,) int32
        ``warning[i].number`` (a strided view).
    bad_warnings : ndarray int64
        Indices of :data:`BAD_STATE_WARNINGS`.
    """

    def __init__(self, data: Any, layout: DataLayout) -> None:
        mj = mujoco()
        base = int(data._address)
        self.data = data  # keeps the memory alive
        self.ncon = np.ctypeslib.as_array((ctypes.c_int32 * 1).from_address(base + layout.ncon))
        arena = _pointer(base + layout.arena)
        words = MAX_CONTACTS * layout.contact_size
        raw = np.ctypeslib.as_array((ctypes.c_uint8 * words).from_address(arena))
        self.contact_f = raw.view(np.float64).reshape(MAX_CONTACTS, -1)
        self.contact_i = raw.view(np.int32).reshape(MAX_CONTACTS, -1)
        self.warnings = data.warning.number
        self.bad_warnings = np.array(
            [int(getattr(mj.mjtWarning, name)) for name in BAD_STATE_WARNINGS], dtype=np.int64
        )


def data_views(data: Any) -> DataViews:
    """:class:`DataViews` of ``data`` (an MjData) in this library's layout."""
    return DataViews(data, data_layout())


_VOID_P = ir.IntType(8).as_pointer()


def _call_model_data(typingctx: Any, fn: Any, model: Any, data: Any) -> Any:
    """Call ``void fn(const mjModel*, mjData*)`` at address ``fn`` (all three int64)."""
    sig = types.void(types.int64, types.int64, types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, _VOID_P])
        callee = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(callee, [builder.inttoptr(a, _VOID_P) for a in args[1:]])
        return context.get_dummy_value()

    return sig, codegen


def _call_contact_force(
    typingctx: Any, fn: Any, model: Any, data: Any, contact: Any, result: Any
) -> Any:
    """Call ``mj_contactForce(m, d, contact, result)`` at address ``fn``: contact
    ``contact``'s force in its frame into ``result`` (a float64 array of 6)."""
    sig = types.void(types.int64, types.int64, types.int64, types.int64, result)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        double_p = ir.DoubleType().as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, _VOID_P, ir.IntType(32), double_p])
        callee = builder.inttoptr(args[0], fnty.as_pointer())
        out = context.make_array(signature.args[4])(context, builder, args[4])
        index = builder.trunc(args[3], ir.IntType(32))
        builder.call(
            callee,
            [
                builder.inttoptr(args[1], _VOID_P),
                builder.inttoptr(args[2], _VOID_P),
                index,
                out.data,
            ],
        )
        return context.get_dummy_value()

    return sig, codegen


def _call_forward_skip(typingctx: Any, fn: Any, model: Any, data: Any, stage: Any) -> Any:
    """Call ``mj_forwardSkip(m, d, stage, 0)`` at address ``fn``: the forward pass from
    ``stage`` on (``mjtStage``), sensors included."""
    sig = types.void(types.int64, types.int64, types.int64, types.int64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        i32 = ir.IntType(32)
        fnty = ir.FunctionType(ir.VoidType(), [_VOID_P, _VOID_P, i32, i32])
        callee = builder.inttoptr(args[0], fnty.as_pointer())
        m, d = (builder.inttoptr(a, _VOID_P) for a in args[1:3])
        builder.call(callee, [m, d, builder.trunc(args[3], i32), ir.Constant(i32, 0)])
        return context.get_dummy_value()

    return sig, codegen


#: The intrinsics as compiled code calls them (typed ``Any``: the call takes no typing
#: context, which numba's stubs do not say).
call_model_data: Any = intrinsic(_call_model_data)
call_contact_force: Any = intrinsic(_call_contact_force)
call_forward_skip: Any = intrinsic(_call_forward_skip)
