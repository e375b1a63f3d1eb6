"""The analytic loss rules on a MuJoCo run's recorded state (experiments.loss_criteria)."""

from __future__ import annotations

import numpy as np

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.experiments.loss_criteria import analytic_losses, grip_margins
from bimanual.scenario import Scenario


def test_a_massless_balls_margin_is_the_closed_form_of_the_palms_tilt(
    paper: Scenario, engine: MujocoTable
) -> None:
    """Worked case of the analytic grip: with m = 0 a palm's force is the squeeze N along the
    hands' line, so its margin is N (mu cos(theta) - sin(theta)), theta the palm's tilt off
    the line. The engine's recorded tilts (its own hand frames, not the FK the margins use)
    are the independent side; 0.3 kg at the follower's hand tilts its palm by ~20 deg."""
    s = paper.with_controller("pd-ff").with_overrides(
        {
            "time.duration_s": 0.3,
            "operator.duration_s": 0.3,
            "follower.plant.payload_kg": 0.3,
            "ball.mass_kg": 0.0,
        }
    )
    r = simulate_engine(s, engine)
    ball = s.config.ball
    delta = r["compression"].ravel()
    rate = np.concatenate([[0.0], np.diff(delta) / s.dt])
    squeeze = np.maximum(0.0, ball.stiffness_n_per_m * delta + ball.damping_n_s_per_m * rate)
    squeeze[delta <= 0.0] = 0.0
    mu = ball.palm_friction_coefficient
    margins = grip_margins(r)
    for palm, tilt in enumerate((r["palm_tilt_l"].ravel(), r["palm_tilt_f"].ravel())):
        expected = squeeze * (mu * np.cos(tilt) - np.sin(tilt))
        # the FK's and the engine's hand frames agree to ~1e-5 rad
        np.testing.assert_allclose(margins[:, palm], expected, rtol=0.0, atol=1e-4 * squeeze.max())
    assert np.degrees(r["palm_tilt_f"].max()) > 15.0  # the payload tilts the palm: not trivial
    got = analytic_losses(r)
    first_tilt = np.flatnonzero(
        np.maximum(r["palm_tilt_l"], r["palm_tilt_f"]).ravel() > np.radians(ball.max_palm_tilt_deg)
    )
    expected_tilt = float(r["t"].ravel()[first_tilt[0]]) if first_tilt.size else None
    assert got["palm_tilt_s"] == expected_tilt
