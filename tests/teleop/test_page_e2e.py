"""The page in a real headless Chromium on the real simulation: live and replay.

Debian's ``chromium`` driven by Playwright (never a browser Playwright downloads), one browser
for the module, at a laptop's window (1280 x 800); every control is also checked on screen at
a monitor's (1920 x 1080, the window resized: the live page's layout at three sizes is
test_page_session.py's). Live: the iCub's meshes are drawn (bright pixels where the chest's
meshes project), every control is on screen without scrolling, a click on the pad does not
move the device, a drag does and the plots then show a trace, and the meshes' hands are our
FK's. Replay (``bimanual view`` itself, as a user starts it): scrub to t = 10 s and the page
shows that tick's joint values, as the parquet holds them, and its meshes' hands are the
recorded hands; played at 2x, its clock advances 2 s a second of the page's own frame clock.
Screenshots go to ``tests/teleop/artifacts/``.
"""

from __future__ import annotations

import itertools
import os
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from bimanual.cli import main
from bimanual.teleop.app import AppConfig, TeleopApp
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.simulation import open_backend

from .test_browser_e2e import ARGS, ARTIFACTS, CHROMIUM, ROOT

pytestmark = pytest.mark.skipif(
    not Path(CHROMIUM).exists() and not os.environ.get("CI"),
    reason="Debian's chromium is not installed (apt-get install chromium; .ci/run does)",
)

#: WebGL in headless chromium without a GPU: ANGLE on SwiftShader, Chromium's CPU renderer.
WEBGL_ARGS = ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
VIEWPORT = (1280, 800)
#: The other window size every control must fit in.
MONITOR = {"width": 1920, "height": 1080}
BACKGROUND = np.array([0x0C, 0x10, 0x14])
HAND_TOL_M = 1e-3  # the meshes' hand frames against our FK (the issue's criterion)
SEEK_S = 10.0
RUN_S = 10.5  # the two compared runs' duration [s]
#: The replay's speed in the check of its clock: with the runs' 9.5 s after t = 1 s, the page
#: has 4.75 s to draw the frames the check waits for before the runs end (a frame took 0.35 s
#: on the loaded machine; at 5x the runs ran to their end once before the check paused them).
PLAY_SPEED = 2
#: Wait for the page's next two frames (what a resize or a new state draws is then drawn).
FRAMES_JS = "() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))"
#: Record ``[frame time (ms), replay clock (s)]`` every frame, after the replay's own frame
#: callback (registered later, so called later in each frame, with the same frame time).
PROBE_JS = """() => {
  window.probe = [];
  const sample = (now) => { probe.push([now, replayTime()]);
                            if (probe.length < 1e5) requestAnimationFrame(sample); };
  requestAnimationFrame(sample);
}"""
#: Click Pause once the clock has moved 0.5 s from t = 1 s in at least three frames.
PAUSE_WHEN_JS = """() => {
  const ready = replayTime() >= 1.5 && new Set(probe.map((s) => s[1])).size >= 4;
  if (ready) document.getElementById("btn-play").click();
  return ready;
}"""

MESHES_LOADED_JS = (
    "window.liveView && liveView.meshesTotal > 0"
    " && liveView.meshesLoaded + liveView.meshesFailed === liveView.meshesTotal"
)
#: Every visible control or readout lies inside the window, and the page does not scroll.
OFF_SCREEN_JS = """() => {
  const W = innerWidth, H = innerHeight, out = [];
  const sel = "button, select, input, canvas, #readout td, #joints td, .plot";
  for (const el of document.querySelectorAll(sel)) {
    if (!el.offsetParent) continue;  // not shown in this mode
    const r = el.getBoundingClientRect();
    if (r.left < 0 || r.top < 0 || r.right > W + 0.5 || r.bottom > H + 0.5)
      out.push(`${el.tagName}#${el.id || el.className} ${JSON.stringify(r)}`);
    if (el.tagName === "TD" && el.scrollWidth > el.clientWidth + 1)
      out.push(`${el.id} overflows: ${el.textContent}`);
  }
  const d = document.documentElement;
  if (d.scrollHeight > H || d.scrollWidth > W)
    out.push(`scrolls ${d.scrollWidth}x${d.scrollHeight}`);
  return out;
}"""


