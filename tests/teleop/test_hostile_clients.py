"""Issue 35, cases 4-10: a web page, an old datagram, an absurd scenario or a hostile message
can neither take control, nor make a device render an unbounded force, nor stop or blind the
loop; a vanished page cannot end the others' stream."""

from __future__ import annotations

import asyncio
import json
import logging
import socket
import struct
import time
from pathlib import Path

import aiohttp
import numpy as np
import pytest

from bimanual.cli import main
from bimanual.errors import InputError
from bimanual.scenario.loading import load_scenario
from bimanual.sim import live
from bimanual.teleop.app import AppConfig, TeleopApp, control_token
from bimanual.teleop.auth import SequenceWindow, sign
from bimanual.teleop.loop_process import LoopProcess, _ChildLoop
from bimanual.teleop.messages import DeviceCommand
from bimanual.teleop.network import handle_device_datagram
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.server import Hub, ServerConfig, _on_message
from bimanual.teleop.session import TeleopSession

from .conftest import make_app
from .fakes import FakeBackend, started_child_loop

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"
KEY = "a-session-key-of-24-char"


async def _hello(url: str, origin: str | None = None) -> dict:
    headers = {} if origin is None else {"Origin": origin}
    async with aiohttp.ClientSession() as http, http.ws_connect(url, headers=headers) as ws:
        return json.loads((await ws.receive(timeout=5)).data)


# ---------------------------------------------------------------- 4: cross-site WebSocket


def test_a_page_of_another_origin_cannot_open_the_websocket(tmp_path: Path) -> None:
    app = make_app(tmp_path, loop="thread")
    app.allowed_origins = ("http://lab.test",)  # as --allow-origin http://lab.test
    app.start()
    try:
        url = f"ws://127.0.0.1:{app.port}/ws?token={app.token}"
        # before: {"control": true} to the page of http://evil.example, even without a token
        with pytest.raises(aiohttp.WSServerHandshakeError, match="403"):
            asyncio.run(_hello(url, "http://evil.example"))
        with pytest.raises(aiohttp.WSServerHandshakeError, match="403"):
            asyncio.run(_hello(url, f"http://127.0.0.1:{app.port}.evil.example"))
        own = f"http://127.0.0.1:{app.port}"
        assert asyncio.run(_hello(url, own)) == {"type": "hello", "control": True}
        assert asyncio.run(_hello(url, "http://lab.test"))["control"] is True  # allowed
        assert asyncio.run(_hello(url))["control"] is True  # no Origin: not a browser
    finally:
        app.stop()


def test_control_on_loopback_needs_the_token_unless_asked_otherwise(tmp_path: Path) -> None:
    app = make_app(tmp_path, loop="thread")
    assert app.token is not None and app.token in app.url
    assert app.device_key is None  # a local driver signs only with a given token
    app.start()
    try:
        base = f"ws://127.0.0.1:{app.port}/ws"
        own = f"http://127.0.0.1:{app.port}"
        assert asyncio.run(_hello(base, own))["control"] is False  # before: True
        assert asyncio.run(_hello(f"{base}?token={app.token}", own))["control"] is True
    finally:
        app.stop()
    assert control_token("127.0.0.1", None, no_token=True) is None
    with pytest.raises(InputError, match="only on loopback"):
        control_token("0.0.0.0", None, no_token=True)
    with pytest.raises(InputError, match="scheme://host"):
        TeleopApp(FakeBackend(), AppConfig(port=0, allowed_origins=("*",)))


# ---------------------------------------------------------------- 5: an earlier session


def _signed(seq: int, session: str | None, epoch: int = 7) -> bytes:
    msg: dict = {"type": "device", "epoch": epoch, "seq": seq, "pos": [0.0, 0.01, 0.0]}
    if session is not None:
        msg["session"] = session
    return sign(KEY, json.dumps(msg, separators=(",", ":")).encode())


def _handshake(session: TeleopSession, window: SequenceWindow) -> str:
    reply = handle_device_datagram(
        session, sign(KEY, b'{"type":"hello"}'), KEY, time.monotonic_ns(), window
    )
    assert reply is not None
    message = reply.rpartition(b"\n")[0]
    assert sign(KEY, message) == reply  # the nonce is signed: a forger cannot hand one out
    return str(json.loads(message)["session"])


