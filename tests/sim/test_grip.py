"""The physical ball-loss criterion: each palm's contact force inside its friction cone."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bimanual.ball import friction_margin
from bimanual.errors import InputError
from bimanual.robot import kinematics as kin
from bimanual.scenario.loading import PALM_NORMAL_SIGN, Scenario
from bimanual.sim.run import simulate

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"
G = 9.81


def _palm(normal: np.ndarray) -> np.ndarray:
    """A hand rotation whose z axis is ``normal`` (the other columns do not matter)."""
    R = np.zeros((3, 3))
    R[:, 2] = normal
    return R


def test_a_massless_ball_is_held_up_to_the_friction_angle() -> None:
    # massless (no load): F = N n on a palm tilted theta off n: f_n = N cos, f_t = N sin
    mu, squeeze = 0.58, 3.0
    n = np.array([0.0, 1.0, 0.0])
    zero = np.zeros(3)
    limit = math.atan(mu)
    assert math.degrees(limit) == pytest.approx(30.11, abs=0.01)
    for theta in (0.0, 0.3, limit - 1e-6, limit + 1e-6, 0.8):
        normal = np.array([math.sin(theta), math.cos(theta), 0.0])
        margin = friction_margin(mu, 1.0, _palm(normal), squeeze, n, zero)
        expected = squeeze * (mu * math.cos(theta) - math.sin(theta))
        assert margin == pytest.approx(expected, abs=1e-12)
        assert (margin >= 0.0) == (theta <= limit)
        # the follower's palm: squeeze -N along n, its normal along -n (and sign -1 flips it)
        assert friction_margin(mu, -1.0, _palm(normal), -squeeze, n, zero) == pytest.approx(
            expected, abs=1e-12
        )


@pytest.mark.parametrize("mass_kg", [0.05, 0.3, 0.35])
def test_a_ball_between_vertical_palms_is_held_iff_2_mu_n_covers_its_weight(
    mass_kg: float,
) -> None:
    # palms facing along horizontal y, at rest: L = m (0 - g) = (0, 0, m g), half on each
    mu, squeeze = 0.58, 3.0
    n = np.array([0.0, 1.0, 0.0])
    half = np.array([0.0, 0.0, 0.5 * mass_kg * G])
    leader = friction_margin(mu, 1.0, _palm(n), squeeze, n, half)
    follower = friction_margin(mu, 1.0, _palm(-n), -squeeze, n, half)
    for margin in (leader, follower):
        assert margin == pytest.approx(mu * squeeze - 0.5 * mass_kg * G, abs=1e-12)
        assert (margin >= 0.0) == (2 * mu * squeeze >= mass_kg * G)


def test_a_palm_that_would_have_to_pull_has_a_negative_margin() -> None:
    n = np.array([0.0, 1.0, 0.0])
    pull = np.array([0.0, -2.0, 0.0])  # half the load against the 1 N squeeze, along the line
    assert friction_margin(10.0, 1.0, _palm(n), 1.0, n, pull) == pytest.approx(-10.0)


def _independent_margins(scenario: Scenario, run) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """The margins from the recording with numpy and the kinematics (not the tick's code)."""
    ball = scenario.config.ball
    mu, m, dt = ball.palm_friction_coefficient, ball.mass_kg, scenario.dt
    hand_l, hand_f = run["hand_l"], run["hand_f"]
    mid = 0.5 * (hand_l + hand_f)
    # the ball's centre on its two half-springs (4k, 4d) driven by the midpoint, backward
    # Euler a tick from rest at the midpoint
    k4, d4 = 4.0 * ball.stiffness_n_per_m, 4.0 * ball.damping_n_s_per_m
    b, vb, acc = mid[0].copy(), np.zeros(3), np.zeros_like(mid)
    for k in range(1, len(mid)):
        vc = (mid[k] - mid[k - 1]) / dt
        v_new = (m * vb + dt * (k4 * (mid[k] - b) + d4 * vc)) / (m + dt * (d4 + dt * k4))
        acc[k] = (v_new - vb) / dt
        b, vb = b + dt * v_new, v_new
    load = 0.5 * m * (acc - np.array([0.0, 0.0, -G]))
    n = hand_f - hand_l
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    squeeze = run["contact_force"]
    out = []
    T = np.empty((4, 4))
    for arm, q, sign, side in (
        (scenario.leader, run["q_l"], 1.0, "left"),
        (scenario.follower, run["q_f"], -1.0, "right"),
    ):
        margins = np.empty(len(q))
        for k in range(len(q)):
            kin.fk(arm.model, q[k], T)
            nu = PALM_NORMAL_SIGN[side] * T[:3, 2]
            force = sign * squeeze[k] * n[k] + load[k]
            f_n = force @ nu
            margins[k] = mu * f_n - np.linalg.norm(force - f_n * nu)
        out.append(margins)
    return out[0], out[1]


def test_the_recorded_margins_are_the_criterion_on_the_recorded_state(short: Scenario) -> None:
    run = simulate(short)
    assert run.outcome == "completed"
    leader, follower = _independent_margins(short, run)
    np.testing.assert_allclose(run["grip_margin_l"], leader, rtol=0, atol=2e-6)
    np.testing.assert_allclose(run["grip_margin_f"], follower, rtol=0, atol=2e-6)
    assert (leader > 0.0).all() and (follower > 0.0).all()


def test_a_palm_out_of_its_cone_drops_the_ball_where_the_angle_rule_keeps_it(
    short: Scenario,
) -> None:
    # mu = 0.42 (friction angle 22.8 deg) holds the start's 17.2 deg palms and the weight
    # (0.39 needed) but not the palms' turn as the leader moves along Y
    slippery = short.with_overrides({"ball.palm_friction_coefficient": 0.42})
    angle = simulate(slippery.with_overrides({"ball.loss_criterion": "palm-tilt"}))
    assert angle.outcome == "completed"
    run = simulate(slippery)
    assert run.outcome == "ball_dropped"
    event = run.events[-1]
    assert event["cause"] == "friction_cone" and event["grip_margin_n"] < 0.0
    margin = np.minimum(run["grip_margin_l"], run["grip_margin_f"])
    first = int(np.argmax(margin < 0.0))
    assert first == len(run.data) - 1 and 0.0 < event["t"] == pytest.approx(run["t"][first])
    palm = "grip_margin_l" if event["palm"] == "leader" else "grip_margin_f"
    assert run[palm][first] == pytest.approx(event["grip_margin_n"])
    assert event["compression_m"] > 0.0  # still squeezed: the cone lost it
    # without the grip check only the hands parting would lose it
    assert simulate(slippery.with_overrides({"ball.drop_on_palm_tilt": False})).outcome == (
        "completed"
    )


def test_a_grasp_that_cannot_hold_the_ball_at_rest_is_refused(short: Scenario) -> None:
    # at rest: F = N n + m |g| / 2 up on a palm 17.2 deg off the line; mu >= f_t / f_n = 0.39
    with pytest.raises(InputError, match=r"ball\.palm_friction_coefficient: .* mu >= 0\.39"):
        short.with_overrides({"ball.palm_friction_coefficient": 0.38})
    # the angle rule does not look at friction; a massless ball needs tan(17.2 deg) = 0.31
    short.with_overrides(
        {"ball.palm_friction_coefficient": 0.38, "ball.loss_criterion": "palm-tilt"}
    )
    short.with_overrides({"ball.palm_friction_coefficient": 0.32, "ball.mass_kg": 0.0})
    with pytest.raises(InputError, match=r"ball\.palm_friction_coefficient"):
        short.with_overrides({"ball.palm_friction_coefficient": 0.30, "ball.mass_kg": 0.0})


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("palm_friction_coefficient = 0.0", "ball.palm_friction_coefficient"),
        ("palm_friction_coefficient = -0.5", "ball.palm_friction_coefficient"),
        ("mass_kg = -0.01", "ball.mass_kg"),
        ('loss_criterion = "tilt"', "ball.loss_criterion"),
    ],
)
def test_bad_grip_values_are_refused_with_exit_2(
    tmp_path: Path, cli: Any, line: str, key: str
) -> None:
    name = line.split(" = ")[0]
    text = PAPER.read_text()
    start = text.index(f"\n{name} = ") + 1
    end = text.index("\n", start)
    bad = tmp_path / "bad.toml"
    bad.write_text(text[:start] + line + text[end:])
    proc = cli("simulate", "--scenario", str(bad), "--out", str(tmp_path / "run"))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert key in proc.stderr
