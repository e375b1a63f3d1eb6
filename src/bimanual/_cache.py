"""Where numba keeps its compiled kernels: one folder per version of the source.

numba's on-disk cache checks only the source file of the function it caches, not the files
of the functions it calls, so an edit to ``robot/dynamics.py`` would leave a stale compiled
tick in ``sim/__pycache__``. Pointing ``NUMBA_CACHE_DIR`` at a folder named after a digest
of every numba-using source file of the package makes any such edit start a fresh cache.
A user's own ``NUMBA_CACHE_DIR`` is respected.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path


def source_digest(package_dir: Path) -> str:
    """A short digest of the package's compiled sources: every ``.py`` file that uses numba.

    Modules without numba code (reports, commands) cannot change a compiled kernel, so an
    edit there keeps the cache.
    """
    h = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text:
            h.update(str(path.relative_to(package_dir)).encode())
            h.update(text)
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
