"""The live session and the replay in a real headless Chromium: what a researcher meets first.

One browser for the module (its window resized per check), over the fake backend (no
compilation). Live: a Reset during a recording saves it first, every tick and both
controllers of a switch; Record while paused says so and saves no empty run; the readout
shows paused as a state; the keyboard's shortcuts and their help; the gains' plots in the
controller's own units, changed with it. Layout at 1920 x 1080 (the side panel full, the
camera on the hands), 1280 x 800 (everything on screen) and 1024 x 700 (the side panel
scrolls to its last row). Replay: each plot's legend names the runs (or the joints), the
gains are in the first run's controller's units, each view says its run's colour, and a
magnification of the follower's deviation makes runs micrometres apart differ on screen by
that factor.
"""

from __future__ import annotations

import json
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from bimanual.teleop.app import AppConfig, TeleopApp
from bimanual.teleop.page import open_scene
from bimanual.teleop.recording import PAGE_COLUMNS, read_runs
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.viewer import ViewerServer

from .fakes import FakeBackend
from .test_browser_e2e import ARGS, CHROMIUM
from .test_page_e2e import FRAMES_JS, OFF_SCREEN_JS, WEBGL_ARGS

pytestmark = pytest.mark.skipif(
    not Path(CHROMIUM).exists(), reason="Debian's chromium is not installed (.ci/run does)"
)

#: The paper's "facing" pose [rad] (the fake backend's, fixed).
FACING = [-0.698, 0.262, 0.349, 1.222, 0.0, 0.0, 0.0]
#: The second replayed run's follower joints differ from the first's by this [rad].
DEVIATION_RAD = 3e-5
MAGNIFY = 1000


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """One chromium for the module; each check sets its page's window size."""
    playwright_api = pytest.importorskip("playwright.sync_api")
    with playwright_api.sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            tempfile.mkdtemp(dir=tmp_path_factory.mktemp("chromium")),
            executable_path=CHROMIUM,
            args=ARGS + WEBGL_ARGS,
            headless=True,
            viewport={"width": 1280, "height": 800},
        )
        yield context
        context.close()


@pytest.fixture
def live(browser: Any, tmp_path: Path) -> Iterator[tuple[TeleopApp, Any]]:
    """A started app over the fake backend (its loop a thread: the test reads its session)
    and a page on it with control."""
    config = AppConfig(port=0, out_dir=tmp_path / "runs", loop="thread")
    backend = FakeBackend()
    backend.controllers = (*backend.controllers, "computed-torque")  # type: ignore[assignment]
    app = TeleopApp(backend, config, SafetyConfig(timeout_s=0.3))
    app.start()
    page = browser.new_page()
    try:
        page.goto(app.url)
        page.wait_for_selector("#role.on", timeout=30_000)
        page.wait_for_function("window.liveState && liveState()", timeout=10_000)
        yield app, page
    finally:
        page.close()
        app.stop()


def _state(page: Any, key: str) -> Any:
    return page.evaluate(f"liveState().{key}")


def _wait_ticks(page: Any, ticks: int) -> None:
    page.wait_for_function(f"liveState().recorded_ticks >= {ticks}", timeout=15_000)


