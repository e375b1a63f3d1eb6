"""The decorators of the allocation-free kernels that the compiled simulation tick calls.

numba reference-counts every array it passes, views or unpacks from a tuple: a call that
takes an :class:`~bimanual.robot.model.ArmModel` (13 arrays) pays 13 atomic increments and
13 decrements, and in short kernels LLVM cannot prune them. Over the calls of one tick that
costs more than the arithmetic (measured: 14 centre-of-sets evaluations take 2.4 us without
the counts, 8.8 us with). Kernels that never allocate and touch only arrays their caller owns
are therefore compiled without numba's runtime (NRT): :data:`kernel`. Such a kernel cannot
call ``np.empty`` or hand an array back; its allocating convenience wrapper (``fk``,
``pinv_step``...) stays an ordinary ``njit``.

:data:`inline_kernel` asks LLVM to inline the kernel into its callers (``alwaysinline``):
numba copies every field of a tuple argument on each call, and inlining the tick's helpers
saved 13% of a pd-ff tick (5.6 -> 4.9 us). :data:`ir_inline_kernel` inlines at numba's IR
level instead, which numba does by deep-copying the callee's IR at every call site and typing
it again: it costs a second or more of compilation per site, so it is kept for the tick's own
helpers (one or two sites each) and for kernels that return a view, which an NRT-free call
cannot. Moving the robot, IK and plant kernels from IR to LLVM inlining cut the cold
compilation of the tick from 49 s to 25 s with the same tick cost and bit-identical traces.

Every compiled function of the package states its mode (:data:`compiled` with the runtime,
or one of the kernels without), never inheriting it: numba keys a function's compiled
versions, in memory and in its disk cache, by argument types alone, so a function that
inherits its caller's mode runs in the mode of whichever caller compiled it first, in this
process or in an earlier one. A kernel version of a function that returns an array, called
from a function with the runtime, has that array freed under its caller (seen as
``malloc(): unaligned tcache chunk detected``); kernels therefore return scalars or nothing.
``tests/test_jit_policy.py`` checks both rules.

``_nrt`` and ``no_cpython_wrapper`` are numba compiler flags that its type stubs do not
list, hence the untyped mappings.

A kernel loaded from the disk cache is machine code plus, in numba's default, its LLVM IR
parsed back from bitcode and held for the process's life, in case a later compilation calls
it and must link it in. A warm run compiles nothing, and those modules were ~15 MB of a
60 s ``bimanual simulate``'s ~250 MB peak (measured, ``benchmarks/memory.py``):
:func:`_link_lazily` keeps the bitcode bytes instead and parses them on the first link, and
:func:`release_freed_memory` hands the freed heap back to the system once the run's kernels
are loaded.
"""

from __future__ import annotations

import ctypes
from typing import Any

import llvmlite.binding as llvm
from numba import njit
from numba.core import codegen

#: ``njit(**WITH_NRT)``: cached, with numba's runtime (may allocate and return arrays).
WITH_NRT: dict[str, Any] = {"cache": True, "_nrt": True}

#: ``njit(**NO_NRT)``: cached, compiled without reference counting.
NO_NRT: dict[str, Any] = {"cache": True, "_nrt": False}

#: ``njit(**INTERNAL)``: the same, without a Python entry point (``no_cpython_wrapper`` is a
#: numba target option that its type stubs do not list).
INTERNAL: dict[str, Any] = {"no_cpython_wrapper": True, **NO_NRT}

#: ``@compiled``: an ordinary compiled function (allocating wrappers, scratch builders).
compiled = njit(**WITH_NRT)

#: ``@kernel``: an allocation-free kernel compiled without reference counting.
kernel = njit(**NO_NRT)

#: ``@inline_kernel``: the same, inlined into its callers by LLVM.
inline_kernel = njit(forceinline=True, **NO_NRT)

#: ``@ir_inline_kernel``: the same, inlined into its callers at numba's IR level.
ir_inline_kernel = njit(inline="always", **NO_NRT)

#: ``@internal_kernel``: the same, called only from compiled code or through a function
#: pointer: no Python entry point is generated for it. The tick's loop takes ~200 arrays in
#: nested tuples, and unboxing them from Python objects is a large function to compile that
#: nothing would call.
internal_kernel = njit(**INTERNAL)


def _link_lazily() -> None:
    """Hold a cache-loaded kernel's IR as bitcode bytes, parsed when first linked.

    numba's ``CPUCodeLibrary._unserialize`` parses the bitcode stored beside the object code
    into ``_shared_module`` (used only by ``_get_module_for_linking``, when a new compilation
    calls the kernel); here the parsed module is dropped once its symbols are registered and
    rebuilt from the bytes on demand, so linking behaves as before. If numba's internals are
    not the expected ones, nothing is changed.
    """
    library: Any = getattr(codegen, "CPUCodeLibrary", None)
    unserialize = getattr(library, "_unserialize", None)
    for_linking = getattr(library, "_get_module_for_linking", None)
    if unserialize is None or for_linking is None or getattr(library, "_lazy_link", False):
        return
    load = unserialize.__func__

    def _unserialize(cls: Any, cg: Any, state: Any) -> Any:
        self = load(cls, cg, state)
        _name, kind, data = state
        bitcode = data[1] if kind == "object" and isinstance(data, tuple) else None
        if isinstance(bitcode, bytes) and getattr(self, "_shared_module", None) is not None:
            self._bimanual_bitcode = bitcode
            self._shared_module = None
        return self

    def _get_module_for_linking(self: Any) -> Any:
        bitcode = getattr(self, "_bimanual_bitcode", None)
        if self._shared_module is None and bitcode is not None:
            self._shared_module = llvm.parse_bitcode(bitcode)
        return for_linking(self)

    library._unserialize = classmethod(_unserialize)
    library._get_module_for_linking = _get_module_for_linking
    library._lazy_link = True


def release_freed_memory() -> None:
    """Give the C heap's free pages back to the system (glibc's ``malloc_trim``, else nothing).

    Called once a run's kernels are loaded: the parsing they did is freed but glibc keeps it
    mapped, counted in the resident set, unless asked.
    """
    trim = getattr(ctypes.CDLL(None), "malloc_trim", None)  # the process's own C library
    if trim is not None:
        trim(0)


_link_lazily()
