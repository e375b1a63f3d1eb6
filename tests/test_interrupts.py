"""Interrupts as requests, and workers that die with their parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from bimanual.interrupts import Interrupts


def test_a_signal_inside_the_block_is_noted_not_acted_on() -> None:
    with Interrupts() as interrupts:
        assert not interrupts.requested()
        os.kill(os.getpid(), signal.SIGTERM)  # would end the test run without the block
        os.kill(os.getpid(), signal.SIGHUP)
        time.sleep(0.01)
        assert interrupts.requested() and interrupts.name == "SIGTERM"  # the first one
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # restored


_POOL = textwrap.dedent(
    """
    import multiprocessing as mp, os, sys, time
    from bimanual.interrupts import die_with_parent

    def busy(_):  # a run in progress: not waiting on the pool's pipe
        print(os.getpid(), flush=True)
        time.sleep(60)

    with mp.get_context("fork").Pool(1, initializer={initializer}) as pool:
        pool.apply(busy, (0,))
    """
)


def _orphan_lives(initializer: str) -> bool:
    """Whether a busy pool worker is still alive 5 s after its parent's SIGKILL."""
    code = _POOL.format(initializer=initializer)
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None
    worker = int(parent.stdout.readline())
    os.kill(worker, 0)  # alive
    parent.kill()  # SIGKILL: no cleanup runs in the parent
    parent.wait()
    end = time.monotonic() + 5.0
    while time.monotonic() < end:
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return False
        time.sleep(0.05)
    os.kill(worker, signal.SIGKILL)
    return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux's")
def test_a_worker_dies_when_its_parent_is_killed() -> None:
    assert _orphan_lives("None")  # the case of the issue: a busy worker outlives its parent
    assert not _orphan_lives("die_with_parent")
