"""The decorator of the allocation-free kernels that a simulation tick calls.

numba reference-counts every array it passes or views; in these branchy loops LLVM cannot
prune the counts, and the atomic increments cost more than the arithmetic (measured: 14
centre-of-sets evaluations take 2.4 us without them, 8.8 us with). The kernels below never
allocate, and every array they touch is owned by their caller, so they are compiled without
numba's runtime (NRT) reference counting. ``_nrt`` is a numba compiler flag that its type
stubs do not list, hence the untyped mapping.
"""

from __future__ import annotations

from typing import Any

from numba import njit

_FLAGS: dict[str, Any] = {"cache": True, "_nrt": False}

kernel = njit(**_FLAGS)
