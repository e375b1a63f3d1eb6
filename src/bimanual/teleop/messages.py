"""The wire format of live device commands, shared by the browser and network devices.

A device message is one JSON object (see ``docs/teleop.md``)::

    {"type": "device", "seq": 12, "pos": [0.01, -0.02, 0.0],
     "t_send_ns": 123456789, "token": "..."}

``pos`` is the device position [m] in the haptic device frame; ``seq`` a non-negative integer
that increases with every message; ``t_send_ns`` (optional) the sender's
``time.monotonic_ns()``, meaningful only on the same host, used to drop late messages and to
measure latency; ``token`` is required when the server was bound to a non-loopback address.
"""

from __future__ import annotations

import hmac
import json
import math
from dataclasses import dataclass
from typing import Any

from bimanual.teleop.safety import Vec3, check_workspace

MAX_MESSAGE_BYTES = 1024
"""A device message is ~100 bytes; anything much longer is not one (and is not parsed)."""


class MessageDropped(Exception):  # noqa: N818 - a drop is an outcome, not an error
    """A message that must be dropped; ``reason`` is the counter it goes to."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


@dataclass(frozen=True)
class DeviceCommand:
    """A validated device command.

    Attributes
    ----------
    seq : int
        Sender's sequence number.
    position : tuple of float
        Device position [m], device frame.
    recv_ns : int
        ``time.monotonic_ns()`` when the server received it.
    send_ns : int or None
        Sender's ``time.monotonic_ns()`` when it sent it, if given.
    """

    seq: int
    position: Vec3
    recv_ns: int
    send_ns: int | None = None


def decode_json(data: bytes | str) -> dict[str, Any]:
    """Decode one JSON object, or raise :class:`MessageDropped` (``malformed``)."""
    if len(data) > MAX_MESSAGE_BYTES:
        raise MessageDropped("malformed", f"message longer than {MAX_MESSAGE_BYTES} bytes")
    try:
        obj = json.loads(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise MessageDropped("malformed", f"not JSON ({exc})") from exc
    if not isinstance(obj, dict):
        raise MessageDropped("malformed", "not a JSON object")
    return obj


def token_ok(obj: dict[str, Any], token: str | None) -> bool:
    """Return True when no token is required or the message carries the right one."""
    if token is None:
        return True
    given = obj.get("token")
    return isinstance(given, str) and hmac.compare_digest(given.encode(), token.encode())


def _position(value: Any) -> Vec3:
    if not isinstance(value, list) or len(value) != 3:
        raise MessageDropped("malformed", "pos must be a list of 3 numbers")
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise MessageDropped("malformed", "pos must hold numbers")
    pos = (float(value[0]), float(value[1]), float(value[2]))
    if not all(math.isfinite(p) for p in pos):
        raise MessageDropped("malformed", "pos must be finite")
    return pos


def _int_field(obj: dict[str, Any], key: str, required: bool) -> int | None:
    value = obj.get(key)
    if value is None and not required:
        return None
    if not isinstance(value, int) or isinstance(value, bool) or value < 0:
        raise MessageDropped("malformed", f"{key} must be a non-negative integer")
    return value


def parse_device_command(
    obj: dict[str, Any], *, recv_ns: int, workspace_half_m: float, timeout_s: float
) -> DeviceCommand:
    """Validate a decoded device message.

    Raises
    ------
    MessageDropped
        ``malformed`` (bad field), ``out_of_range`` (outside the workspace box) or ``late``
        (sent more than ``timeout_s`` before it arrived, by the sender's stamp).
    """
    seq = _int_field(obj, "seq", required=True)
    assert seq is not None
    pos = _position(obj.get("pos"))
    send_ns = _int_field(obj, "t_send_ns", required=False)
    if not check_workspace(pos, workspace_half_m):
        raise MessageDropped("out_of_range", f"pos {pos} outside +-{workspace_half_m} m")
    if send_ns is not None and (recv_ns - send_ns) > timeout_s * 1e9:
        raise MessageDropped("late", f"arrived {(recv_ns - send_ns) / 1e6:.1f} ms after sent")
    return DeviceCommand(seq=seq, position=pos, recv_ns=recv_ns, send_ns=send_ns)


def force_reply(state: dict[str, Any], last_seq: int, applied_seq: int) -> bytes:
    """Encode the reply to a network device: the force to render and the task's state."""
    reply = {
        "type": "force",
        "seq": last_seq,
        "applied_seq": applied_seq,
        "t": state.get("t"),
        "force": state.get("rendered_force_device_n"),
        "ball_state": state.get("ball_state"),
        "outcome": state.get("outcome"),
        "input_lost": bool(state.get("input_lost", False)),
    }
    return json.dumps(reply, separators=(",", ":")).encode()
