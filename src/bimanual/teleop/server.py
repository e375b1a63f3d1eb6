"""The web server: the page, its static assets, and one WebSocket for state and commands.

aiohttp (Apache-2.0) serves everything from the package itself (and the robot's meshes from
the user's cache, :mod:`bimanual.teleop.page`), so the page works offline.
The WebSocket ``/ws`` streams the session's state as JSON at ``stream_hz`` and accepts, from a
client that has control, ``device`` messages (when the browser is the device), ``control``
messages and its ``page_stats``. When a token is required (the server listens beyond the
loopback interface), a client gets control only with ``?token=...`` in the WebSocket URL;
without it the client watches and can write nothing.
"""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import dataclass, field
from typing import Any

from aiohttp import WSMsgType, web

from bimanual.errors import InputError
from bimanual.teleop.messages import (
    MessageDropped,
    decode_json,
    parse_device_command,
    token_ok,
)
from bimanual.teleop.page import PageScene, add_page_routes
from bimanual.teleop.session import SessionPort


@dataclass
class ServerConfig:
    """What the server needs besides the session.

    Attributes
    ----------
    device : str
        ``browser``, ``gamepad`` or ``network``: only the browser device takes ``device``
        messages over the WebSocket.
    token : str or None
        Required for control when not None.
    stream_hz : float
        State messages per second to each page [Hz].
    timing : callable
        ``timing(last)`` returns the paced loop's statistics over its newest ``last`` ticks,
        streamed with the state.
    scene : PageScene
        The robot scene the page draws (none: stick figures).
    """

    device: str = "browser"
    token: str | None = None
    stream_hz: float = 60.0
    timing: Any = field(default=lambda last: {})
    scene: PageScene = field(default_factory=lambda: PageScene(None, "no scene loaded"))


TIMING_WINDOW = 10_000
"""Ticks (and commands) the page's timing figures summarise: the last 10 s at 1 kHz. Over all
2^20 kept samples a percentile takes tens of milliseconds of the server's Python."""


class Hub:
    """The connected pages and the state stream to them."""

    def __init__(self, session: SessionPort, config: ServerConfig) -> None:
        self.session = session
        self.config = config
        self.clients: set[web.WebSocketResponse] = set()
        self.sent = 0
        self._timing: dict[str, Any] = {}
        self._timing_at = 0.0

    def state_message(self) -> str:
        """The state as one JSON text, with the loop's timing refreshed twice a second."""
        now = time.monotonic()
        if now - self._timing_at > 0.5:
            last = TIMING_WINDOW
            self._timing = {**self.config.timing(last), **self.session.latency_stats(last)}
            self._timing_at = now
        state = self.session.state()
        state.update(
            type="state",
            device=self.config.device,
            token_required=self.config.token is not None,
            timing=self._timing,
            controller=state.get("controller"),
        )
        return json.dumps(state, separators=(",", ":"))

    async def stream(self) -> None:
        """Send the state to every page at ``stream_hz`` until cancelled."""
        period = 1.0 / self.config.stream_hz
        loop = asyncio.get_running_loop()
        next_at = loop.time()
        while True:
            next_at += period
            if self.clients:
                text = self.state_message()
                for ws in list(self.clients):
                    if not ws.closed:
                        await ws.send_str(text)
                        self.sent += 1
            await asyncio.sleep(max(0.0, next_at - loop.time()))


HUB: web.AppKey[Hub] = web.AppKey("hub")


async def _state(request: web.Request) -> web.Response:
    hub: Hub = request.app[HUB]
    return web.Response(text=hub.state_message(), content_type="application/json")


async def _ws(request: web.Request) -> web.WebSocketResponse:
    hub: Hub = request.app[HUB]
    ws = web.WebSocketResponse(heartbeat=10.0, max_msg_size=4096)
    await ws.prepare(request)
    controls = token_ok({"token": request.query.get("token")}, hub.config.token)
    await ws.send_str(json.dumps({"type": "hello", "control": controls}))
    hub.clients.add(ws)
    try:
        async for msg in ws:
            if msg.type == WSMsgType.TEXT:
                reply = await _on_message(hub, msg.data, controls)
                if reply is not None:
                    await ws.send_str(json.dumps(reply))
    finally:
        hub.clients.discard(ws)
    return ws


async def _on_message(hub: Hub, text: str, controls: bool) -> dict[str, Any] | None:
    """Handle one page message; bad ones are dropped, counted, and answered with the reason."""
    session = hub.session
    recv_ns = time.monotonic_ns()
    try:
        obj = decode_json(text)
        kind = obj.get("type")
        # A watching client writes nothing, not even the page's statistics (they go into
        # the recorded run's statistics).
        if not controls:
            raise MessageDropped("unauthorized", "this page may only watch (no token)")
        if kind == "page_stats":
            session.page_stats = {k: v for k, v in obj.items() if k != "type"}
            return None
        if kind == "device":
            if hub.config.device != "browser":
                raise MessageDropped("unauthorized", f"the device is {hub.config.device}")
            command = parse_device_command(
                obj,
                recv_ns=recv_ns,
                workspace_half_m=session.safety.workspace_half_m,
                timeout_s=session.safety.timeout_s,
            )
            session.submit(command)
            return None
        if kind == "control":
            return await _control(session, obj)
        raise MessageDropped("malformed", f"unknown message type {kind!r}")
    except MessageDropped as drop:
        session.drops.add(drop.reason)
        return {"type": "dropped", "reason": drop.reason, "detail": str(drop)}


async def _control(session: SessionPort, obj: dict[str, Any]) -> dict[str, Any]:
    action = obj.get("action")
    try:
        future = session.control(str(action), obj.get("arg"))
    except InputError as exc:
        raise MessageDropped("malformed", str(exc)) from exc
    try:
        result = await asyncio.wrap_future(future)
    except Exception as exc:  # a failed action (bad name, no --out) is told, not fatal
        return {"type": "control_failed", "action": action, "error": str(exc)}
    return {"type": "control_done", "action": action, "result": result}


def build_app(session: SessionPort, config: ServerConfig) -> web.Application:
    """The aiohttp application: the page (:func:`~bimanual.teleop.page.add_page_routes`),
    ``/ws`` and ``/api/state``."""
    app = web.Application()
    hub = Hub(session, config)
    app[HUB] = hub
    add_page_routes(app, "live", config.scene)
    app.router.add_get("/ws", _ws)
    app.router.add_get("/api/state", _state)

    async def start_stream(app: web.Application) -> Any:
        task = asyncio.create_task(hub.stream())
        yield
        task.cancel()
        for ws in list(hub.clients):
            await ws.close()

    app.cleanup_ctx.append(start_stream)
    return app
