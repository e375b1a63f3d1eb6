"""The decorators of the allocation-free kernels that the compiled simulation tick calls.

numba reference-counts every array it passes, views or unpacks from a tuple: a call that
takes an :class:`~bimanual.robot.model.ArmModel` (13 arrays) pays 13 atomic increments and
13 decrements, and in these short kernels LLVM cannot prune them. Over the ~20 kernel calls
of one tick that cost more than the arithmetic. The kernels compiled with :data:`kernel`
never allocate and touch only arrays their caller owns, so they are compiled without numba's
runtime (NRT) and its reference counts. Such a kernel cannot call ``np.empty``; its
allocating convenience wrapper (``fk``, ``pinv_step``...) stays an ordinary ``njit``.

:data:`inline_kernel` is for the short kernels called many times a tick with a model or
buffer tuple: numba passes a tuple of arrays as its flattened fields (an ``ArmModel`` is
~100 machine words), so inlining them into the caller saves the copies of every call
(measured: 5.6 -> 4.9 us a pd-ff tick). Inlining the RK4 step and the IK steps as well made
the tick slower (7.8 us), so those stay calls.

``_nrt`` is a numba compiler flag that its type stubs do not list, hence the untyped mapping.
The same trick is used by the fuzzy engine (:mod:`bimanual.fuzzy._jit`).
"""

from __future__ import annotations

from typing import Any

from numba import njit

_FLAGS: dict[str, Any] = {"cache": True, "_nrt": False}

#: ``@kernel``: an allocation-free kernel compiled without reference counting.
kernel = njit(**_FLAGS)

#: ``@inline_kernel``: the same, inlined into its caller at numba's IR level.
inline_kernel = njit(inline="always", **_FLAGS)
