"""Binding and control: loopback needs no token; otherwise control needs the printed one."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import aiohttp
import pytest

from bimanual.teleop.app import control_token, is_loopback

from .conftest import make_app


@pytest.mark.parametrize("host", ["127.0.0.1", "127.8.0.1", "localhost", "::1"])
def test_loopback_needs_no_token(host: str) -> None:
    assert is_loopback(host) and control_token(host, None) is None


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "::", "robot.local"])
def test_other_hosts_get_a_fresh_random_token(host: str) -> None:
    a, b = control_token(host, None), control_token(host, None)
    assert not is_loopback(host)
    assert a is not None and b is not None and a != b and len(a) >= 16


async def _ws_session(url: str, messages: list[dict]) -> list[dict]:
    """Connect, send ``messages``, return the non-state replies (hello, dropped...)."""
    replies: list[dict] = []
    async with aiohttp.ClientSession() as http, http.ws_connect(url) as ws:
        for m in messages:
            await ws.send_str(json.dumps(m))
        deadline = asyncio.get_running_loop().time() + 1.0
        while asyncio.get_running_loop().time() < deadline:
            try:
                msg = await ws.receive(timeout=0.2)
            except TimeoutError:
                continue
            if msg.type != aiohttp.WSMsgType.TEXT:
                break
            data = json.loads(msg.data)
            if data["type"] != "state":
                replies.append(data)
    return replies


def test_without_the_token_a_page_may_only_watch(tmp_path: Path) -> None:
    app = make_app(tmp_path)
    app.token = "let-me-in"  # as if bound beyond loopback
    app.start()
    try:
        base = f"ws://127.0.0.1:{app.port}/ws"
        start = {"type": "control", "action": "start"}
        device = {"type": "device", "seq": 1, "pos": [0, 0.01, 0]}
        watcher = asyncio.run(_ws_session(base, [start, device]))
        assert watcher[0] == {"type": "hello", "control": False}
        assert [r["reason"] for r in watcher[1:]] == ["unauthorized", "unauthorized"]
        assert not app.session.running and app.session.state()["waiting_for_device"]
        wrong = asyncio.run(_ws_session(base + "?token=let-me-out", [start]))
        assert wrong[0]["control"] is False and not app.session.running
        owner = asyncio.run(_ws_session(base + "?token=let-me-in", [start, device]))
        assert owner[0] == {"type": "hello", "control": True}
        assert owner[1]["type"] == "control_done" and app.session.running
        assert app.session.drops.as_dict() == {"unauthorized": 3}
    finally:
        app.stop()


def test_page_is_served_from_the_package(tmp_path: Path) -> None:
    app = make_app(tmp_path)
    app.start()

    async def fetch(path: str) -> tuple[int, str]:
        async with (
            aiohttp.ClientSession() as http,
            http.get(f"http://127.0.0.1:{app.port}{path}") as r,
        ):
            return r.status, await r.text()

    try:
        status, html = asyncio.run(fetch("/"))
        assert status == 200 and 'id="pad"' in html
        assert "http://" not in html and "https://" not in html  # no CDN: assets are local
        assert asyncio.run(fetch("/static/app.js"))[0] == 200
        assert asyncio.run(fetch("/static/view3d.js"))[0] == 200
    finally:
        app.stop()
