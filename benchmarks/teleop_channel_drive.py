"""The live channel's leader command, driven through the session without pacing (issue 33).

A :class:`~bimanual.teleop.session.TeleopSession` on ``configs/paper.toml`` is ticked by hand
with the benchmark's device trace (1 cm sine, 1.5 s period, one command a period), the loop
catching up now and then (90 % single periods, 7 % two, 3 % 3 to 19, seeded), with and
without the channel of the live benchmark (50 ms + 10 ms jitter, 1 % loss). Prints per case
whether the ball was kept, the simulated time, and the largest and 99.9th percentile step of
the leader's commanded target in one tick [mm] (``x_cmd``): what the follower must absorb.

    python benchmarks/teleop_channel_drive.py --seconds 10
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bimanual.teleop.channel import ChannelSettings, LiveChannel  # noqa: E402
from bimanual.teleop.messages import DeviceCommand  # noqa: E402
from bimanual.teleop.safety import SafetyConfig  # noqa: E402
from bimanual.teleop.session import TeleopSession  # noqa: E402
from bimanual.teleop.simulation import open_backend  # noqa: E402
from bimanual.tick.step import signal_slices  # noqa: E402

CHANNEL = ChannelSettings(delay_s=0.05, jitter_s=0.01, loss_probability=0.01, seed=0)


def periods(rng: np.random.Generator) -> int:
    """Periods due at one call of the loop: mostly one, now and then a catch-up."""
    x = rng.random()
    return 1 if x < 0.9 else (2 if x < 0.97 else int(rng.integers(3, 20)))


def drive(channel: ChannelSettings | None, seconds: float, seed: int) -> dict:
    """One session ticked by hand; the ball's outcome and the leader target's steps."""
    be = open_backend(ROOT / "configs" / "paper.toml", None, "analytic")
    be.recording = True
    link = None if channel is None else LiveChannel(channel, be.dt)
    session = TeleopSession(be, SafetyConfig(), publish_every=1, channel=link)
    session.control("start")
    rng = np.random.default_rng(seed)
    tick = 0
    while tick < seconds / be.dt and be.running:
        n = periods(rng)
        tick += n
        y = 0.01 * np.sin(2 * np.pi * (tick - 1) * be.dt / 1.5)
        session.submit(DeviceCommand(tick, (0.0, y, 0.0), time.monotonic_ns()))
        session.tick(n)
    x_cmd = be.results().data[:, signal_slices()["x_cmd"]]
    steps = np.linalg.norm(np.diff(x_cmd, axis=0), axis=1) * 1e3
    return {
        "outcome": be.snapshot().get("outcome") or "kept",
        "simulated_s": be.t,
        "step_max_mm": float(steps.max()),
        "step_p999_mm": float(np.percentile(steps, 99.9)),
    }


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    for label, channel in (("no channel", None), ("channel 50 ms + 10 ms, 1 %", CHANNEL)):
        r = drive(channel, args.seconds, args.seed)
        print(
            f"{label}: {r['outcome']} ({r['simulated_s']:.3f} s simulated), leader target "
            f"step max {r['step_max_mm']:.3f} mm, p99.9 {r['step_p999_mm']:.3f} mm"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
