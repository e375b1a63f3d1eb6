"""Real-time figures of ``bimanual teleop``: tick lateness, device-to-command latency, page rate.

In each session the paced 1 kHz loop runs for ``--seconds``, the reference network client
streams a recorded trace over UDP at 1 kHz, and a headless Chromium page watches, drawing the
iCub's meshes (WebGL on SwiftShader, the CPU renderer of a machine without a GPU). Compared, in
one run, interleaved, ``--sessions`` times each: today's design (the loop a thread beside the
server's, sharing its GIL) and the loop in its own process
(:mod:`bimanual.teleop.loop_process`, with its default schedule: ``SCHED_FIFO`` 50 where the
OS allows it). Then once each: the loop process on the normal scheduler (what the priority
buys), and the floor, the loop process with no page at all, on either scheduler (what the
machine gives when nothing else runs). The page's updates (frames drawn, each from a new state)
are sampled every second of the session. Prints a table and the medians, and writes
``benchmarks/results/teleop_realtime.json``, with the machine's 1-minute load average before
and after each session (the machine is shared: compare runs made under about the same load).

Backend: the compiled simulation (``bimanual.sim.live.LiveSimulation``), with ``--backend
mujoco`` the compiled MuJoCo loop (``bimanual.backends.mujoco.live.LiveEngine``, what ``teleop
--backend mujoco`` runs; written to ``teleop_realtime_mujoco.json``), or with ``--fake`` the
test double (``tests/teleop/fakes.py``, a few microseconds per tick); the table says which.
``--process-only`` measures the loop process alone (its default schedule, with the page, then
the floor without it), not the thread design; ``--floor-only`` the floor alone, ``--sessions``
times. A session's ``simulated_s`` says how long its plant ran (the loop idles after a lost
ball).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bimanual.teleop.app import AppConfig, TeleopApp  # noqa: E402
from bimanual.teleop.channel import ChannelSettings  # noqa: E402
from bimanual.teleop.loop_process import LoopProcess, RealtimeOptions  # noqa: E402
from bimanual.teleop.safety import SafetyConfig  # noqa: E402
from bimanual.teleop.simulation import open_backend  # noqa: E402


def backend(fake: bool = False, plant: str = "analytic"):  # type: ignore[no-untyped-def]
    if fake:
        from tests.teleop.fakes import FakeBackend

        return FakeBackend(), "test double (tests/teleop/fakes.py)"
    name = "bimanual.sim.live" if plant == "analytic" else "bimanual.backends.mujoco.live"
    return open_backend(ROOT / "configs" / "paper.toml", None, plant), name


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


def session(
    seconds: float,
    tmp: Path,
    fake: bool,
    loop: str,
    priority: int | None = None,
    page: str | None = "meshes",
    spin_us: float = 0.0,
    plant: str = "analytic",
    channel: ChannelSettings | None = None,
) -> dict:
    """One live session: the loop (``loop``, ``priority``), the network client streaming, and a
    headless page drawing ``page`` (``meshes``, ``stick figures``, or None: no page), on the
    ``plant`` (``analytic`` or ``mujoco``); with ``channel``, the device's positions and the
    rendered force over that channel model."""
    be, name = backend(fake, plant)
    # Load the compiled loop (numba's cache, or a compile on a fresh machine) before the
    # session: its first tick would otherwise stall the paced loop for seconds.
    be.step(np.zeros(3), 1)
    be.reset()
    config = AppConfig(
        device="network", port=0, spin_s=spin_us * 1e-6, meshes=page == "meshes", loop=loop,
        realtime=RealtimeOptions(priority=priority), channel=channel,
    )  # fmt: skip
    app = TeleopApp(be, config, SafetyConfig())
    t = np.arange(round(seconds * 1000)) * 1e-3
    trace = np.column_stack([t, 0 * t, 0.01 * np.sin(2 * np.pi * t / 1.5), 0 * t])
    path = tmp / "trace.csv"
    np.savetxt(path, trace, delimiter=",", header="t,x,y,z", comments="", fmt="%.9g")
    load_before = os.getloadavg()
    app.start(duration_s=seconds + 30.0)
    schedule = app.loop.schedule if isinstance(app.loop, LoopProcess) else "thread, shares the GIL"
    app.session.control("start").result(timeout=5)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx = page_view = None
        if page is not None:
            ctx = pw.chromium.launch_persistent_context(
                tempfile.mkdtemp(dir=tmp), executable_path="/usr/bin/chromium", headless=True,
                args=["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                      "--no-first-run", "--disable-background-networking",
                      "--disable-component-update", "--disable-sync",
                      "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
                viewport={"width": 1280, "height": 800},
            )  # fmt: skip
            page_view = ctx.new_page()
            page_view.goto(app.url)
            page_view.wait_for_function("window.liveView !== undefined", timeout=15_000)
            if page == "meshes":
                page_view.wait_for_function(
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
        time.sleep(2.0)  # the page's first full second of the stream
        while client.poll() is None:
            if page_view is not None:
                draw_hz, state_hz = page_view.evaluate("[window.drawHz, window.stateHz]")
                draws.append(draw_hz)
                states.append(state_hz)
            time.sleep(1.0)
        out, _ = client.communicate()
        if client.returncode != 0:
            raise RuntimeError(f"the network client failed ({client.returncode})")
        timing = app.loop.stats()
        end = app.session.state()
        if ctx is not None:
            ctx.close()
    app.stop()
    rtt = json.loads(out)["rtt_ms"]
    lat = app.session.latency_stats()
    return {
        "backend": name,
        "loop": loop,
        "schedule": schedule,
        "seconds": seconds,
        "spin_us": spin_us,
        "page_draws": page or "no page",
        "channel": None if channel is None else vars(channel),
        "outcome": end.get("outcome"),  # a session whose ball fell measures a paused loop
        "simulated_s": end.get("t"),  # how long the plant ran: the rest of a lost ball's is paused
        "outcome_t_s": (end.get("end") or {}).get("t"),  # when it fell [s of simulated time]
        "input_lost_episodes": end.get("input_lost_episodes"),
        "page_updates_hz": _rates(draws[:-1]),  # the last second is cut by the stream's end
        "page_state_hz_samples": _rates(states[:-1]),
        "pacing": timing,
        "send_to_command_ms": lat["send_to_command_ms"],
        "receive_to_command_ms": lat["receive_to_command_ms"],
        "client_round_trip_ms": rtt,
        "drops": app.session.drops.as_dict(),
        # The machine is shared: its 1-minute load average before and after the session.
        "load_1min": [load_before[0], os.getloadavg()[0]],
    }


#: The channel case (issue 33): 50 ms each way, 10 ms of jitter, 1 % of the packets lost.
CHANNEL = ChannelSettings(delay_s=0.05, jitter_s=0.01, loss_probability=0.01, seed=0)
#: The sessions of one repetition: (label, loop, priority, page, channel). These are measured
#: ``--sessions`` times, interleaved, for the medians the issue asks; the others once.
DESIGNS = [
    ("today: loop thread beside the server", "thread", None, "meshes", None),
    ("loop process (default schedule)", "process", None, "meshes", None),
    ("loop process, channel 50 ms + 10 ms jitter, 1% loss", "process", None, "meshes", CHANNEL),
]
ONCE = [
    ("loop process, normal scheduler", "process", 0, "meshes", None),
    ("floor: loop process, no page", "process", None, None, None),
    ("floor: loop process, normal scheduler, no page", "process", 0, None, None),
]


def _row(label: str, r: dict) -> str:
    p, s, c = r["pacing"], r["send_to_command_ms"], r["client_round_trip_ms"]
    u = r["page_updates_hz"]
    page = f"{u['median']:.0f}" if u["median"] is not None else "-"
    return (
        f"| {label} | {r['schedule']} | {r['page_draws']} | {p['ticks']} | "
        f"{p['lateness_median_ms']:.3f} / {p['lateness_p99_ms']:.3f} / "
        f"{p['lateness_max_ms']:.2f} | {p['batched_periods']} | "
        f"{s['median']:.3f} / {s['p99']:.3f} / {s['max']:.2f} | "
        f"{c['median']:.3f} / {c['p99']:.3f} | {page} | "
        f"{r['load_1min'][0]:.1f} / {r['load_1min'][1]:.1f} |"
    )


def _medians(runs: list[dict]) -> dict:
    """The sessions' medians, and the lateness p99's over the sessions that kept the ball
    (whose plant ran to the end: after a lost ball the loop idles, which is no measure of
    it; None if none kept it)."""
    kept = [r["pacing"]["lateness_p99_ms"] for r in runs if r["outcome"] is None]
    return {
        "sessions": len(runs),
        "lateness_p99_ms": statistics.median(r["pacing"]["lateness_p99_ms"] for r in runs),
        "command_latency_p99_ms": statistics.median(r["send_to_command_ms"]["p99"] for r in runs),
        "ball_kept": len(kept),
        "lateness_p99_ms_kept": statistics.median(kept) if kept else None,
        "simulated_s": [r["simulated_s"] for r in runs],
    }


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--sessions", type=int, default=3, help="of each compared design")
    parser.add_argument("--fake", action="store_true", help="use the test double as backend")
    parser.add_argument("--backend", choices=("analytic", "mujoco"), default="analytic")
    parser.add_argument("--process-only", action="store_true", help="no thread design")
    parser.add_argument("--floor-only", action="store_true", help="the loop process, no page")
    parser.add_argument(
        "--only", default=None, help="run only the designs whose label contains this text"
    )
    args = parser.parse_args()
    rows: list[tuple[str, dict]] = []
    designs = DESIGNS[1:] if args.process_only else DESIGNS
    once = ONCE[1:2] if args.process_only else ONCE
    if args.floor_only:
        designs, once = ONCE[1:2], []
    if args.only is not None:
        designs, once = [d for d in designs if args.only in d[0]], []
    plan = [design for _ in range(args.sessions) for design in designs] + once
    with tempfile.TemporaryDirectory() as tmp:
        for label, loop, priority, page, channel in plan:
            r = session(
                args.seconds, Path(tmp), args.fake, loop, priority, page, 0.0, args.backend, channel
            )
            rows.append((label, r))
    print(f"backend: {rows[0][1]['backend']}, {args.seconds:.0f} s sessions")
    print(
        "| design | schedule | page | ticks | lateness median / p99 / max [ms] | batched | "
        "send->cmd median / p99 / max [ms] | UDP RTT median / p99 [ms] | page updates [Hz] | "
        "load before / after |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, r in rows:
        print(_row(label, r))
    medians = {label: _medians([r for lab, r in rows if lab == label]) for label, *_ in designs}
    print("\nmedian of the sessions (targets: lateness p99 <= 1 ms, command latency p99 <= 2 ms)")
    for label, m in medians.items():
        print(
            f"- {label}: lateness p99 {m['lateness_p99_ms']:.3f} ms, "
            f"command latency p99 {m['command_latency_p99_ms']:.3f} ms ({m['sessions']} sessions)"
        )
        kept = m["lateness_p99_ms_kept"]
        print(
            f"  ball kept in {m['ball_kept']} of {m['sessions']} (simulated s: "
            f"{', '.join(f'{t:.1f}' for t in m['simulated_s'])}); lateness p99 of those kept: "
            + ("-" if kept is None else f"{kept:.3f} ms")
        )
    suffix = "" if args.backend == "analytic" else f"_{args.backend}"
    suffix += "" if args.only is None else "_only"
    out = ROOT / "benchmarks" / "results" / f"teleop_realtime{suffix}.json"
    result = {"medians": medians, "sessions": [{"design": lab, **r} for lab, r in rows]}
    out.write_text(json.dumps(result, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
