"""The first run's compile stage, shown on screen as its own progress, without an ETA.

A fresh install compiles the package's kernels once (about a minute and a half of CPU on this
project's 2-core machines, most of it the tick), then loads them from numba's disk cache
(:mod:`bimanual._cache`). Without a word on screen a new user sees a run bar stuck at 0 with
an ETA of many minutes. :class:`CompileWatch` watches the cache folder while a command
computes: as soon as a kernel is written there, it shows ``compiling kernels (first run
only)`` with the number of kernels compiled and the time spent, and a plain line when the
stage ends. A warm run writes nothing to the cache and prints nothing.

The kernels are counted by their index files (``*.nbi``, one per compiled function), which
the worker processes of ``reproduce`` write too, so one watcher in the main process sees
every process's compilation.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import Any

#: Seconds between two looks at the cache folder.
POLL_S = 0.5


def cache_folder() -> Path | None:
    """numba's cache folder for this source version, or None if numba was told no folder."""
    from bimanual._cache import configure_numba_cache

    configure_numba_cache()
    folder = os.environ.get("NUMBA_CACHE_DIR")
    return Path(folder) if folder else None


def cached_kernels(folder: Path | None) -> set[Path]:
    """The index files of the kernels in ``folder`` (none if it does not exist yet)."""
    if folder is None or not folder.is_dir():
        return set()
    return set(folder.rglob("*.nbi"))


class CompileWatch:
    """Show the compile stage while the ``with`` block runs, if anything compiles in it."""

    def __init__(self, folder: Path | None = None, poll_s: float = POLL_S) -> None:
        self._folder = cache_folder() if folder is None else folder
        self._poll_s = poll_s
        self._before: set[Path] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="compile-watch", daemon=True)
        self._bar: Any = None
        self._start = 0.0
        self.compiled = 0  #: kernels compiled (written to the cache) so far

    def __enter__(self) -> CompileWatch:
        self._before = cached_kernels(self._folder)
        self._start = time.perf_counter()
        self._thread.start()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self._stop.set()
        self._thread.join()
        self._update()
        if self._bar is not None:
            self._bar.close()
            wall = time.perf_counter() - self._start
            print(
                f"compiled {self.compiled} kernels in {wall:.0f} s; later runs load them "
                f"from {self._folder}",
                file=sys.stderr,
            )

    def _watch(self) -> None:
        while not self._stop.wait(self._poll_s):
            self._update()

    def _update(self) -> None:
        new = len(cached_kernels(self._folder) - self._before)
        if new == 0:
            return
        if self._bar is None:
            from tqdm import tqdm

            # No total (the number of kernels depends on the run), so no ETA: the count and
            # the time spent.
            self._bar = tqdm(
                desc="compiling kernels (first run only)", bar_format="{desc}: {n} [{elapsed}]"
            )
        self._bar.update(new - self.compiled)
        self.compiled = new
