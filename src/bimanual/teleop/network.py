"""The network device: an external haptic driver streams positions in over UDP and receives
the force to render back, one reply datagram per accepted message.

The format is in ``docs/teleop.md`` and :mod:`bimanual.teleop.messages`. UDP fits a haptic
link: a late position is worth nothing, so there is no retransmission to wait for, and a lost
datagram is covered by the next one (the watchdog handles a lost link).
"""

from __future__ import annotations

import asyncio
import time
from typing import Any, cast

from bimanual.teleop.messages import (
    MessageDropped,
    decode_json,
    force_reply,
    parse_device_command,
    token_ok,
)
from bimanual.teleop.session import TeleopSession


def handle_device_datagram(
    session: TeleopSession, data: bytes, token: str | None, recv_ns: int
) -> bytes | None:
    """Validate one datagram, submit it, and return the reply (None when it was dropped).

    Drops are counted in ``session.drops`` under their reason: ``malformed``,
    ``out_of_range``, ``late``, ``unauthorized``. Nothing a sender does raises here.
    """
    try:
        obj = decode_json(data)
        if not token_ok(obj, token):
            raise MessageDropped("unauthorized", "missing or wrong token")
        if obj.get("type") != "device":
            raise MessageDropped("malformed", "type must be 'device'")
        command = parse_device_command(
            obj,
            recv_ns=recv_ns,
            workspace_half_m=session.safety.workspace_half_m,
            timeout_s=session.safety.timeout_s,
        )
    except MessageDropped as drop:
        session.drops.add(drop.reason)
        return None
    if not session.submit(command):
        return None
    return force_reply(session.state(), command.seq, session.applied_seq)


class DeviceDatagramProtocol(asyncio.DatagramProtocol):
    """asyncio UDP endpoint feeding :func:`handle_device_datagram`."""

    def __init__(self, session: TeleopSession, token: str | None) -> None:
        self.session = session
        self.token = token
        self.transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        # CPython 3.11's selector transport does not subclass DatagramTransport; it is one.
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: Any) -> None:
        reply = handle_device_datagram(self.session, data, self.token, time.monotonic_ns())
        if reply is not None and self.transport is not None:
            self.transport.sendto(reply, addr)