def test_a_datagram_signed_in_an_earlier_session_is_refused(tmp_path: Path) -> None:
    # captured in earlier sessions with the same --token-file: one before nonces existed,
    # one signed for an earlier session's nonce
    earlier_nonce = "0f1e2d3c4b5a6978"
    captured = [_signed(6, None), _signed(5, earlier_nonce)]
    session = TeleopSession(FakeBackend(), SafetyConfig(), out_dir=tmp_path)
    window = SequenceWindow()
    for datagram in captured:
        reply = handle_device_datagram(session, datagram, KEY, time.monotonic_ns(), window)
        assert reply is not None
        assert b'"type":"force"' not in reply  # before: the first was taken, the leader moved
        assert json.loads(reply.rpartition(b"\n")[0])["type"] == "session"
    assert session.drops.as_dict() == {"replayed": 2}
    assert session.state()["waiting_for_device"]
    # the genuine device learns the new nonce (signed) and goes on
    fresh = _signed(1, _handshake(session, window), epoch=8)
    reply = handle_device_datagram(session, fresh, KEY, time.monotonic_ns(), window)
    assert reply is not None and json.loads(reply)["type"] == "force"
    assert not session.state()["waiting_for_device"]
    assert json.loads(reply)["session"] == window.session != earlier_nonce


# ---------------------------------------------------------------- 6: the rendered force


def test_an_absurd_ball_stiffness_or_device_force_is_refused() -> None:
    scenario = load_scenario(PAPER)
    assert scenario.config.device.force_limit_n == 9.0  # the Falcon's, from the file
    for key, value in [
        ("ball.stiffness_n_per_m", 1e308),
        ("device.force_limit_n", 1e6),
        ("device.force_limit_n", 0.0),
        ("device.force_feedback_gain", 1e300),
    ]:
        with pytest.raises(InputError, match=key.split(".")[1]):
            scenario.with_overrides({key: value})
    # before: `scenario check` accepted 1e308 N/m (exit 0)
    assert main(["scenario", "check", str(PAPER), "--set", "ball.stiffness_n_per_m=1e308"]) == 2


def test_the_rendered_force_is_scaled_down_to_the_device_limit() -> None:
    # hand-worked: |(30, -40, 0)| = 50 N, scaled by 9/50 to (5.4, -7.2, 0)
    np.testing.assert_allclose(
        live.limit_force(np.array([30.0, -40.0, 0.0]), 9.0), [5.4, -7.2, 0.0]
    )
    np.testing.assert_array_equal(live.limit_force(np.array([1.0, 2.0, 2.0]), 9.0), [1.0, 2.0, 2.0])
    assert not live.limit_force(np.array([np.nan, 1.0, 0.0]), 9.0).any()
    assert not live.limit_force(np.array([np.inf, 1e306, 0.0]), 9.0).any()
    huge = live.limit_force(np.array([1e306, -1e306, 0.0]), 9.0)  # the 1.01e306 N, finite
    np.testing.assert_allclose(huge, [9.0 / np.sqrt(2.0), -9.0 / np.sqrt(2.0), 0.0])


# ---------------------------------------------------------------- 7-8: fixed-width slots


def test_a_browser_seq_of_2_63_is_dropped_and_later_commands_still_apply() -> None:
    process = LoopProcess(TeleopSession(FakeBackend(), SafetyConfig()), 1e-3)
    hub = Hub(process, ServerConfig())
    shared = process._shared

    async def say(seq: int) -> dict | None:
        text = json.dumps({"type": "device", "seq": seq, "pos": [0.0, 0.01, 0.0]})
        return await _on_message(hub, text, True)

    # before: OverflowError after the slot's version went odd; no command read again
    assert asyncio.run(say(2**63)) == {
        "type": "dropped",
        "reason": "out_of_range",
        "detail": "out_of_range: seq must be at most 2^63 - 1",
    }
    assert asyncio.run(say(1)) is None
    command = shared.new_command()
    assert command is not None and command.seq == 1
    assert process.drops.as_dict() == {"out_of_range": 1}
    # and the slot itself cannot be left half-written by a value that does not fit
    with pytest.raises(OverflowError):
        shared.put_command(DeviceCommand(2**64, (0.0, 0.0, 0.0), 0))
    shared.put_command(DeviceCommand(2, (0.0, 0.02, 0.0), 0))
    command = shared.new_command()
    assert command is not None and command.seq == 2 and command.position[1] == 0.02


@pytest.fixture
def child(tmp_path: Path) -> _ChildLoop:
    """The loop process's side, in this process: its session, its UDP socket, its tick."""
    loop, parent = started_child_loop(tmp_path)
    loop.parent = parent  # type: ignore[attr-defined]  # kept open for the test
    return loop


