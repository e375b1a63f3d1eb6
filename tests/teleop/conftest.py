"""Shared fixtures: a running teleoperation app on an ephemeral loopback port."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from bimanual.teleop.app import AppConfig, TeleopApp
from bimanual.teleop.safety import SafetyConfig

from .fakes import FakeBackend


def make_app(
    tmp_path: Path, device: str = "browser", host: str = "127.0.0.1", **safety: float
) -> TeleopApp:
    """A TeleopApp over the fake backend on a free port (not started)."""
    config = AppConfig(device=device, host=host, port=0, out_dir=tmp_path / "runs")
    return TeleopApp(FakeBackend(), config, SafetyConfig(**safety))


@pytest.fixture
def network_app(tmp_path: Path) -> Iterator[TeleopApp]:
    """A started app whose device is the UDP network device."""
    app = make_app(tmp_path, device="network")
    app.start()
    app.session.control("start").result(timeout=5)
    yield app
    app.stop()
