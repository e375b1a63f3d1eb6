"""Shared fixtures: a running teleoperation app on an ephemeral loopback port."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from bimanual.teleop.app import DEFAULT_LOOP, AppConfig, TeleopApp
from bimanual.teleop.safety import SafetyConfig

from .fakes import FakeBackend


def make_app(
    tmp_path: Path,
    device: str = "browser",
    host: str = "127.0.0.1",
    loop: str = DEFAULT_LOOP,
    **safety: float,
) -> TeleopApp:
    """A TeleopApp over the fake backend on a free port (not started)."""
    config = AppConfig(device=device, host=host, port=0, out_dir=tmp_path / "runs", loop=loop)
    return TeleopApp(FakeBackend(), config, SafetyConfig(**safety))


#: The network tests' watchdog timeout [s]. The default 0.1 s is 100 periods at 1 kHz; on a
#: loaded 2-core machine the client process (or the server thread) can stall that long,
#: which trips the watchdog where the test means no silence. 0.3 s keeps the behaviour
#: under test (a silence trips it once, the leader holds) and the margin.
NETWORK_TIMEOUT_S = 0.3


@pytest.fixture
def network_app(tmp_path: Path) -> Iterator[TeleopApp]:
    """A started app whose device is the UDP network device, its loop a thread of this
    process, so that the tests can look into the session and the fake backend (the loop
    process's own tests: test_loop_process.py)."""
    app = make_app(tmp_path, device="network", loop="thread", timeout_s=NETWORK_TIMEOUT_S)
    app.start()
    app.session.control("start").result(timeout=5)
    yield app
    app.stop()
