"""A stalling device over the live channel, driven through the session without pacing (issue 33).

The benchmark's device trace (1 cm sine, 1.5 s period, one sample a period) as a sender that
stalls ``stall_ms`` every ``stall_every`` ticks and then sends its backlog at once (the
reference client on a loaded machine), through :class:`~bimanual.teleop.session.TeleopSession`
on ``configs/paper.toml`` with no channel and with the live benchmark's channel and its parts
("live"), and the offline model (``channel_schedule``) on the same rate-limited device trace
("offl."). Prints the outcome, the simulated time, the largest step of what the leader received
in a tick and the follower's largest ``|d|``.

    PYTHONPATH=src python benchmarks/teleop_channel_burst.py [--no-playout]

``--no-playout`` takes each command as it comes (the session before the stream's playout,
:class:`~bimanual.teleop.safety.StreamPlayout` with no backlog played out): with the
"bench, newest" case (the receiver's rule before the jitter buffer) it is the session as it
was before both fixes.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from bimanual.operator.reactive import channel_schedule
from bimanual.teleop.channel import ChannelSettings, LiveChannel
from bimanual.teleop.messages import DeviceCommand
from bimanual.teleop.safety import SafetyConfig
from bimanual.teleop.session import TeleopSession
from bimanual.teleop.simulation import open_backend

_parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
_parser.add_argument("--no-playout", action="store_true", help="take each command as it comes")
NO_PLAYOUT = _parser.parse_args().no_playout
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
be = open_backend(ROOT / "configs" / "paper.toml", None, "analytic")
be.step(np.zeros(3), 1)
be.reset()
N = 10000
t = np.arange(N) * 1e-3
Y = 0.01 * np.sin(2 * np.pi * t / 1.5)


def seen(stall_every, stall_ms):
    """The device sample the session has at each tick: the sender stalls ``stall_ms`` every
    ``stall_every`` ticks, then sends its backlog."""
    idx = np.arange(N)
    if stall_every:
        for s0 in range(stall_every // 2, N, stall_every):
            idx[s0 : s0 + stall_ms] = s0 - 1
    return idx


def summary(rx, dmax):
    """The run's outcome, simulated time, largest step of what the leader received in a tick
    and the follower's largest ``|d|``."""
    jumps = np.abs(np.diff(np.asarray(rx)))
    jumps = jumps[np.isfinite(jumps)]
    return (
        f"outcome={be.outcome} t={be.t:.2f} max_rx_jump={jumps.max() * 1e3:.3f}mm "
        f"max|d|={dmax * 1e3:.3f}mm"
    )


def live(settings, idx):
    be.reset()
    ch = None if settings is None else LiveChannel(settings, be.dt)
    s = TeleopSession(be, SafetyConfig(), channel=ch)
    if NO_PLAYOUT:
        s.playout.max_backlog = 0.0  # every command taken as it comes
    s.control("start")
    rx = []
    dmax = 0.0
    orig = s._over_channel

    def spy(b, p, nt):
        r = orig(b, p, nt)
        rx.append(np.nan if r is None else r[1])
        return r

    s._over_channel = spy
    for tick in range(N):
        s.submit(
            DeviceCommand(int(idx[tick]) + 1, (0.0, float(Y[idx[tick]]), 0.0), time.monotonic_ns())
        )
        s.tick(1)
        dmax = max(dmax, abs(be.snapshot()["distance_error_m"]))
        if be.outcome is not None:
            break
    return summary(rx, dmax)


def offline(settings, idx):
    """The offline model (channel_schedule) on the device trace the limiter makes of idx."""
    be.reset()
    from bimanual.teleop.safety import RateLimiter

    lim = RateLimiter(0.5, 1e-3)
    lim.reset((0.0, 0.0, 0.0))
    dev = np.array([lim.update((0.0, float(Y[i]), 0.0), 1)[1] for i in idx])
    rng = np.random.default_rng([settings.seed, 0xC4A])
    latest = channel_schedule(
        N - 1,
        1e-3,
        settings.delay_s,
        settings.jitter_s,
        settings.loss_probability,
        rng,
        settings.jitter_buffer,
    )
    dmax = 0.0
    rx = []
    for j in range(N):
        if latest[j] < 0:
            be.hold(1)
            rx.append(np.nan)
            continue
        be.step(np.array([0.0, dev[latest[j]], 0.0]), 1)
        rx.append(dev[latest[j]])
        dmax = max(dmax, abs(be.snapshot()["distance_error_m"]))
        if be.outcome is not None:
            break
    return summary(rx, dmax)


B = ChannelSettings(delay_s=0.05, jitter_s=0.01, loss_probability=0.01)
cases = [
    ("none", None),
    ("delay50", ChannelSettings(delay_s=0.05)),
    ("delay50+loss", ChannelSettings(delay_s=0.05, loss_probability=0.01)),
    ("delay50+jit", ChannelSettings(delay_s=0.05, jitter_s=0.01)),
    ("bench", B),
    (
        "bench, newest",
        ChannelSettings(delay_s=0.05, jitter_s=0.01, loss_probability=0.01, jitter_buffer=False),
    ),
]
for stall in [(0, 0), (1000, 49), (300, 20)]:
    idx = seen(*stall)
    for name, c in cases:
        print(f"stall{stall} live  {name:14s}", live(c, idx), flush=True)
    for name, c in cases[1:]:
        print(f"stall{stall} offl. {name:14s}", offline(c, idx), flush=True)
