"""The channel in the live loop (``teleop --channel``): arrival ticks, loss, the newest held,
and the session's leader and rendered force delayed by it."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bimanual.errors import InputError
from bimanual.teleop.channel import ChannelSettings, Link, LiveChannel
from bimanual.teleop.messages import DeviceCommand
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.session import TeleopSession

from .fakes import FakeBackend

DT = 1e-3


def test_a_packet_arrives_delay_ticks_later_and_the_newest_is_held() -> None:
    link = Link(ChannelSettings(delay_s=0.005), DT, 0)
    got = []
    for tick in range(20):
        link.send(tick, tick)
        got.append(link.receive(tick))
    assert got == [None] * 5 + list(range(15))  # ceil(5 ms / 1 ms) = 5 ticks late
    jittered = Link(ChannelSettings(delay_s=0.002, jitter_s=0.02, seed=3), DT, 0)
    newest = -1
    for tick in range(400):
        jittered.send(tick, tick)
        held = jittered.receive(tick)
        if held is not None:
            assert held >= newest and tick - 22 <= held <= tick - 2  # never an older one
            newest = held
    lossy = Link(ChannelSettings(loss_probability=0.3, seed=1), DT, 0)
    for tick in range(2000):
        lossy.send(tick, tick)
    assert 0.25 < lossy.lost / 2000 < 0.35
    dead = Link(ChannelSettings(loss_probability=1.0), DT, 0)
    dead.send(0, 0)
    assert dead.receive(10) is None


@pytest.mark.parametrize(
    ("values", "key"),
    [({"delay_s": -0.01}, "channel.delay_s"), ({"jitter_s": -1.0}, "channel.jitter_s"),
     ({"loss_probability": 1.5}, "channel.loss_probability")],
)  # fmt: skip
def test_bad_channel_settings_are_refused_naming_the_key(values: dict[str, Any], key: str) -> None:
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        ChannelSettings(**values)


def test_over_a_channel_the_leader_and_the_device_s_force_come_late(tmp_path: Path) -> None:
    """3 ticks each way: the leader holds for 3 ticks, then steps to where the device was 3
    ticks before; the force the device is sent is the one published 3 ticks before (none
    before that; the session publishes after each tick's step)."""
    backend = FakeBackend()
    channel = LiveChannel(ChannelSettings(delay_s=0.003), backend.dt)
    session = TeleopSession(
        backend, SafetyConfig(), out_dir=tmp_path, publish_every=1, channel=channel
    )
    session.control("start")
    session.tick(1)  # publishes once (channel tick 0): the device gets it 3 ticks on
    first = backend.snapshot()["rendered_force_device_n"]
    forces: list[Any] = []
    raw: list[Any] = []
    targets = []
    for k in range(8):
        position = (0.0, 0.0002 * k, 0.0)
        session.submit(DeviceCommand(k + 1, position, time.monotonic_ns()))
        session.tick(1)
        forces.append(session.state()["rendered_force_device_n"])
        raw.append(backend.snapshot()["rendered_force_device_n"])
        targets.append(backend.target.copy())
    steps = [c[0] for c in backend.calls if c[0] in ("step", "hold")]
    assert steps == ["hold"] * 3 + ["step"] * 5
    for k in range(3, 8):  # the device moved 0.2 mm a tick (the rate limit allows 0.5)
        expected = backend.home_left + backend.scale * np.array([0.0, 0.0002 * (k - 3), 0.0])
        assert np.allclose(targets[k], expected, atol=1e-12)
    assert forces[:2] == [[0.0, 0.0, 0.0]] * 2 and forces[2] == first and forces[3:] == raw[:5]
    assert raw[4] != raw[0]  # the force changed as the leader moved: the delay is seen


def test_teleop_refuses_a_bad_channel_value_in_one_line(cli: Any) -> None:
    for option, value in (("--channel-delay-ms", "-5"), ("--channel-loss", "1.5")):
        proc = cli("teleop", option, value)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and option in proc.stderr


def test_periods_caught_up_go_over_the_channel_one_packet_each() -> None:
    """A stall of 10 periods (3 ticks each way): the device's move over them is sent as ten
    packets, the leader gets it a period's share at a time, 3 ticks late. One packet for the
    ten arrived as the whole move in one tick: the ball fell within a second of a loaded
    live session."""
    backend = FakeBackend()
    channel = LiveChannel(ChannelSettings(delay_s=0.003), backend.dt)
    session = TeleopSession(backend, SafetyConfig(), channel=channel)
    session.control("start")
    session.submit(DeviceCommand(1, (0.0, 0.0, 0.0), time.monotonic_ns()))
    session.tick(1)  # channel tick 0: nothing arrived
    session.submit(DeviceCommand(11, (0.0, 0.002, 0.0), time.monotonic_ns()))
    session.tick(10)  # ticks 1..10: packets of 0.2 mm more each, tick 7's arrived by 10
    targets = [backend.target.copy()]
    for _ in range(4):
        session.tick(1)  # ticks 11..14: those of ticks 8, 9, 10, 11
        targets.append(backend.target.copy())
    assert [c for c in backend.calls if c[0] in ("step", "hold")] == [
        ("hold", 1), ("step", 10), ("step", 1), ("step", 1), ("step", 1), ("step", 1)
    ]  # fmt: skip
    expected = [0.0014, 0.0016, 0.0018, 0.002, 0.002]  # by hand: 0.2 mm x (sent tick)
    for target, y in zip(targets, expected, strict=True):
        assert np.allclose(target, backend.home_left + backend.scale * np.array([0, y, 0]))