def test_a_reset_during_a_recording_saves_all_of_it_and_recentres_the_pad(live: Any) -> None:
    app, page = live
    page.click("#btn-start")
    page.click("#btn-record")
    page.wait_for_function("liveState().recording && liveState().running", timeout=5_000)
    for _ in range(5):  # the device off the centre (+y)
        page.keyboard.press("ArrowRight")
    _wait_ticks(page, 300)
    page.select_option("#controller", "fuzzy-pd-ff")
    page.wait_for_function("liveState().controller === 'fuzzy-pd-ff'", timeout=5_000)
    switched_at = _state(page, "recorded_ticks")
    _wait_ticks(page, switched_at + 300)
    before = _state(page, "recorded_ticks")
    moved = page.evaluate("liveDevice()")
    page.keyboard.press("r")  # the shortcut of Reset
    page.wait_for_function("liveState().resets === 2 && !liveState().recording", timeout=5_000)
    page.wait_for_function(
        "document.getElementById('notice').textContent.includes('saved first')", timeout=5_000
    )
    notice = page.inner_text("#notice")
    device = page.evaluate("liveDevice()")
    run_dir = Path(app.session.saved[-1])
    summary = json.loads((run_dir / "summary.json").read_text())
    meta = json.loads((run_dir / "teleop.json").read_text())
    rows = len((run_dir / "operator.csv").read_text().splitlines()) - 1
    print(f"{before} ticks on the page at the reset, {rows} saved; {summary['controllers']}")
    assert moved[1] > 0 and device == [0, 0, 0]  # the reset re-centred the pad
    assert str(run_dir) in notice
    assert rows == meta["ticks_recorded"] >= before  # nothing recorded before it is lost
    names = [c["name"] for c in summary["controllers"]]
    assert names == ["pd-ff", "fuzzy-pd-ff"] and meta["controllers"] == summary["controllers"]
    first, second = summary["controllers"]
    assert first["from_s"] == 0 and first["to_s"] == second["from_s"] > 0.2
    assert second["to_s"] == pytest.approx(rows * 1e-3, abs=1e-9)


def test_record_while_paused_says_so_and_saves_no_empty_run(live: Any) -> None:
    app, page = live
    page.click("#btn-pause")
    page.click("#btn-record")
    page.wait_for_function("liveState().recording", timeout=5_000)
    page.wait_for_function(
        "document.getElementById('notice').textContent.startsWith('Record: the session was reset')",
        timeout=5_000,
    )
    page.wait_for_function(  # the readout's next update
        "document.getElementById('r-rec').textContent.startsWith('recording')", timeout=5_000
    )
    readout = {k: page.inner_text(f"#r-{k}") for k in ("session", "outcome", "rec")}
    badge = page.inner_text("#run-state")
    recording_notice = page.inner_text("#notice")
    page.click("#btn-record")  # Stop recording: no tick ran
    page.wait_for_function("!liveState().recording", timeout=5_000)
    page.wait_for_function(
        "document.getElementById('notice').textContent.includes('no tick')", timeout=5_000
    )
    out = app.config.out_dir
    assert "paused" in recording_notice
    assert (
        readout["session"].startswith("paused · recording") and "running" not in readout["session"]
    )
    assert readout["outcome"] != "running" and badge.startswith("paused")
    assert readout["rec"].startswith("recording… 0 ticks")
    assert app.session.saved == [] and not (out.exists() and any(out.iterdir()))


#: The titles of the gains' plots, Kp's and Kd's.
GAIN_TITLES_JS = (
    "() => ['kp', 'kd'].map((id) =>"
    " document.querySelector(`.plot[data-plot=${id}] .plot-title`).textContent)"
)


def test_the_shortcuts_and_their_help(live: Any) -> None:
    app, page = live
    page.keyboard.press("?")
    help_shown = page.is_visible("#help")
    keys = page.inner_text("#help")
    page.keyboard.press("Escape")
    help_hidden = page.is_hidden("#help")
    page.keyboard.press(" ")
    page.wait_for_function("liveState().running", timeout=5_000)
    page.keyboard.press(" ")
    page.wait_for_function("!liveState().running", timeout=5_000)
    page.focus("#controller")  # choosing in a list: "r" is not a reset
    page.keyboard.press("r")
    time.sleep(0.5)
    resets = _state(page, "resets")
    before = page.evaluate(GAIN_TITLES_JS)
    page.select_option("#controller", "computed-torque")
    page.wait_for_function("liveState().controller === 'computed-torque'", timeout=5_000)
    page.wait_for_function(f"({GAIN_TITLES_JS})()[0] !== {json.dumps(before[0])}", timeout=5_000)
    after = page.evaluate(GAIN_TITLES_JS)
    print(f"gain plots' titles: {before} -> {after}")
    assert help_shown and help_hidden
    assert all(k in keys for k in ("space", "start / pause", "reset", "?"))
    assert resets == 0 and app.session.resets == 0
    # each controller's gains in its own unit (ControllerSpec.gain_units)
    assert before == ["follower Kp [N·m/rad]", "follower Kd [N·m·s/rad]"]
    assert after == ["follower Kp [1/s²]", "follower Kd [1/s]"]


