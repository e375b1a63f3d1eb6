"""Suite-wide order: the compile-mode audit first.

``tests/test_jit_policy.py``'s audit compiles every kernel of the package in a fresh process.
With the suite's numba cache still empty (a fresh clone, CI) it compiles into that cache, so
it must run before any test compiles: it is then the suite's first compilation, which every
later test loads, instead of a second one of its own (~110 s on 2 cores).
"""

from __future__ import annotations

import pytest

AUDIT = (
    "test_jit_policy.py::test_nothing_compiles_in_an_inherited_mode_and_no_kernel_returns_an_array"
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Move the audit to the front of the run (if it was collected)."""
    first = [item for item in items if item.nodeid.endswith(AUDIT)]
    items[:] = first + [item for item in items if item not in first]
