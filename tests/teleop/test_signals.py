"""``teleop --record`` keeps its recording whichever signal ends it (SIGTERM and SIGHUP
lost it before; SIGINT saved it)."""

from __future__ import annotations

import asyncio
import json
import re
import signal
import subprocess
import sys
from pathlib import Path

import aiohttp
import pyarrow.parquet as pq
import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"


async def _drive(address: str, seconds: float) -> None:
    """Be the browser device for ``seconds`` (``address``: ``127.0.0.1:PORT/?token=...``, the
    printed URL's): the loop steps only while a device speaks."""
    url = "ws://" + address.replace("/?", "/ws?")
    async with aiohttp.ClientSession() as http, http.ws_connect(url) as ws:
        for seq in range(1, round(seconds * 100) + 1):
            await ws.send_str(json.dumps({"type": "device", "seq": seq, "pos": [0, 0.001, 0]}))
            await asyncio.sleep(0.01)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_signal_saves_the_recording(tmp_path: Path, sig: signal.Signals) -> None:
    argv = [sys.executable, "-m", "bimanual.cli", "teleop", "--scenario", str(PAPER),
            "--record", "--port", "0", "--no-meshes", "--out", str(tmp_path)]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()  # the URL: the session runs and records
    match = re.search(r"http://(127.0.0.1:\d+/\?token=\S+)", line)
    assert match, (line, proc.communicate())
    asyncio.run(_drive(match.group(1), 0.5))
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=180)  # the save may compile on an empty cache
    assert proc.returncode == 0, err
    assert "bimanual teleop: saved" in out and "Traceback" not in err
    (run,) = tmp_path.glob("teleop-*")
    summary = json.loads((run / "summary.json").read_text())
    assert summary["ticks"] > 0
    assert pq.read_table(run / "timeseries.parquet").num_rows == summary["ticks"] + 1


def test_a_failing_loop_ends_the_session_with_its_reason(tmp_path: Path) -> None:
    from .conftest import make_app

    app = make_app(tmp_path)

    def broken(stop: object, duration_s: object) -> None:
        raise ValueError("the tick diverged")

    app.loop.run = broken  # type: ignore[method-assign]
    app.start()
    try:
        app.wait()  # returns: the loop thread ended
        assert app.failure == "ValueError: the tick diverged"
        assert app.stopping.is_set()  # the server and devices are told to stop too
    finally:
        app.stop()
