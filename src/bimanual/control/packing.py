"""Pack a controller's arrays into the one float64 ``params`` array a law receives.

A law's signature is fixed (:data:`~bimanual.control.registry.LAW_SIGNATURE`), so a
controller whose configuration is several arrays (the fuzzy scheduler's rule bases) packs
them into one float64 array with a small header, and its law takes views of them back: no
copy, no allocation per call. Integer arrays are stored bit for bit (``view``), not
converted.

Layout: ``params[base]`` is the number of arrays ``n``; then ``n`` header records of
``(offset, kind, ndim, dim0, dim1)``; then the data, each array at ``base + offset``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

from bimanual._jit import NO_NRT

_RECORD = 5
#: Views allocate nothing, so these compile without reference counting (see fuzzy_pd_ff).
_VIEW_FLAGS: dict[str, Any] = {**NO_NRT, "inline": "always"}
KIND_FLOAT, KIND_INT = 0, 1


def pack_arrays(arrays: Sequence[np.ndarray]) -> np.ndarray:
    """Pack 1-D or 2-D float64/int64 arrays into one float64 array (layout above)."""
    n = len(arrays)
    header = np.zeros(1 + _RECORD * n)
    header[0] = n
    chunks: list[np.ndarray] = []
    offset = header.size
    for k, a in enumerate(arrays):
        if a.ndim not in (1, 2) or a.dtype not in (np.float64, np.int64):
            raise TypeError(f"array {k}: cannot pack {a.dtype} with {a.ndim} dimensions")
        flat = np.ascontiguousarray(a).ravel()
        data = flat.view(np.float64) if a.dtype == np.int64 else flat
        d1 = a.shape[1] if a.ndim == 2 else 1
        kind = KIND_INT if a.dtype == np.int64 else KIND_FLOAT
        header[1 + _RECORD * k : 1 + _RECORD * (k + 1)] = (offset, kind, a.ndim, a.shape[0], d1)
        chunks.append(data)
        offset += data.size
    return np.ascontiguousarray(np.concatenate([header, *chunks]))


def layout(arrays: Sequence[np.ndarray]) -> list[tuple[str, int]]:
    """``(kind, ndim)`` of each array, to check against the unpacker a law compiles."""
    return [("int" if a.dtype == np.int64 else "float", a.ndim) for a in arrays]


def check_record(record: tuple[Any, ...], kinds: Mapping[str, tuple[str, int]]) -> None:
    """Raise TypeError unless every field of the NamedTuple ``record`` is stored as ``kinds``
    says (the layout a :func:`record_unpacker` compiled for)."""
    for name, got in zip(record._fields, layout(list(record)), strict=True):  # type: ignore[attr-defined]
        if kinds.get(name) != got:
            raise TypeError(
                f"{type(record).__name__}.{name}: packed as {got}, unpacker expects "
                f"{kinds.get(name)}"
            )


def record_unpacker(record_type: Any, kinds: Mapping[str, tuple[str, int]], module: str) -> Any:
    """A compiled ``unpack(p, base, k0)``: the ``record_type`` (a NamedTuple of arrays) whose
    fields are packed arrays ``k0, k0 + 1, ...`` in ``record_type._fields`` order (views).

    Its source is generated from ``record_type._fields`` and ``kinds`` (field name ->
    ``(kind, ndim)``), building the record by keyword, and compiled once per process: no
    hand-kept list of positions to fall out of step with the record. It returns views, so it
    is inlined at numba's IR level into its caller (see :mod:`bimanual._jit`), whose disk cache
    holds the inlined code; the generated function has no file, so it is not cached itself.
    """
    views = {("float", 1): "float1", ("float", 2): "float2", ("int", 1): "int1", ("int", 2): "int2"}
    name = record_type.__name__
    lines = ["def unpack(p, base, k0):", f"    return {name}("]
    for i, field in enumerate(record_type._fields):
        lines.append(f"        {field}={views[kinds[field]]}(p, base, k0 + {i}),")
    lines.append("    )")
    namespace: dict[str, Any] = {
        "__name__": module,
        name: record_type,
        "float1": float1,
        "float2": float2,
        "int1": int1,
        "int2": int2,
    }
    exec(compile("\n".join(lines) + "\n", f"<unpack {name}>", "exec"), namespace)
    return njit(**{**_VIEW_FLAGS, "cache": False})(namespace["unpack"])


@njit(**_VIEW_FLAGS)
def _record(p: np.ndarray, base: int, k: int) -> tuple[int, int, int]:
    h = base + 1 + _RECORD * k
    return base + int(p[h]), int(p[h + 3]), int(p[h + 4])


@njit(**_VIEW_FLAGS)
def float1(p: np.ndarray, base: int, k: int) -> np.ndarray:
    """View of packed array ``k`` (1-D float64)."""
    off, d0, _ = _record(p, base, k)
    return p[off : off + d0]


def _matrix_view(typingctx: Any, flat: Any, d0: Any, d1: Any) -> Any:
    """``flat`` (1-D, C-contiguous) seen as a C-contiguous ``(d0, d1)`` array: a view.

    What ``flat.reshape((d0, d1))`` gives for a contiguous ``flat`` of ``d0 * d1`` items,
    without the runtime call numba's reshape makes to check that it needs no copy (14 of
    them per evaluation of the fuzzy law, whose rule bases are unpacked on every call).
    """
    if not (isinstance(flat, types.Array) and flat.ndim == 1 and flat.layout == "C"):
        return None
    matrix = types.Array(flat.dtype, 2, "C")

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        src = make_array(sig.args[0])(context, builder, args[0])
        out = make_array(matrix)(context, builder)
        n0 = context.cast(builder, args[1], sig.args[1], types.intp)
        n1 = context.cast(builder, args[2], sig.args[2], types.intp)
        row = builder.mul(n1, src.itemsize)
        populate_array(
            out,
            data=src.data,
            shape=cgutils.pack_array(builder, [n0, n1]),
            strides=cgutils.pack_array(builder, [row, src.itemsize]),
            itemsize=src.itemsize,
            meminfo=src.meminfo,
            parent=src.parent,
        )
        return out._getvalue()

    return matrix(flat, d0, d1), codegen


#: ``_as_matrix(flat, d0, d1)`` in compiled code: :func:`_matrix_view` (typed ``Any``: the
#: intrinsic's call takes no typing context, which its stubs do not say).
_as_matrix: Any = intrinsic(_matrix_view)


@njit(**_VIEW_FLAGS)
def float2(p: np.ndarray, base: int, k: int) -> np.ndarray:
    """View of packed array ``k`` (2-D float64)."""
    off, d0, d1 = _record(p, base, k)
    return _as_matrix(p[off : off + d0 * d1], d0, d1)


@njit(**_VIEW_FLAGS)
def int1(p: np.ndarray, base: int, k: int) -> np.ndarray:
    """View of packed array ``k`` (1-D int64, stored bit for bit)."""
    off, d0, _ = _record(p, base, k)
    return p[off : off + d0].view(np.int64)


@njit(**_VIEW_FLAGS)
def int2(p: np.ndarray, base: int, k: int) -> np.ndarray:
    """View of packed array ``k`` (2-D int64, stored bit for bit)."""
    off, d0, d1 = _record(p, base, k)
    return _as_matrix(p[off : off + d0 * d1].view(np.int64), d0, d1)
