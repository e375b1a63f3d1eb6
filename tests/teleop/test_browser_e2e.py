"""End to end in a real headless Chromium: open the page, drag the pad, the arms follow.

Uses Debian's ``chromium`` (installed by ``.ci/run``) driven by Playwright; never a browser
that Playwright downloads. The screenshot is saved to ``tests/teleop/artifacts/teleop.png``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from bimanual.teleop.app import AppConfig, TeleopApp
from bimanual.teleop.backend import LiveBackend
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.simulation import open_backend

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = Path(__file__).parent / "artifacts"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

# Skipped only on a developer machine without chromium; in CI (.ci/run installs it) it must run.
pytestmark = pytest.mark.skipif(
    not Path(CHROMIUM).exists() and not os.environ.get("CI"),
    reason="Debian's chromium is not installed (apt-get install chromium; .ci/run does)",
)


def _backend() -> LiveBackend:
    # The real simulation, on the paper's scenario.
    return open_backend(ROOT / "configs" / "paper.toml", None)


def test_drag_the_pad_moves_the_leader_and_the_follower_keeps_the_ball(tmp_path: Path) -> None:
    playwright_api = pytest.importorskip("playwright.sync_api")
    backend = _backend()
    app = TeleopApp(backend, AppConfig(port=0, out_dir=tmp_path / "runs"), SafetyConfig())
    app.start()
    try:
        with playwright_api.sync_playwright() as pw:
            context = pw.chromium.launch_persistent_context(
                tempfile.mkdtemp(dir=tmp_path),
                executable_path=CHROMIUM,
                args=ARGS,
                headless=True,
                viewport={"width": 1280, "height": 900},
            )
            page = context.new_page()
            page.goto(app.url)
            page.wait_for_selector("#role.on", timeout=30_000)
            before = app.session.state()
            page.click("#btn-start")
            box = page.locator("#pad").bounding_box()
            assert box is not None
            cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            page.mouse.move(cx, cy)
            page.mouse.down()
            # Drag 30% of the pad to the right (device +y) over ~1 s, as a hand would.
            # (ten moves: each waits for the page's frame, up to 1.8 s on the loaded machine)
            for k in range(1, 11):
                page.mouse.move(cx + 0.3 * box["width"] / 2 * k / 10, cy)
                time.sleep(0.1)
            page.mouse.up()
            time.sleep(1.0)  # the follower settles
            page.wait_for_function("document.getElementById('r-t').textContent !== '—'")
            # Before the screenshot, which stalls a software-rendered page (and so its
            # device messages) long enough to trip the 100 ms watchdog on a loaded machine.
            # A stall of the page beyond the watchdog's 100 ms (CI's two cores run the suite
            # beside it) loses the link until the next message: wait for it back.
            for _ in range(30):
                after = app.session.state()
                if not after["input_lost"]:
                    break
                time.sleep(0.1)
            ARTIFACTS.mkdir(exist_ok=True)
            page.screenshot(path=str(ARTIFACTS / "teleop.png"))
            page_rate = page.evaluate("stateHz")
            context.close()
    finally:
        app.stop()
    moved_left = np.subtract(after["hand_left"], before["hand_left"])
    moved_right = np.subtract(after["hand_right"], before["hand_right"])
    print(f"leader moved {moved_left} m, follower {moved_right} m, page {page_rate} state/s")
    print(f"screenshot: {ARTIFACTS / 'teleop.png'}")
    assert after["t"] > 1.0  # the loop ran while the page drove it
    assert moved_left[1] > 0.005  # the leader's hand followed the drag along +y (> 5 mm)
    # The follower followed: same direction, within 2 mm of the leader's displacement.
    assert abs(moved_right[1] - moved_left[1]) < 0.002
    assert after["ball_state"] == "held"
    assert after["outcome"] in (None, "completed")
    assert not after["input_lost"]
    assert page_rate >= 30  # the page received >= 30 state messages per second