def _bright_share(png: Path, box: list[float]) -> float:
    """The share of pixels in ``box`` brighter than the grid (the meshes are light grey)."""
    from PIL import Image

    image = np.asarray(Image.open(png).convert("RGB")).astype(int)
    x0, y0, x1, y1 = (round(v) for v in box)
    region = image[max(y0, 0) : y1, max(x0, 0) : x1]
    lit = (region - BACKGROUND).max(axis=2) > 60
    return float(lit.mean())


def _fits_a_monitor(page: Any) -> list[str]:
    """What lies off screen at 1920 x 1080 (the window back at its size afterwards)."""
    page.set_viewport_size(MONITOR)
    page.evaluate(FRAMES_JS)
    off = page.evaluate(OFF_SCREEN_JS)
    page.set_viewport_size({"width": VIEWPORT[0], "height": VIEWPORT[1]})
    page.evaluate(FRAMES_JS)
    return list(off)


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """One chromium session, shared by the live and the replay checks."""
    playwright_api = pytest.importorskip("playwright.sync_api")
    width, height = VIEWPORT
    with playwright_api.sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            tempfile.mkdtemp(dir=tmp_path_factory.mktemp("chromium")),
            executable_path=CHROMIUM,
            args=ARGS + WEBGL_ARGS,
            headless=True,
            viewport={"width": width, "height": height},
        )
        context.size = f"{width}x{height}"  # type: ignore[attr-defined]
        yield context
        context.close()


