"""A gamepad or joystick as the device, through SDL (``pygame-ce``).

The mapping from stick axes to a device position is pure (:func:`apply_dead_zone`,
:func:`position_from_axes`, :func:`integrate_velocity`) so that it can be tested without a
joystick; :class:`GamepadDevice` only reads SDL and submits the result.

Two modes:

- ``position``: full deflection is the edge of the workspace, ``p_i = h s_i a_i``;
- ``velocity``: full deflection is a speed, ``p_i <- clip(p_i + v s_i a_i dt, -h, h)``,
  so the operator can release the stick and the hand stays where it is; a reset of the
  session (Reset, Record) sets ``p`` back to 0, where the reset leader starts.

with ``a_i`` the axis after the dead zone, ``s_i = +-1`` the axis sign, ``h`` the workspace
half-width and ``v`` the full-deflection speed.
"""

from __future__ import annotations

import math
import os
import threading
import time
from dataclasses import dataclass
from typing import Any

from bimanual.errors import InputError
from bimanual.teleop.messages import DeviceCommand
from bimanual.teleop.safety import Vec3
from bimanual.teleop.session import SessionPort


@dataclass(frozen=True)
class GamepadConfig:
    """How stick axes become a device position.

    Attributes
    ----------
    index : int
        SDL joystick index.
    mode : str
        ``position`` or ``velocity``.
    dead_zone : float
        Fraction of the axis range [0, 1) read as zero; sticks rest a few percent off centre.
    half_m : float
        Workspace half-width [m]: full deflection in position mode, the clamp in velocity mode.
    speed_m_s : float
        Full-deflection speed [m/s] in velocity mode (0.1 m/s crosses the box in ~1 s).
    axes : tuple of int
        SDL axis index driving device x, y, z. Default: right stick vertical -> x (depth),
        left stick horizontal -> y, left stick vertical -> z (SDL's usual layout).
    signs : tuple of float
        Sign per device axis; SDL's vertical axes grow downward, hence -1.
    poll_hz : float
        How often the stick is read [Hz].
    """

    index: int = 0
    mode: str = "position"
    dead_zone: float = 0.08
    half_m: float = 0.05
    speed_m_s: float = 0.1
    axes: tuple[int, int, int] = (3, 0, 1)
    signs: tuple[float, float, float] = (-1.0, 1.0, -1.0)
    poll_hz: float = 250.0

    def __post_init__(self) -> None:
        if self.mode not in ("position", "velocity"):
            raise InputError(f"gamepad mode must be position or velocity, got {self.mode!r}")
        if not 0.0 <= self.dead_zone < 1.0:
            raise InputError(f"gamepad dead zone must be in [0, 1), got {self.dead_zone}")
        if not (self.half_m > 0 and self.speed_m_s > 0 and self.poll_hz > 0):
            raise InputError("gamepad half_m, speed_m_s and poll_hz must be positive")


def apply_dead_zone(value: float, dead_zone: float) -> float:
    """Zero inside the dead zone, rescaled outside it so the output stays continuous.

    .. math:: a = \\mathrm{sign}(u)\\, \\frac{\\max(|u| - z, 0)}{1 - z}, \\quad |u| \\le 1
    """
    u = max(-1.0, min(1.0, value))
    magnitude = max(abs(u) - dead_zone, 0.0) / (1.0 - dead_zone)
    return math.copysign(magnitude, u) if magnitude > 0 else 0.0


def _shaped(raw_axes: list[float], config: GamepadConfig) -> Vec3:
    a = [
        config.signs[i] * apply_dead_zone(raw_axes[config.axes[i]], config.dead_zone)
        if config.axes[i] < len(raw_axes)
        else 0.0
        for i in range(3)
    ]
    return (a[0], a[1], a[2])


def position_from_axes(raw_axes: list[float], config: GamepadConfig) -> Vec3:
    """Position mode: ``p_i = h s_i a_i`` [m]."""
    a = _shaped(raw_axes, config)
    return (config.half_m * a[0], config.half_m * a[1], config.half_m * a[2])


def integrate_velocity(
    position: Vec3, raw_axes: list[float], config: GamepadConfig, dt: float
) -> Vec3:
    """Velocity mode: one explicit Euler step of ``p_dot = v s a``, clamped to the box [m]."""
    a = _shaped(raw_axes, config)
    h = config.half_m
    p = [max(-h, min(h, position[i] + config.speed_m_s * a[i] * dt)) for i in range(3)]
    return (p[0], p[1], p[2])


class GamepadDevice:
    """Read an SDL joystick and submit device commands to a session."""

    def __init__(self, session: SessionPort, config: GamepadConfig) -> None:
        self.session = session
        self.config = config
        self.position: Vec3 = (0.0, 0.0, 0.0)
        self._joystick: Any = None
        self._resets: Any = None  # the session's reset count last seen

    def open(self) -> None:
        """Open the joystick, or raise :class:`InputError` naming what SDL sees."""
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        try:
            import pygame
        except ImportError as exc:
            raise InputError(
                "the gamepad device needs pygame-ce: pip install -e '.[gamepad]'"
            ) from exc
        pygame.init()
        pygame.joystick.init()
        count = pygame.joystick.get_count()
        if self.config.index >= count:
            raise InputError(
                f"no joystick at index {self.config.index}: SDL sees {count} joystick(s)"
            )
        self._joystick = pygame.joystick.Joystick(self.config.index)
        self._joystick.init()

    def read_axes(self) -> list[float]:
        """The joystick's raw axes in [-1, 1]."""
        import pygame

        pygame.event.pump()
        js = self._joystick
        return [float(js.get_axis(i)) for i in range(js.get_numaxes())]

    def thread(self, stop: threading.Event) -> threading.Thread:
        """A thread that polls at ``poll_hz`` until ``stop`` is set."""
        return threading.Thread(target=self._run, args=(stop,), name="teleop-gamepad")

    def update(self, axes: list[float], dt: float) -> Vec3:
        """The device position after one poll of ``dt`` [s] with the stick at ``axes``.

        In velocity mode the integrated position starts again from the centre after a reset
        of the session (its ``resets`` count changed): the reset leader is back at its home,
        which is device position 0, and the stick moves it from there, not from where it
        was before the reset.
        """
        if self.config.mode == "position":
            self.position = position_from_axes(axes, self.config)
            return self.position
        resets = self.session.state().get("resets")
        if resets != self._resets:
            if self._resets is not None:
                self.position = (0.0, 0.0, 0.0)
            self._resets = resets
        self.position = integrate_velocity(self.position, axes, self.config, dt)
        return self.position

    def _run(self, stop: threading.Event) -> None:
        period = 1.0 / self.config.poll_hz
        seq = 0
        while not stop.is_set():
            position = self.update(self.read_axes(), period)
            self.session.submit(DeviceCommand(seq, position, time.monotonic_ns()))
            seq += 1
            time.sleep(period)