#: The side panel's visible content's height over the panel's, the readout's last row's box,
#: the panel's box and scroll, the share of the view's width between the meshes' hands.
LAYOUT_JS = """() => {
  const aside = document.querySelector('aside'), a = aside.getBoundingClientRect();
  const shown = [...aside.children].filter((el) => el.offsetParent);
  const bottom = Math.max(...shown.map((el) => el.getBoundingClientRect().bottom));
  const view = liveView.canvas.getBoundingClientRect(), cam = liveView.camera;
  cam.updateMatrixWorld();
  const xs = ['left', 'right'].map((side) => {  // the hand's x on screen: clip = P V p
    const p = liveView.handPosition(side), v = cam.matrixWorldInverse.elements;
    const e = [0, 1, 2, 3].map((r) => v[r] * p[0] + v[4 + r] * p[1] + v[8 + r] * p[2] + v[12 + r]);
    const m = cam.projectionMatrix.elements;
    const clip = [0, 3].map((r) => m[r] * e[0] + m[4 + r] * e[1] + m[8 + r] * e[2]
      + m[12 + r] * e[3]);
    return view.left + ((clip[0] / clip[1] + 1) / 2) * view.width;
  });
  const box = [Math.min(...xs), 0, Math.max(...xs)];
  const last = document.getElementById('r-rec').getBoundingClientRect();
  return { fill: (bottom - a.top + aside.scrollTop) / a.height, aside: [a.top, a.bottom],
           scroll: [aside.scrollHeight, aside.clientHeight], last: [last.top, last.bottom],
           hands: (box[2] - box[0]) / view.width, view: view.width / innerWidth };
}"""
MESHES_JS = (
    "liveView.meshesTotal > 0 && liveView.meshesLoaded + liveView.meshesFailed"
    " === liveView.meshesTotal"
)


def test_the_layout_at_a_monitor_a_laptop_and_a_small_window(live: Any) -> None:
    _, page = live
    page.wait_for_function(MESHES_JS, timeout=30_000)
    found = {}
    for width, height in ((1920, 1080), (1280, 800), (1024, 700)):
        page.set_viewport_size({"width": width, "height": height})
        page.evaluate(FRAMES_JS)  # the resize observers' frame
        found[width] = {**page.evaluate(LAYOUT_JS), "off": page.evaluate(OFF_SCREEN_JS)}
        if width == 1024:  # scroll the side panel to its end: the readout's last row shows
            # scrolled and measured in one call: a state message between the two can grow
            # the panel (11 px once) and leave the measure a frame behind the scroll
            page.evaluate(FRAMES_JS)
            to_end = "document.querySelector('aside').scrollTop = 1e6"
            found["scrolled"] = page.evaluate(f"() => {{ {to_end}; return ({LAYOUT_JS})(); }}")
    print(json.dumps(found, indent=1))
    wide, laptop, small, scrolled = found[1920], found[1280], found[1024], found["scrolled"]
    assert wide["off"] == [] and laptop["off"] == []  # every control on screen, no scroll
    assert wide["fill"] > 0.85  # the side panel is not half empty
    assert wide["hands"] > 0.12 and laptop["hands"] > 0.12  # the camera is on the hands
    assert wide["view"] > 0.7
    assert small["scroll"][0] > small["scroll"][1]  # too short: the panel scrolls ...
    top, bottom = scrolled["aside"]
    assert top <= scrolled["last"][0] and scrolled["last"][1] <= min(bottom, 700) + 0.5  # ... to it


