"""Where numba keeps its compiled kernels: one folder per version of the source.

numba's on-disk cache checks only the source file of the function it caches, not the files
of the functions it calls, so an edit to ``robot/dynamics.py`` would leave a stale compiled
tick in ``sim/__pycache__``. Pointing ``NUMBA_CACHE_DIR`` at a folder named after a digest
of every source file of the package that compiles code makes any such edit start a fresh
cache.
A user's own ``NUMBA_CACHE_DIR`` is respected.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
from pathlib import Path

#: A module that compiles code (or defines numba types) imports numba or the kernel decorators.
_COMPILES = re.compile(rb"^[ \t]*(?:from numba\b|import numba\b|from bimanual\._jit import)", re.M)


def compiled_sources(package_dir: Path) -> list[Path]:
    """The package's modules that compile code or define numba types, sorted.

    Modules that only mention numba (a docstring, a version in a report) cannot change a
    compiled kernel, so an edit there keeps the cache.
    """
    return [p for p in sorted(package_dir.rglob("*.py")) if _COMPILES.search(p.read_bytes())]


def source_digest(package_dir: Path) -> str:
    """A short digest of :func:`compiled_sources`: their paths and contents."""
    h = hashlib.sha256()
    for path in compiled_sources(package_dir):
        h.update(str(path.relative_to(package_dir)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def configure_numba_cache() -> None:
    """Set ``NUMBA_CACHE_DIR`` for this source version unless the user has set it."""
    if "NUMBA_CACHE_DIR" in os.environ:
        return
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "bimanual" / "numba"
    folder = str(base / source_digest(Path(__file__).parent))
    os.environ["NUMBA_CACHE_DIR"] = folder
    if "numba" in sys.modules:  # imported before us: numba read its config already
        sys.modules["numba"].config.CACHE_DIR = folder
