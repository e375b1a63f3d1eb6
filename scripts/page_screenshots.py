"""The docs' pictures of the page: the live session and the replay, at 1280 x 800.

usage: python scripts/page_screenshots.py [--out docs/figures]
(writes page_live.png and page_view.png; about a minute once the tick is compiled)

Debian's ``chromium`` driven by Playwright, WebGL on SwiftShader, as in
tests/teleop/test_page_e2e.py, whose checks these pictures once were a by-product of. Live: the
paper's scenario (configs/paper.toml) with the browser's pad, a drag of 15 % of the pad to the
right over about a second, then paused with the plots showing the drag, the hands' frames and
the contact force drawn. Replay: ``bimanual
view`` of fixed gains (pd-ff) and fuzzy gains (fuzzy-pd-ff) on the scenario's operator,
scrubbed to t = 8 s.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bimanual.cli import main
from bimanual.teleop.app import AppConfig, TeleopApp
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.simulation import open_backend

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "configs" / "paper.toml"
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]  # fmt: skip
WINDOW = {"width": 1280, "height": 800}
VIEW_AT_S = 8.0  # the replay's time on screen [s]
RUN_S = 10.5  # the replayed runs' duration [s]
MESHES_JS = (
    "window.liveView && liveView.meshesTotal > 0"
    " && liveView.meshesLoaded + liveView.meshesFailed === liveView.meshesTotal"
)
FRAMES_JS = "() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))"


def live(context: Any, path: Path, out_dir: Path) -> None:
    """The live page after a drag of the pad, paused."""
    app = TeleopApp(
        open_backend(SCENARIO, None), AppConfig(port=0, out_dir=out_dir), SafetyConfig()
    )
    app.start()
    try:
        page = context.new_page()
        page.goto(app.url)
        page.wait_for_selector("#role.on", timeout=15_000)
        page.wait_for_function(MESHES_JS, timeout=60_000)
        page.click("#btn-start")
        box = page.locator("#pad").bounding_box()
        x, y = box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5
        page.mouse.move(x, y)
        page.mouse.down()
        for k in range(1, 11):  # a hand's drag: 15 % of the pad over ~1 s
            page.mouse.move(x + 0.15 * box["width"] * k / 10, y)
            time.sleep(0.1)
        page.mouse.up()
        page.wait_for_function(
            "['err', 'force', 'kp'].every((p) => livePlots.hasTrace(p))", timeout=30_000
        )
        page.click("#btn-pause")
        page.wait_for_function("liveState() && !liveState().running", timeout=10_000)
        page.check("#show-frames")  # the hands' frames and the contact force's arrow
        page.check("#show-force")
        page.wait_for_function(
            "document.getElementById('r-session').textContent.startsWith('paused')"
        )
        page.evaluate(FRAMES_JS)
        page.screenshot(path=str(path))
        page.close()
    finally:
        app.stop()


def replay(context: Any, path: Path, runs: Path) -> None:
    """``bimanual view`` of a fixed-gain and a fuzzy-gain run at :data:`VIEW_AT_S`."""
    for name, controller in (("fixed", "pd-ff"), ("fuzzy", "fuzzy-pd-ff")):
        args = ["simulate", "--scenario", str(SCENARIO), "--controller", controller]
        code = main([*args, "--set", f"time.duration_s={RUN_S}", "--out", str(runs / name)])
        if code != 0:
            raise SystemExit(f"simulate --controller {controller} failed ({code})")
    server = subprocess.Popen(
        [sys.executable, "-m", "bimanual.cli", "view", str(runs), "--port", "0"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert server.stdout is not None
        line = server.stdout.readline()
        found = re.search(r"open (http://\S+)", line)
        if not found:
            raise SystemExit(f"bimanual view did not start: {line!r}")
        page = context.new_page()
        page.goto(found.group(1))
        page.wait_for_function("window.replayReady === true", timeout=30_000)
        page.fill("#seek-t", str(VIEW_AT_S))
        page.press("#seek-t", "Enter")
        page.wait_for_function(f"document.getElementById('ja-t').textContent === '{VIEW_AT_S:.3f}'")
        page.locator("#seek-t").blur()
        page.evaluate(FRAMES_JS)
        page.screenshot(path=str(path))
        page.close()
    finally:
        server.terminate()
        server.wait(timeout=10)


def run(out: Path) -> None:
    """Write ``page_live.png`` and ``page_view.png`` into ``out``."""
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(Path(tmp) / "profile"),
            executable_path=CHROMIUM,
            args=ARGS,
            headless=True,
            viewport=WINDOW,
        )
        try:
            live(context, out / "page_live.png", Path(tmp) / "recordings")
            replay(context, out / "page_view.png", Path(tmp) / "runs")
        finally:
            context.close()
    print(f"wrote {out / 'page_live.png'} and {out / 'page_view.png'}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    run(parser.parse_args().out)
