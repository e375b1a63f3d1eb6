r"""The channel between device and simulation in the live loop, on request (``--channel``).

The offline model of a reactive operator's runs
(:func:`bimanual.operator.reactive.channel_schedule`) played live, one packet at a time: a
packet sent at tick :math:`i` arrives at tick :math:`i + \lceil (d + u_i) / \Delta t \rceil`,
:math:`u_i \sim U(0, \sigma)`, unless lost (probability :math:`p`). The receiver plays the
packets out by one of two rules (``jitter_buffer``, :func:`playout_ticks`): the newest packet
it has (by send tick), or, a jitter buffer, at tick :math:`j` the newest sent by
:math:`j - D_p`, :math:`D_p = \lceil (d + \sigma) / \Delta t \rceil`, each held until a newer
one is due. One :class:`Link` a direction: the device's positions to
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
    """One direction's delay, jitter and loss (each way the same), the seed, and the
    receiver's rule (``jitter_buffer``: the fixed playout delay of :func:`playout_ticks`;
    False, the newest packet arrived; the scenario's ``channel.jitter_buffer``)."""

    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss_probability: float = 0.0
    seed: int = 0
    jitter_buffer: bool = True

    def __post_init__(self) -> None:
        for key, value in (("delay_s", self.delay_s), ("jitter_s", self.jitter_s)):
            if not (math.isfinite(value) and value >= 0.0):
                raise InputError(f"channel.{key}: must be >= 0, got {value}")
        if not 0.0 <= self.loss_probability <= 1.0:
            raise InputError(
                f"channel.loss_probability: must be in [0, 1], got {self.loss_probability}"
            )


def playout_ticks(settings: ChannelSettings, dt: float) -> int | None:
    r"""The jitter buffer's playout delay in ticks, or None for the newest-arrived rule.

    .. math:: D_p = \lceil (d + \sigma) / \Delta t \rceil

    the longest lag a packet can have, so that by tick :math:`j` every packet sent by
    :math:`j - D_p` has arrived or is lost: the receiver plays the device's stream one period
    a tick, in the order it was sent, and jitter does not turn into steps. Its cost is added
    latency: every packet is :math:`D_p` ticks late, against
    :math:`\lceil (d + u_i) / \Delta t \rceil` for the newest-arrived rule, up to
    :math:`\sigma` (on average :math:`\sigma / 2`) more. A lost packet holds the one before
    for a tick; the step after :math:`m` lost in a row is :math:`m + 1` periods' move.
    """
    if not settings.jitter_buffer:
        return None
    return math.ceil((settings.delay_s + settings.jitter_s) / dt - 1e-9)


class Link:
    """One direction of the channel: :meth:`send` a packet at a tick, :meth:`receive` the
    one due by a tick (the newest arrived, or with the jitter buffer the newest sent
    :func:`playout_ticks` before; the last one received is held; ``None`` before any)."""

    def __init__(self, settings: ChannelSettings, dt: float, stream: int) -> None:
        self.settings = settings
        self.dt = dt
        self._rng = np.random.default_rng([settings.seed, 0xC4A, stream])
        #: packets in flight, a heap by arrival: (arrival, sent, n, packet)
        self._flight: list[tuple[int, int, int, Any]] = []
        self._count = itertools.count()
        self._held: tuple[int, Any] | None = None
        self._playout = playout_ticks(settings, dt)
        #: with the jitter buffer, packets arrived and not yet due: a heap by send tick
        self._arrived: list[tuple[int, int, Any]] = []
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
        """The newest packet (by send tick) arrived by ``tick`` (with the jitter buffer: of
        those sent by ``tick - D_p``), held until a newer one is due."""
        flight = self._flight
        due = tick if self._playout is None else tick - self._playout
        while flight and flight[0][0] <= tick:
            _, sent, n, packet = heapq.heappop(flight)
            heapq.heappush(self._arrived, (sent, n, packet))
        arrived = self._arrived
        while arrived and arrived[0][0] <= due:
            sent, _, packet = heapq.heappop(arrived)
            if self._held is None or sent > self._held[0]:
                self._held = (sent, packet)
        return None if self._held is None else self._held[1]

    def reset(self) -> None:
        """Drop every packet in flight and the held one (a session's reset)."""
        self._flight.clear()
        self._arrived.clear()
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
