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
    newest_rule = ChannelSettings(delay_s=0.002, jitter_s=0.02, seed=3, jitter_buffer=False)
    jittered = Link(newest_rule, DT, 0)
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


def _targets_y(session: TeleopSession, backend: FakeBackend, commands: list[tuple[int, float]]):
    """Tick once per ``(seq, y)`` command; the leader's target y [m] after each tick."""
    out = []
    for seq, y in commands:
        session.submit(DeviceCommand(seq, (0.0, y, 0.0), time.monotonic_ns()))
        session.tick(1)
        out.append((backend.target[1] - backend.home_left[1]) / backend.scale)
    return np.asarray(out)


@pytest.mark.parametrize(("catch_up", "steps"), [(0.0, 10), (1.0, 5)])
def test_a_burst_reaches_the_backend_in_equal_steps(catch_up: float, steps: int) -> None:
    """A sender that stalled sends 10 periods' samples at once (seq 1 to 11, 0.4 mm): the
    leader gets the move in 10 / (1 + catch_up) equal steps, one a tick, not in one tick
    (the old code: 0.4 mm in the first tick, under the 0.5 mm rate limit). Over a 3-tick
    channel the same steps come 3 ticks later."""
    for channel in (None, LiveChannel(ChannelSettings(delay_s=0.003), DT)):
        backend = FakeBackend()
        session = TeleopSession(backend, SafetyConfig(catch_up=catch_up), channel=channel)
        session.control("start")
        lag = 0 if channel is None else 3
        got = _targets_y(session, backend, [(1, 0.0)] + [(11, 0.0004)] * (12 + lag))
        expected = np.minimum(np.arange(1, 13) * 0.0004 / steps, 0.0004)  # by hand
        assert np.allclose(got[1 + lag :], expected, rtol=0, atol=1e-15)
        assert session.applied_seq == 11  # noted once the stream reached it


def test_jittered_packets_reach_the_backend_one_period_at_a_time() -> None:
    """10 ms of jitter over 5 ms, no loss, the device moving 0.01 mm a period: with the
    jitter buffer the leader's target is the device's position D_p = ceil(15 ms / 1 ms) = 15
    ticks before, so no step exceeds the device's own move a period. The newest-arrived rule
    steps up to ~10 periods' move at once (the hold-then-jump)."""
    moves = {}
    for buffered in (True, False):
        settings = ChannelSettings(delay_s=0.005, jitter_s=0.01, seed=4, jitter_buffer=buffered)
        backend = FakeBackend()
        session = TeleopSession(backend, SafetyConfig(), channel=LiveChannel(settings, DT))
        session.control("start")
        got = _targets_y(session, backend, [(k + 1, 1e-5 * k) for k in range(600)])
        if buffered:
            assert np.allclose(got[15:], 1e-5 * np.arange(585), rtol=0, atol=1e-15)
        moves[buffered] = np.abs(np.diff(got[15:])).max()
    assert moves[True] <= 1e-5 * (1 + 1e-9) and moves[False] >= 5e-5


def test_the_jitter_buffer_holds_the_newest_sent_d_p_ticks_before() -> None:
    """The live link with the buffer, with losses: at tick j the newest packet not lost sent
    by j - D_p (D_p = ceil((4 + 6) ms / 1 ms) = 10), the offline schedule's rule."""
    link = Link(ChannelSettings(delay_s=0.004, jitter_s=0.006, loss_probability=0.2, seed=2), DT, 0)
    held = []
    for tick in range(3000):
        link.send(tick, tick)
        held.append(link.receive(tick))
    assert held[:10] == [None] * 10  # nothing due before D_p
    due = [h for h in held[10:] if h is not None]
    ticks = [t for t, h in enumerate(held) if h is not None]
    assert all(t - h >= 10 for t, h in zip(ticks, due, strict=True))
    assert sum(t - h == 10 for t, h in zip(ticks, due, strict=True)) / len(due) > 0.75  # 1 - p
    assert np.all(np.diff(due) >= 0)
