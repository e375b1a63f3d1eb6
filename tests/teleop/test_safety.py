"""The safety units: workspace check, speed limit, watchdog, drop counter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bimanual.errors import InputError
from bimanual.teleop.safety import (
    DropCounter,
    RateLimiter,
    SafetyConfig,
    StreamPlayout,
    Watchdog,
    check_workspace,
)


def test_defaults_are_the_issue_values() -> None:
    assert SafetyConfig().timeout_s == 0.1


@pytest.mark.parametrize("field", ["timeout_s", "max_speed_m_s", "workspace_half_m"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_bad_limits_are_refused(field: str, value: float) -> None:
    with pytest.raises(InputError, match=field):
        SafetyConfig(**{field: value})


def test_workspace_box() -> None:
    assert check_workspace((0.05, -0.05, 0.0), 0.05)
    assert not check_workspace((0.0501, 0.0, 0.0), 0.05)
    assert not check_workspace((0.0, math.nan, 0.0), 0.05)


def test_jump_is_ramped_at_the_speed_limit_along_its_direction() -> None:
    # 0.5 m/s at 1 ms: at most 0.5 mm per tick; a 3-4-0 jump of 5 cm takes 100 ticks.
    limiter = RateLimiter(0.5, 1e-3)
    limiter.reset((0.0, 0.0, 0.0))
    out = limiter.update((0.03, 0.04, 0.0))
    assert out == pytest.approx((0.0003, 0.0004, 0.0), abs=1e-15)
    for _ in range(98):
        out = limiter.update((0.03, 0.04, 0.0))
    assert out == pytest.approx((0.0297, 0.0396, 0.0), abs=1e-12)
    assert limiter.update((0.03, 0.04, 0.0)) == (0.03, 0.04, 0.0)  # the 100th tick arrives
    assert limiter.limited_ticks == 99


def test_batched_ticks_allow_proportionally_more_travel() -> None:
    limiter = RateLimiter(0.5, 1e-3)
    limiter.reset((0.0, 0.0, 0.0))
    assert limiter.update((0.0, 0.01, 0.0), n_ticks=4) == pytest.approx((0.0, 0.002, 0.0))


def test_slow_motion_passes_unchanged() -> None:
    rng = np.random.default_rng(7)
    limiter = RateLimiter(0.5, 1e-3)
    limiter.reset((0.0, 0.0, 0.0))
    p = np.zeros(3)
    for _ in range(200):
        p = p + rng.uniform(-2e-4, 2e-4, 3)  # < 0.35 mm per tick: under the limit
        target = (float(p[0]), float(p[1]), float(p[2]))
        assert limiter.update(target) == target
    assert limiter.limited_ticks == 0


def test_watchdog_episodes() -> None:
    dog = Watchdog(0.1)
    assert not dog.check(None) and not dog.lost and dog.episodes == 0  # waiting, not lost
    assert dog.check(0.05) and not dog.lost
    assert dog.check(0.1)  # exactly the timeout still counts as fresh
    assert not dog.check(0.1001) and dog.lost and dog.episodes == 1
    assert not dog.check(0.5) and dog.episodes == 1  # the same episode
    assert dog.check(0.001) and not dog.lost
    assert not dog.check(0.2) and dog.episodes == 2


def test_drop_counter() -> None:
    drops = DropCounter()
    for reason in ["late", "malformed", "late"]:
        drops.add(reason)
    assert drops.as_dict() == {"late": 2, "malformed": 1}
    assert drops.total == 3


def test_a_device_faster_than_the_playout_is_never_more_than_the_timeout_behind() -> None:
    # 3 samples a control period against a playout of 2 (catch_up 1): the backlog grows by
    # one a tick until it passes the bound (the watchdog's 100 periods), then the newest
    # sample is taken as is and the lag starts again from zero.
    playout = StreamPlayout(catch_up=1.0, max_backlog=100.0)
    lags = []
    for k in range(400):
        seq = 3 * k
        out = playout.update(seq, (float(seq), 0.0, 0.0))
        lags.append(seq - out[0])
    assert max(lags) <= 100.0 + 1e-9
    assert lags[:3] == [0.0, 1.0, 2.0]  # played 2 periods a tick behind a sender of 3
    assert 0.0 in lags[150:]  # the bound was reached and the newest taken
