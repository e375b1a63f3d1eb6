"""Real-time figures of ``bimanual teleop``: tick lateness, device-to-command latency, page rate.

One session per configuration: the paced 1 kHz loop runs for ``--seconds``, the reference
network client streams a recorded trace over UDP at 1 kHz, and a headless Chromium page watches
(WebGL on SwiftShader, the CPU renderer of a machine without a GPU). The configurations: the
page drawing the iCub's meshes, the same with stick figures (``--no-meshes``; the tick's
lateness should not depend on which), and the meshes with a 200 us spin. The page's updates
(frames drawn, each from a new state) and state messages per second are sampled every second of
the session. Prints a table and writes ``benchmarks/results/teleop_realtime.json``, with the
machine's 1-minute load average before and after each session (the machine is shared: compare
runs made under about the same load).

Backend: the compiled simulation (``bimanual.sim.live.LiveSimulation``), or with ``--fake`` the
test double (``tests/teleop/fakes.py``, a few microseconds per tick); the table says which.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bimanual.teleop.app import AppConfig, TeleopApp  # noqa: E402
from bimanual.teleop.safety import SafetyConfig  # noqa: E402
from bimanual.teleop.simulation import open_backend  # noqa: E402


def backend(fake: bool = False):  # type: ignore[no-untyped-def]
    if fake:
        from tests.teleop.fakes import FakeBackend

        return FakeBackend(), "test double (tests/teleop/fakes.py)"
    return open_backend(ROOT / "configs" / "paper.toml", None), "bimanual.sim.live"


def _rates(samples: list[float]) -> dict:
    """Median, 5th percentile and minimum of per-second rates [Hz] (None without samples)."""
    if not samples:
        return {"median": None, "p5": None, "min": None, "seconds": 0}
    a = np.asarray(samples, dtype=float)
    return {
        "median": float(np.median(a)),
        "p5": float(np.percentile(a, 5)),
        "min": float(a.min()),
        "seconds": len(a),
    }


def session(seconds: float, spin_us: float, tmp: Path, fake: bool, meshes: bool = True) -> dict:
    be, name = backend(fake)
    # Load the compiled loop (numba's cache, or a compile on a fresh machine) before the
    # session: its first tick would otherwise stall the paced loop for seconds.
    be.step(np.zeros(3), 1)
    be.reset()
    config = AppConfig(device="network", port=0, spin_s=spin_us * 1e-6, meshes=meshes)
    app = TeleopApp(be, config, SafetyConfig())
    t = np.arange(round(seconds * 1000)) * 1e-3
    trace = np.column_stack([t, 0 * t, 0.01 * np.sin(2 * np.pi * t / 1.5), 0 * t])
    path = tmp / "trace.csv"
    np.savetxt(path, trace, delimiter=",", header="t,x,y,z", comments="", fmt="%.9g")
    load_before = os.getloadavg()
    app.start(duration_s=seconds + 3.0)
    app.session.control("start").result(timeout=5)
    page_hz = None
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            tempfile.mkdtemp(dir=tmp), executable_path="/usr/bin/chromium", headless=True,
            args=["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
            viewport={"width": 1280, "height": 800},
        )  # fmt: skip
        page = ctx.new_page()
        page.goto(app.url)
        page.wait_for_function("window.liveView !== undefined", timeout=15_000)
        if meshes:
            page.wait_for_function(
                "liveView.meshesTotal > 0 && liveView.meshesLoaded === liveView.meshesTotal",
                timeout=15_000,
            )
        app.loop.lateness.clear()  # measure the streamed session only, not the start-up
        client = subprocess.Popen(
            [sys.executable, str(ROOT / "scripts" / "falcon_bridge_client.py"), str(path),
             "--port", str(app.port)],
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        draws, states = [], []
        page.wait_for_timeout(2000)  # the page's first full second of the stream
        while client.poll() is None:
            draw_hz, state_hz = page.evaluate("[window.drawHz, window.stateHz]")
            draws.append(draw_hz)
            states.append(state_hz)
            page.wait_for_timeout(1000)
        out, _ = client.communicate()
        if client.returncode != 0:
            raise RuntimeError(f"the network client failed ({client.returncode})")
        page_hz = page.evaluate("stateHz")
        drawn_with = page.evaluate("liveView.usesMeshes('1') ? 'meshes' : 'stick figures'")
        timing = app.loop.stats()
        end = app.session.state()
        ctx.close()
    app.stop()
    rtt = json.loads(out)["rtt_ms"]
    lat = app.session.latency_stats()
    return {
        "backend": name,
        "seconds": seconds,
        "spin_us": spin_us,
        "page_draws": drawn_with,
        "outcome": end.get("outcome"),  # a session whose ball fell measures a paused loop
        "input_lost_episodes": end.get("input_lost_episodes"),
        "page_updates_hz": _rates(draws[:-1]),  # the last second is cut by the stream's end
        "page_state_hz_samples": _rates(states[:-1]),
        "pacing": timing,
        "send_to_command_ms": lat["send_to_command_ms"],
        "receive_to_command_ms": lat["receive_to_command_ms"],
        "client_round_trip_ms": rtt,
        "page_state_hz": page_hz,
        "page_stats": app.session.page_stats,
        "drops": app.session.drops.as_dict(),
        # The machine is shared: its 1-minute load average before and after the session.
        "load_1min": [load_before[0], os.getloadavg()[0]],
    }


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--peer-seconds", type=float, default=20.0)
    parser.add_argument("--fake", action="store_true", help="use the test double as backend")
    args = parser.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        runs.append(session(args.seconds, 0.0, Path(tmp), args.fake, meshes=True))
        runs.append(session(args.seconds, 0.0, Path(tmp), args.fake, meshes=False))
        runs.append(session(args.peer_seconds, 200.0, Path(tmp), args.fake, meshes=True))
    print(f"backend: {runs[0]['backend']}")
    print(
        "| page draws | spin [us] | s | ticks | lateness median / p99 / max [ms] | batched | "
        "send->cmd median / p99 / max [ms] | UDP RTT median / p99 [ms] | "
        "page updates median / p5 / min [Hz] | state msgs median [Hz] | load before / after |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in runs:
        p, s, c = r["pacing"], r["send_to_command_ms"], r["client_round_trip_ms"]
        u, m = r["page_updates_hz"], r["page_state_hz_samples"]
        print(
            f"| {r['page_draws']} | {r['spin_us']:.0f} | {r['seconds']:.0f} | {p['ticks']} | "
            f"{p['lateness_median_ms']:.3f} / {p['lateness_p99_ms']:.3f} / "
            f"{p['lateness_max_ms']:.2f} | {p['batched_periods']} | "
            f"{s['median']:.3f} / {s['p99']:.3f} / {s['max']:.2f} | "
            f"{c['median']:.3f} / {c['p99']:.3f} | "
            f"{u['median']:.0f} / {u['p5']:.0f} / {u['min']:.0f} | {m['median']:.0f} | "
            f"{r['load_1min'][0]:.1f} / {r['load_1min'][1]:.1f} |"
        )
    out = ROOT / "benchmarks" / "results" / "teleop_realtime.json"
    out.write_text(json.dumps(runs, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
