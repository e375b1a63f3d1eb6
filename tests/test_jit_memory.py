"""A kernel loaded from numba's disk cache holds its IR as bytes, and still links.

:mod:`bimanual._jit` drops the parsed LLVM module numba keeps for each cache-loaded kernel
(~15 MB of a 60 s ``bimanual simulate``) and parses it again when a new compilation calls
the kernel. Checked on a two-line module of its own, cached in the test's folder, so the
package's kernels and cache are not involved.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import numba
import pytest

import bimanual._jit  # noqa: F401  (installs the lazy linking)

SOURCE = """
from numba import njit

@njit(cache=True)
def twice(x):
    return 2.0 * x
"""


def _load(path: Path, name: str) -> ModuleType:
    """The module at ``path`` imported afresh under ``name`` (a new dispatcher each time)."""
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_cached_kernel_holds_bitcode_not_ir_and_links_into_a_new_compilation(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "kernel_twice.py"
    path.write_text(SOURCE)
    assert _load(path, "kernel_twice_a").twice(1.5) == 3.0  # compiled, written to the cache
    loaded = _load(path, "kernel_twice_b").twice
    assert loaded(1.5) == 3.0
    assert loaded.stats.cache_hits, "the second dispatcher did not load from the cache"
    library = next(iter(loaded.overloads.values())).library
    assert library._shared_module is None  # numba's default keeps the parsed module
    assert library._bimanual_bitcode

    @numba.njit
    def caller(x: float) -> float:
        return loaded(x) + 1.0  # compiling this links the loaded kernel's IR in

    assert caller(1.5) == 4.0
    assert library._shared_module is not None
