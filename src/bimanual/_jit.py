"""The decorators of the allocation-free kernels that the compiled simulation tick calls.

numba reference-counts every array it passes, views or unpacks from a tuple: a call that
takes an :class:`~bimanual.robot.model.ArmModel` (13 arrays) pays 13 atomic increments and
13 decrements, and in short kernels LLVM cannot prune them. Over the calls of one tick that
costs more than the arithmetic (measured: 14 centre-of-sets evaluations take 2.4 us without
the counts, 8.8 us with). Kernels that never allocate and touch only arrays their caller owns
are therefore compiled without numba's runtime (NRT): :data:`kernel`. Such a kernel cannot
call ``np.empty`` or hand an array back; its allocating convenience wrapper (``fk``,
``pinv_step``...) stays an ordinary ``njit``.

:data:`inline_kernel` also inlines the kernel into its caller at numba's IR level: numba
copies every field of a tuple argument on each call, and inlining the tick's helpers saved
13% of a pd-ff tick (5.6 -> 4.9 us). Inlining the RK4 step and the IK steps as well made the
tick slower (7.8 us), so those stay calls.

``_nrt`` is a numba compiler flag that its type stubs do not list, hence the untyped mapping.
"""

from __future__ import annotations

from typing import Any

from numba import njit

#: ``njit(**NO_NRT)``: cached, compiled without reference counting.
NO_NRT: dict[str, Any] = {"cache": True, "_nrt": False}

#: ``@kernel``: an allocation-free kernel compiled without reference counting.
kernel = njit(**NO_NRT)

#: ``@inline_kernel``: the same, inlined into its caller at numba's IR level.
inline_kernel = njit(inline="always", **NO_NRT)
