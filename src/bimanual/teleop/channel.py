r"""The channel between device and simulation in the live loop, on request (``--channel``).

The offline model of a reactive operator's runs
(:func:`bimanual.operator.reactive.channel_schedule`) played live, one packet at a time: a
packet sent at tick :math:`i` arrives at tick :math:`i + \lceil (d + u_i) / \Delta t \rceil`,
:math:`u_i \sim U(0, \sigma)`, unless lost (probability :math:`p`); the receiver holds the
newest packet it has (by send tick). One :class:`Link` a direction: the device's positions to
the simulation, the rendered force (the published state) back to the device. Its draws are
seeded; live, when the packets are sent depends on the machine, so a live run repeats only
as far as its device's timing does.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bimanual.errors import InputError


@dataclass(frozen=True)
class ChannelSettings:
    """One direction's delay, jitter and loss (each way the same), and the seed."""

    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss_probability: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for key, value in (("delay_s", self.delay_s), ("jitter_s", self.jitter_s)):
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f"channel.{key}: must be >= 0, got {value}")
        if not 0.0 <= self.loss_probability <= 1.0:
            raise InputError(
                f"channel.loss_probability: must be in [0, 1], got {self.loss_probability}"
            )


class Link:
    """One direction of the channel: :meth:`send` a packet at a tick, :meth:`receive` the
    newest one arrived by a tick (the last one received is held; ``None`` before any)."""

    def __init__(self, settings: ChannelSettings, dt: float, stream: int) -> None:
        self.settings = settings
        self.dt = dt
        self._rng = np.random.default_rng([settings.seed, 0xC4A, stream])
        #: packets in flight, a heap by arrival: (arrival, sent, n, packet)
        self._flight: list[tuple[int, int, int, Any]] = []
        self._count = itertools.count()
        self._held: tuple[int, Any] | None = None
        self.lost = 0

    def send(self, tick: int, packet: Any) -> None:
        """Send ``packet`` at ``tick``: its arrival drawn, or lost."""
        s = self.settings
        u, loss = self._rng.random(2)
        if loss < s.loss_probability:
            self.lost += 1
            return
        lag = math.ceil((s.delay_s + u * s.jitter_s) / self.dt - 1e-9)
        heapq.heappush(self._flight, (tick + lag, tick, next(self._count), packet))

    def receive(self, tick: int) -> Any:
        """The newest packet (by send tick) arrived by ``tick``, held until a newer arrives."""
        flight = self._flight
        while flight and flight[0][0] <= tick:
            _, sent, _, packet = heapq.heappop(flight)
            if self._held is None or sent > self._held[0]:
                self._held = (sent, packet)
        return None if self._held is None else self._held[1]

    def reset(self) -> None:
        """Drop every packet in flight and the held one (a session's reset)."""
        self._flight.clear()
        self._held = None


class LiveChannel:
    """Both directions: ``up`` the device's positions, ``down`` the published state's
    rendered force."""

    def __init__(self, settings: ChannelSettings, dt: float) -> None:
        self.settings = settings
        self.up = Link(settings, dt, 0)
        self.down = Link(settings, dt, 1)
        self.tick = 0

    def reset(self) -> None:
        self.up.reset()
        self.down.reset()