@pytest.fixture(scope="module")
def recorded_runs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two run directories of 10.5 s on the same operator (fixed gains, fuzzy gains), and a
    third, ``z-tilted``, that loses the ball at 0.3 s: 0.1 kg the model lacks turns the palm."""
    out = tmp_path_factory.mktemp("runs")
    for controller in ("pd-ff", "fuzzy-pd-ff"):
        args = ["simulate", "--controller", controller, "--set", "time.duration_s=10.5"]
        assert main([*args, "--out", str(out / controller)]) == 0
    heavy = ["--set", "follower.plant.payload_kg=0.1", "--set", "time.duration_s=1",
             "--set", 'ball.loss_criterion="palm-tilt"']  # fmt: skip
    assert main(["simulate", *heavy, "--out", str(out / "z-tilted")]) == 0
    return out


def test_live_page_draws_the_meshes_and_fits(browser: Any) -> None:
    app = TeleopApp(
        open_backend(ROOT / "configs" / "paper.toml", None), AppConfig(port=0), SafetyConfig()
    )
    app.start()
    try:
        page = browser.new_page()
        page.goto(app.url)
        page.wait_for_selector("#role.on", timeout=30_000)
        page.wait_for_function(MESHES_LOADED_JS, timeout=15_000)
        assert page.evaluate("liveView.meshesFailed") == 0
        assert page.evaluate(OFF_SCREEN_JS) == []
        assert _fits_a_monitor(page) == []
        page.click("#btn-start")
        box = page.locator("#pad").bounding_box()
        assert box is not None
        # A click away from the centre leaves the device where it is: drags are relative.
        cx, cy = box["x"] + box["width"] * 0.75, box["y"] + box["height"] * 0.3
        page.mouse.move(cx, cy)
        page.mouse.down()
        assert page.evaluate("liveDevice()") == [0, 0, 0]
        # then 30 % of the pad to the right over ~1 s, in ten moves (each waits for the page's
        # frame: up to 1.8 s on the loaded machine, where forty took 35 s)
        for k in range(1, 11):
            page.mouse.move(cx + 0.15 * box["width"] * k / 10, cy)
            time.sleep(0.1)
        page.mouse.up()
        device = page.evaluate("liveDevice()")
        page.wait_for_function(  # the plots draw the drag's traces (at 10 Hz)
            "['err', 'force', 'kp'].every((p) => livePlots.hasTrace(p))", timeout=15_000
        )
        page.click("#btn-pause")
        page.wait_for_function("liveState() && !liveState().running", timeout=5_000)
        page.check("#show-frames")  # the hands' frames and the force's arrow, on demand
        page.check("#show-force")
        overlays = page.evaluate("[liveView.handFrames.left.visible, liveView.arrow.visible]")
        assert page.evaluate(OFF_SCREEN_JS) == []  # the readouts' longest texts fit too
        page.evaluate(FRAMES_JS)  # the paused state is drawn
        shot = ARTIFACTS / f"live-{browser.size}.png"
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(shot))
        chest = page.evaluate("liveView.screenBox('chest')")
        traces = {p: page.evaluate(f"livePlots.hasTrace('{p}')") for p in ("err", "force", "kp")}
        hands = page.evaluate("[liveView.handPosition('left'), liveView.handPosition('right')]")
        state = page.evaluate("liveState()")
        page.close()
    finally:
        app.stop()
    print(f"{browser.size}: device {device}, chest box {chest}, screenshot {shot}")
    assert device[1] > 0.005 and device[0] == 0  # the drag moved device +y only
    assert _bright_share(shot, chest) > 0.3  # the chest's meshes are drawn where they project
    assert traces == {"err": True, "force": True, "kp": True}
    assert overlays == [True, True]
    gaps = [
        np.linalg.norm(np.subtract(h, state[f"hand_{s}"]))
        for s, h in zip(("left", "right"), hands, strict=True)
    ]
    print(f"{browser.size}: meshes' hands off our FK by {max(gaps) * 1e3:.4f} mm at most")
    assert max(gaps) < HAND_TOL_M


def test_view_scrubs_to_a_tick_and_shows_its_joints(browser: Any, recorded_runs: Path) -> None:
    server = subprocess.Popen(
        [sys.executable, "-m", "bimanual.cli", "view", str(recorded_runs), "--port", "0"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert server.stdout is not None
        line = server.stdout.readline()
        found = re.search(r"open (http://\S+)", line)
        assert found, line
        page = browser.new_page()
        page.goto(found.group(1))
        page.wait_for_function("window.replayReady === true", timeout=15_000)
        page.wait_for_function(
            "document.querySelectorAll('.viewport canvas').length === 2", timeout=5_000
        )
        assert page.evaluate(OFF_SCREEN_JS) == []
        assert _fits_a_monitor(page) == []
        page.fill("#seek-t", str(SEEK_S))
        page.press("#seek-t", "Enter")
        page.wait_for_function(f"document.getElementById('ja-t').textContent === '{SEEK_S:.3f}'")
        shown = page.evaluate(
            """() => Object.fromEntries([...document.querySelectorAll('#joints td[id]')]
                   .map((td) => [td.id, td.textContent]))"""
        )
        views = page.evaluate("document.querySelectorAll('.viewport:not([hidden])').length")
        hands = page.evaluate("replayHands()")  # each shown run's meshes' hands [m]
        # Play at 2x for a moment: the clock runs; both views keep one camera.
        page.select_option("#speed", str(PLAY_SPEED))
        page.fill("#seek-t", "1")
        page.press("#seek-t", "Enter")
        # The seek lands before the clock starts (on a loaded machine the click could come first
        # and the run played from 0: "played to 0.0 s" once in a suite beside other sessions).
        page.wait_for_function("document.getElementById('ja-t').textContent === '1.000'")
        page.evaluate(PROBE_JS)
        page.click("#btn-play")
        # 0.5 s of the run played, in at least three frames, however slow the frames come;
        # then Pause, clicked in the frame that sees it (Playwright's own click waits for
        # frames, and at 0.3 s a frame the runs could end before it lands).
        page.wait_for_function(PAUSE_WHEN_JS, timeout=30_000)
        played = page.evaluate("replayTime()")
        frames = page.evaluate("probe.length")
        page.wait_for_function(f"probe.length >= {frames + 3}")  # three frames paused
        paused = page.evaluate("replayTime()")
        samples = page.evaluate("probe")
        canvas = page.locator(".viewport canvas").first.bounding_box()
        assert canvas is not None
        page.mouse.move(canvas["x"] + canvas["width"] / 2, canvas["y"] + canvas["height"] / 2)
        page.mouse.down()
        page.mouse.move(
            canvas["x"] + canvas["width"] / 2 + 80, canvas["y"] + canvas["height"] / 2, steps=5
        )
        page.mouse.up()
        cameras = page.evaluate("window.replayCameras()")
        # The third run lost its ball: past its end the page says how.
        page.select_option("#run-a", "2")
        page.fill("#seek-t", "0.9")
        page.press("#seek-t", "Enter")
        banner = page.inner_text("#banner")
        shot = ARTIFACTS / f"view-{browser.size}.png"
        ARTIFACTS.mkdir(exist_ok=True)
        page.screenshot(path=str(shot))
        page.close()
    finally:
        server.terminate()
        server.wait(timeout=10)
    # Each frame that moved the clock (its first sample of a new time).
    moving = [s for i, s in enumerate(samples) if s[1] > 1 and s[1] != samples[i - 1][1]]
    rate = (moving[-1][1] - moving[0][1]) / ((moving[-1][0] - moving[0][0]) / 1e3)
    print(
        f"{browser.size}: {views} views, played to {played} s in {len(moving)} frames at "
        f"{rate:.6f} s/s, screenshot {shot}"
    )
    runs = sorted(p.name for p in recorded_runs.iterdir())[:2]  # listed in name order
    for column, name in zip("ab", runs, strict=True):
        table = pq.read_table(recorded_runs / name / "timeseries.parquet")
        t = table.column("t").to_numpy()
        k = int(np.flatnonzero(np.isclose(t, SEEK_S, atol=1e-9))[0])
        assert shown[f"j{column}-tick"] == str(k)
        for arm, prefix in (("l", "q_l"), ("f", "q_f")):
            for i in range(7):
                value = np.degrees(table.column(f"{prefix}_{i}")[k].as_py())
                assert float(shown[f"j{column}-{arm}-{i}"]) == pytest.approx(value, abs=6e-5)
        for side, prefix in (("left", "hand_l"), ("right", "hand_f")):
            recorded = [table.column(f"{prefix}_{a}")[k].as_py() for a in "xyz"]
            mesh = hands[runs.index(name)][side]
            gap = float(np.linalg.norm(np.subtract(mesh, recorded)))
            print(
                f"{browser.size} {name} {side}: meshes' hand off the recorded by {gap * 1e3:.4f} mm"
            )
            assert gap < HAND_TOL_M
    # 2 s of the run a second of the page's clock, in every frame; paused, it stays.
    assert 1.5 <= played < RUN_S  # paused by the click, not by the runs' end
    assert len(moving) >= 3 and rate == pytest.approx(PLAY_SPEED, rel=1e-6)
    gaps = [(b[1] - a[1]) / ((b[0] - a[0]) / 1e3) for a, b in itertools.pairwise(moving)]
    assert gaps == pytest.approx([PLAY_SPEED] * len(gaps), rel=1e-6)
    assert paused == played
    assert cameras[0] == pytest.approx(cameras[1], abs=1e-9)
    assert re.search(
        r"Ball dropped at t = 0\.\d+ s: tilt — the follower's palm turned 30\.\d°", banner
    )