def _send(child: _ChildLoop, *seqs: int) -> None:
    assert child.device is not None
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for seq in seqs:
        msg = {"type": "device", "seq": seq, "pos": [0.0, 0.01, 0.0]}
        sender.sendto(json.dumps(msg).encode(), child.device.getsockname())
    sender.close()
    time.sleep(0.05)


def test_udp_seqs_around_2_63_do_not_end_the_session(child: _ChildLoop) -> None:
    _send(child, 2**63 - 5, 2**63 + 5)
    child.tick(1)  # before: OverflowError writing applied_seq, the session ended
    assert child.shared.applied_seq == 2**63 - 5
    assert child.session.drops.as_dict() == {"out_of_range": 1}
    _send(child, 2**63 - 1)
    child.tick(1)
    assert child.shared.applied_seq == 2**63 - 1


# ---------------------------------------------------------------- 9: saved runs


def test_record_stop_without_a_recording_saves_nothing(tmp_path: Path) -> None:
    session = TeleopSession(FakeBackend(), SafetyConfig(), out_dir=tmp_path / "runs")
    stops = [session.control("record_stop") for _ in range(3)]
    session.tick(1)
    for stop in stops:  # before: an empty run marked completed, each time
        with pytest.raises(InputError, match="not recording"):
            stop.result()
    session.control("record_start")
    empty = session.control("record_stop")  # no tick ran: nothing to replay
    session.tick(1)
    with pytest.raises(InputError, match="no tick"):
        empty.result()
    assert not (tmp_path / "runs").exists() and not session.recording


def test_the_state_does_not_grow_with_the_saved_runs(tmp_path: Path) -> None:
    session = TeleopSession(FakeBackend(), SafetyConfig(), out_dir=tmp_path)
    session.control("start")
    sizes = []
    for k in range(1, 4):
        session.control("record_start")
        session.tick(1)
        session.submit(DeviceCommand(k, (0.0, 0.0, 0.0), time.monotonic_ns()))
        session.tick(1)
        session.control("record_stop")
        session.tick(1)
        state = session.state()
        # The link's flags are left out of the size: on a loaded machine the 100 ms between
        # the command and a tick can pass, and "input_lost": true is one character shorter.
        link = ("input_lost", "waiting_for_device")
        steady = {key: v for key, v in state.items() if key not in link}
        sizes.append(len(json.dumps(steady)))
        assert state["saved_count"] == k and state["last_saved"] == session.saved[-1]
    assert "saved" not in state  # before: the whole list, in every state message
    assert sizes[0] == sizes[1] == sizes[2]


# ---------------------------------------------------------------- 10: vanished pages


def _reset_clients(port: int, token: str, n: int) -> list[socket.socket]:
    """``n`` WebSocket clients, handshaken, that then vanish with a TCP reset."""
    request = (
        f"GET /ws?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
        "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
        "Sec-WebSocket-Version: 13\r\n\r\n"
    ).encode()
    clients = []
    for _ in range(n):
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)  # fills at once, unread
        s.settimeout(5)
        s.connect(("127.0.0.1", port))
        s.sendall(request)
        assert s.recv(4096).startswith(b"HTTP/1.1 101")
        clients.append(s)
    return clients


def test_pages_that_vanish_with_a_reset_do_not_end_the_stream(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    app = make_app(tmp_path, loop="thread")
    app.start()
    caplog.set_level(logging.WARNING, logger="bimanual.teleop.server")

    async def watch(seconds: float) -> int:
        url = f"ws://127.0.0.1:{app.port}/ws"
        async with aiohttp.ClientSession() as http, http.ws_connect(url) as ws:
            states, end = 0, time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    msg = await ws.receive(timeout=0.5)
                except TimeoutError:
                    continue
                states += msg.type == aiohttp.WSMsgType.TEXT and '"type":"state"' in msg.data
            return states

    try:
        for _ in range(3):  # rounds of 30 pages that vanish while the stream sends to them
            clients = _reset_clients(app.port, app.token or "", 30)
            time.sleep(0.6)  # unread state frames fill their sockets: sends to them wait
            for s in clients:
                s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                s.close()  # RST, not FIN
        states = asyncio.run(watch(1.5))
    finally:
        app.stop()
    assert states > 30  # 60 Hz for 1.5 s; before: none, the stream had ended silently
    logged = [r.getMessage() for r in caplog.records if "vanished" in r.getMessage()]
    assert logged, "a page dropped from the stream is logged"
