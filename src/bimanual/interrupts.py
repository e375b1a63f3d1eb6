"""Interrupts as requests: SIGINT, SIGTERM and SIGHUP noted, acted on between chunks of work.

Inside ``with Interrupts() as interrupts:`` those signals set a flag instead of ending the
process; the work polls :meth:`Interrupts.requested` at safe points (between chunks of the
compiled loop), stops there, and keeps what it computed: a simulation ends with outcome
``interrupted`` and saves its data so far. Outside the main thread (where Python cannot
install handlers) it does nothing and signals act as before.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
from types import FrameType, TracebackType
from typing import Any

#: The signals deferred: Ctrl-C, ``kill``, a closed terminal.
SIGNALS = tuple(
    s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None
)


class Interrupts:
    """Defer :data:`SIGNALS` to a flag for the duration of a ``with`` block.

    Attributes
    ----------
    signum : int or None
        The first signal received, None while none was.
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}

    def _note(self, signum: int, _frame: FrameType | None) -> None:
        if self.signum is None:
            self.signum = signum

    def requested(self) -> bool:
        """Whether a signal asked the work to stop."""
        return self.signum is not None

    @property
    def name(self) -> str | None:
        """The received signal's name (``"SIGTERM"``), None while none was."""
        return None if self.signum is None else signal.Signals(self.signum).name

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for s in SIGNALS:
                self._previous[s] = signal.signal(s, self._note)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        for s, previous in self._previous.items():
            signal.signal(s, previous)
        self._previous.clear()


#: ``prctl`` option: the signal a process gets when the thread that forked it exits (Linux).
_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Have this (worker) process killed when its parent dies, even by SIGKILL (Linux).

    A pool's initializer: a ``reproduce`` or ``compare`` killed outright otherwise leaves its
    workers running for seconds, still writing files. Elsewhere it does nothing.
    """
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() == 1:  # the parent died before prctl took effect
        os._exit(1)