def _run_dir(path: Path, deviation_rad: float, controller: str = "pd-ff") -> Path:
    """A 1 s run directory (1 kHz) of the facing pose; its follower's joints off by
    ``deviation_rad``: what the replay reads, without a simulation."""
    n = 1001
    columns: dict[str, np.ndarray] = {name: np.zeros(n) for name in PAGE_COLUMNS}
    columns["t"] = np.arange(n) * 1e-3
    for i, q in enumerate(FACING):
        columns[f"q_l_{i}"][:] = q
        columns[f"q_f_{i}"][:] = q + deviation_rad
        columns[f"kp_{i}"][:] = 10.0
        columns[f"kd_{i}"][:] = 1.0
    for arm, y in (("hand_l", -0.06), ("hand_f", 0.06 + deviation_rad)):
        columns[f"{arm}_x"][:], columns[f"{arm}_y"][:], columns[f"{arm}_z"][:] = -0.309, y, 0.12
    path.mkdir(parents=True)
    pq.write_table(pa.table(columns), path / "timeseries.parquet")
    summary = {
        "outcome": "completed",
        "controller": controller,
        "events": [],
        "scenario": {"ball": {"radius_m": 0.035}},
    }
    (path / "summary.json").write_text(json.dumps(summary))
    return path


def test_the_replay_says_which_colour_is_which_run_and_magnifies_the_error(
    browser: Any, tmp_path: Path
) -> None:
    runs = [
        _run_dir(tmp_path / "a-fixed", 0.0, controller="computed-torque"),
        _run_dir(tmp_path / "b-tuned", DEVIATION_RAD),
    ]
    recordings, _ = read_runs(runs)
    server = ViewerServer(recordings, open_scene(True), port=0)
    server.start()
    page = browser.new_page()
    try:
        page.set_viewport_size({"width": 1280, "height": 800})
        page.goto(server.url)
        page.wait_for_function("window.replayReady === true", timeout=15_000)
        legends = page.evaluate(
            """() => Object.fromEntries([...document.querySelectorAll('.plot')].map((p) =>
                 [p.dataset.plot, [...p.querySelectorAll('.legend span')].map((s) =>
                   [s.textContent, getComputedStyle(s).getPropertyValue('--c').trim()])]))"""
        )
        captions = page.evaluate(
            "[...document.querySelectorAll('.viewport .caption b')].map((b) =>"
            " [b.textContent, getComputedStyle(b).color])"
        )
        titles = page.evaluate(GAIN_TITLES_JS)
        page.fill("#seek-t", "0.5")
        page.press("#seek-t", "Enter")
        plain = page.evaluate("replayHands()")
        page.select_option("#magnify", str(MAGNIFY))
        page.evaluate(FRAMES_JS)
        magnified = page.evaluate("replayHands()")
        caption = page.inner_text(".viewport:nth-child(2) .caption")
    finally:
        page.close()
        server.stop()
    gap = [
        float(np.linalg.norm(np.subtract(h[1]["right"], h[0]["right"]))) for h in (plain, magnified)
    ]
    print(
        f"legends {legends}; captions {captions}; follower gap {gap[0] * 1e6:.3f} um, x{MAGNIFY}: "
        f"{gap[1] * 1e3:.4f} mm"
    )
    assert legends["err"] == [["a-fixed", "#ff9a3c"], ["b-tuned", "#4ea1ff"]]
    assert legends["force"] == legends["err"]
    assert [e[0] for e in legends["kp"]][:2] == ["sh. pitch", "sh. roll"] and len(
        legends["kp"]
    ) == 7
    # the gains drawn are the first run's, in its controller's units
    assert titles == ["follower Kp [1/s²] — a-fixed", "follower Kd [1/s] — a-fixed"]
    assert captions == [["a-fixed", "rgb(255, 154, 60)"], ["b-tuned", "rgb(78, 161, 255)"]]
    assert f"deviation from a-fixed \u00d7{MAGNIFY}" in caption
    assert 1e-7 < gap[0] < 1e-4  # micrometres apart: not visible
    assert gap[1] / gap[0] == pytest.approx(MAGNIFY, rel=0.05)  # magnified by the factor
    # the left view is the reference, drawn as recorded
    assert np.allclose(plain[0]["right"], magnified[0]["right"], atol=1e-12)
