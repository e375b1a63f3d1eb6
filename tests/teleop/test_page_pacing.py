"""The page's frame cap (``web/static/pacing.js``) in headless Chromium, on simulated clocks.

The cap counts time, not animation frames: where the browser calls back at 42 Hz (a software
renderer's slow frames), a 40 Hz cap draws about 40 frames per second, not 2/3 of 42 as a cap
that assumed 60 animation frames per second did.
"""

from __future__ import annotations

import base64
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from .test_browser_e2e import ARGS, CHROMIUM, ROOT

pytestmark = pytest.mark.skipif(
    not Path(CHROMIUM).exists() and not os.environ.get("CI"),
    reason="Debian's chromium is not installed (apt-get install chromium; .ci/run does)",
)

PACING = ROOT / "src" / "bimanual" / "web" / "static" / "pacing.js"

#: Frames drawn in 10 s of animation frames at ``period`` ms (jittered by ``jitter`` ms),
#: with the state changing every frame, under a cap of ``maxHz``.
DRAWN_JS = """async ([url, maxHz, period, jitter]) => {
  const { FrameCap } = await import(url);
  const cap = new FrameCap(maxHz);
  let now = 1000, drawn = 0, k = 0;
  while (now < 11000) {
    cap.tick(now);
    if (cap.take()) drawn++;
    now += period + (k++ % 2 ? jitter : -jitter);
  }
  return drawn / 10;
}"""


@pytest.fixture(scope="module")
def page() -> Iterator[Any]:
    playwright_api = pytest.importorskip("playwright.sync_api")
    with playwright_api.sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            tempfile.mkdtemp(), executable_path=CHROMIUM, args=ARGS, headless=True
        )
        yield context.new_page()
        context.close()


def _drawn_hz(page: Any, max_hz: float, period_ms: float, jitter_ms: float = 0.0) -> float:
    url = "data:text/javascript;base64," + base64.b64encode(PACING.read_bytes()).decode()
    return float(page.evaluate(DRAWN_JS, [url, max_hz, period_ms, jitter_ms]))


@pytest.mark.parametrize(
    ("callback_hz", "jitter_ms", "expected_hz"),
    [(60, 0.0, 40), (60, 2.0, 40), (42, 0.0, 40), (45, 3.0, 40), (30, 0.0, 30), (120, 0.5, 40)],
)
def test_the_cap_draws_its_rate_whatever_the_callbacks_rate(
    page: Any, callback_hz: float, jitter_ms: float, expected_hz: float
) -> None:
    drawn = _drawn_hz(page, 40, 1000 / callback_hz, jitter_ms)
    assert abs(drawn - expected_hz) <= 0.5, drawn


def test_without_a_cap_every_frame_is_drawn(page: Any) -> None:
    assert _drawn_hz(page, float("inf"), 1000 / 60) == pytest.approx(60, abs=0.2)
