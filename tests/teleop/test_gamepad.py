"""Gamepad mapping as pure functions, and SDL's opening path without a joystick."""

from __future__ import annotations

import pytest

from bimanual.errors import InputError
from bimanual.teleop.gamepad import (
    GamepadConfig,
    GamepadDevice,
    apply_dead_zone,
    integrate_velocity,
    position_from_axes,
)


@pytest.mark.parametrize(
    ("u", "expected"),
    [(0.0, 0.0), (0.1, 0.0), (-0.1, 0.0), (0.2, 0.0), (0.6, 0.5), (-0.6, -0.5), (1.0, 1.0),
     (1.7, 1.0), (-3.0, -1.0)],
)  # fmt: skip
def test_dead_zone_hand_values(u: float, expected: float) -> None:
    # dead zone 0.2: (|u| - 0.2) / 0.8, so 0.6 -> 0.5; saturated past +-1
    assert apply_dead_zone(u, 0.2) == pytest.approx(expected)


def test_dead_zone_is_continuous_at_its_edge() -> None:
    assert apply_dead_zone(0.2 + 1e-9, 0.2) == pytest.approx(0.0, abs=1e-8)


def test_position_mode_maps_full_deflection_to_the_workspace_edge() -> None:
    config = GamepadConfig(dead_zone=0.0, half_m=0.05)
    # axes: 0 = left x -> device y, 1 = left y (down +) -> device z (-), 3 = right y -> x (-)
    axes = [0.5, 1.0, 0.0, -0.2]
    assert position_from_axes(axes, config) == pytest.approx((0.01, 0.025, -0.05))


def test_missing_axes_read_as_zero() -> None:
    assert position_from_axes([1.0], GamepadConfig(dead_zone=0.0)) == (0.0, 0.05, 0.0)


def test_velocity_mode_integrates_and_clamps() -> None:
    config = GamepadConfig(mode="velocity", dead_zone=0.1, speed_m_s=0.1, half_m=0.05)
    p = (0.0, 0.0, 0.0)
    for _ in range(100):  # 100 steps of 4 ms at full right deflection: 0.1 m/s * 0.4 s
        p = integrate_velocity(p, [1.0, 0.05, 0.0, 0.0], config, 0.004)
    assert p == pytest.approx((0.0, 0.04, 0.0))  # 0.05 on axis 1 is inside the dead zone
    for _ in range(100):
        p = integrate_velocity(p, [1.0, 0.0, 0.0, 0.0], config, 0.004)
    assert p == pytest.approx((0.0, 0.05, 0.0))  # clamped at the box
    assert integrate_velocity(p, [0.0, 0.0, 0.0, 0.0], config, 0.004) == p  # released: stays


@pytest.mark.parametrize(
    "kwargs", [{"mode": "turbo"}, {"dead_zone": 1.0}, {"dead_zone": -0.1}, {"half_m": 0.0}]
)
def test_bad_config_is_refused(kwargs: dict) -> None:
    with pytest.raises(InputError):
        GamepadConfig(**kwargs)


def test_opening_without_a_joystick_says_so(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("SDL_JOYSTICK_DISABLE_UDEV", "1")
    device = GamepadDevice(session=None, config=GamepadConfig(index=0))  # type: ignore[arg-type]
    import pygame

    pygame.init()
    pygame.joystick.init()
    if pygame.joystick.get_count() > 0:
        pytest.skip("a joystick is attached to this machine")
    with pytest.raises(InputError, match=r"no joystick at index 0: SDL sees 0 joystick"):
        device.open()


class _Session:
    """The part of a session the gamepad reads: its state's reset count."""

    def __init__(self) -> None:
        self.resets = 0

    def state(self) -> dict:
        return {"resets": self.resets}


def test_velocity_mode_starts_again_from_the_centre_after_a_reset() -> None:
    session = _Session()
    config = GamepadConfig(mode="velocity", dead_zone=0.0, speed_m_s=0.1, half_m=0.05)
    device = GamepadDevice(session=session, config=config)  # type: ignore[arg-type]
    for _ in range(50):  # full right for 50 polls of 4 ms: 0.1 m/s * 0.2 s = 20 mm
        device.update([1.0, 0.0, 0.0, 0.0], 0.004)
    assert device.position == pytest.approx((0.0, 0.02, 0.0))
    session.resets = 1  # Reset (or Record): the leader is back at its home, device 0
    assert device.update([0.0, 0.0, 0.0, 0.0], 0.004) == (0.0, 0.0, 0.0)
    for _ in range(10):  # and the stick moves it from there: 4 mm
        device.update([1.0, 0.0, 0.0, 0.0], 0.004)
    assert device.position == pytest.approx((0.0, 0.004, 0.0))
    # the count seen first is not a reset: a session already reset twice at the gamepad's start
    late = GamepadDevice(session=session, config=config)  # type: ignore[arg-type]
    late.position = (0.0, 0.01, 0.0)
    assert late.update([0.0, 0.0, 0.0, 0.0], 0.004) == (0.0, 0.01, 0.0)


def test_position_mode_is_the_stick_whatever_the_resets() -> None:
    session = _Session()
    device = GamepadDevice(session=session, config=GamepadConfig(dead_zone=0.0, half_m=0.05))  # type: ignore[arg-type]
    device.update([0.5, 0.0, 0.0, 0.0], 0.004)
    session.resets = 3
    assert device.update([0.5, 0.0, 0.0, 0.0], 0.004) == pytest.approx((0.0, 0.025, 0.0))
