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
"""

from __future__ import annotations

from typing import Any

from numba import njit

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
