"""The device message format: every malformed case is dropped with its reason."""

from __future__ import annotations

import json

import pytest

from bimanual.teleop.messages import (
    MAX_MESSAGE_BYTES,
    MessageDropped,
    decode_json,
    parse_device_command,
    token_ok,
)

NOW = 10_000_000_000


def parse(obj: object) -> object:
    raw = json.dumps(obj).encode() if not isinstance(obj, bytes) else obj
    return parse_device_command(decode_json(raw), recv_ns=NOW, workspace_half_m=0.05, timeout_s=0.1)


def test_a_valid_message() -> None:
    cmd = parse({"type": "device", "seq": 3, "pos": [0.01, -0.02, 0], "t_send_ns": NOW - 10})
    assert cmd.seq == 3 and cmd.position == (0.01, -0.02, 0.0)
    assert cmd.recv_ns == NOW and cmd.send_ns == NOW - 10


@pytest.mark.parametrize(
    "raw",
    [
        b"not json",
        b"[1, 2, 3]",
        b'{"seq": 1, "pos": [0, 0, 0]',
        b"\xff\xfe",
        b'{"seq": 1, "pos": [0, 0, 0], "pad": "' + b"x" * MAX_MESSAGE_BYTES + b'"}',
        {"pos": [0, 0, 0]},
        {"seq": -1, "pos": [0, 0, 0]},
        {"seq": 1.5, "pos": [0, 0, 0]},
        {"seq": True, "pos": [0, 0, 0]},
        {"seq": 1},
        {"seq": 1, "pos": [0, 0]},
        {"seq": 1, "pos": [0, 0, 0, 0]},
        {"seq": 1, "pos": [0, "a", 0]},
        {"seq": 1, "pos": [0, None, 0]},
        {"seq": 1, "pos": [0, True, 0]},
        {"seq": 1, "pos": "0,0,0"},
        b'{"seq": 1, "pos": [NaN, 0, 0]}',
        b'{"seq": 1, "pos": [Infinity, 0, 0]}',
        {"seq": 1, "pos": [0, 0, 0], "t_send_ns": "soon"},
    ],
)
def test_malformed(raw: object) -> None:
    with pytest.raises(MessageDropped) as info:
        parse(raw)
    assert info.value.reason == "malformed"


@pytest.mark.parametrize("pos", [[0.051, 0, 0], [0, -0.2, 0], [0, 0, 1e9]])
def test_out_of_range(pos: list[float]) -> None:
    with pytest.raises(MessageDropped) as info:
        parse({"seq": 1, "pos": pos})
    assert info.value.reason == "out_of_range"


def test_late_by_the_senders_stamp() -> None:
    parse({"seq": 1, "pos": [0, 0, 0], "t_send_ns": NOW - 100_000_000})  # exactly 100 ms: ok
    with pytest.raises(MessageDropped) as info:
        parse({"seq": 1, "pos": [0, 0, 0], "t_send_ns": NOW - 100_000_001})
    assert info.value.reason == "late"


def test_token() -> None:
    assert token_ok({}, None)
    assert token_ok({"token": "abc"}, "abc")
    assert not token_ok({}, "abc")
    assert not token_ok({"token": "abd"}, "abc")
    assert not token_ok({"token": 123}, "abc")
