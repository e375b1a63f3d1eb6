r"""The analytic model's loss criteria applied to a MuJoCo run's recorded state.

MuJoCo loses the ball by contact (no palm contact for ``contact_loss_s``); the analytic model
by its rules (``ball.loss_criterion``): the friction cone (a palm's contact force leaves its
Coulomb cone) or the palm-tilt rule (a palm more than ``ball.max_palm_tilt_deg`` off the line
to the other hand). :func:`analytic_losses` judges a MuJoCo recording by those rules, tick by
tick, on the engine's hands:

- the hands' rotations from the recorded joints by the analytic model's FK (the engine's hand
  frames agree with it to 0.001 deg, docs/crosscheck.md);
- the squeeze :math:`N = \max(0, k \Delta + b \dot\Delta)`, Eqs. (10)-(12), with
  :math:`\Delta` the recorded ``compression`` of the hands and :math:`\dot\Delta` its backward
  difference;
- the load :math:`L = m (a - g)` of the scenario's ball mass, :math:`a` the acceleration of
  the analytic model's ball (:func:`bimanual.tick.step._grip`: a mass on a spring-damper of
  :math:`4k, 4b` to the hands' midpoint, implicit Euler), here on the recorded midpoint;
- each palm's margin :func:`bimanual.ball.friction_margin` (:math:`\mu f_n - f_t`), the
  recorded palm tilts against the angle rule.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bimanual.ball import friction_margin
from bimanual.robot.params import GRAVITY_ROOT
from bimanual.scenario.loading import PALM_NORMAL_SIGN
from bimanual.sim.results import Results


def _ball_acceleration(mid: np.ndarray, m: float, k4: float, d4: float, dt: float) -> np.ndarray:
    """The analytic ball's acceleration on the midpoint path ``mid`` (n, 3); row 0 at rest."""
    acc = np.zeros_like(mid)
    b, vb, last = mid[0].copy(), np.zeros(3), mid[0].copy()
    if m <= 0.0:
        return acc
    for j in range(1, len(mid)):
        vc = (mid[j] - last) / dt
        v_new = (m * vb + dt * (k4 * (mid[j] - b) + d4 * vc)) / (m + dt * (d4 + dt * k4))
        acc[j] = (v_new - vb) / dt
        b, vb, last = b + dt * v_new, v_new, mid[j]
    return acc


def grip_margins(results: Results) -> np.ndarray:
    """Each palm's friction-cone margin [N] (n, 2: leader, follower) on the recorded state."""
    s = results.scenario
    ball = s.config.ball
    k, b, m, mu = (
        ball.stiffness_n_per_m,
        ball.damping_n_s_per_m,
        ball.mass_kg,
        ball.palm_friction_coefficient,
    )
    hand_l, hand_f = results["hand_l"], results["hand_f"]
    delta = results["compression"].ravel()
    rate = np.concatenate([[0.0], np.diff(delta) / s.dt])
    squeeze = np.where(delta > 0.0, np.maximum(0.0, k * delta + b * rate), 0.0)
    line = hand_f - hand_l
    n = line / np.linalg.norm(line, axis=1)[:, None]
    acc = _ball_acceleration(0.5 * (hand_l + hand_f), m, 4.0 * k, 4.0 * b, s.dt)
    half_load = 0.5 * m * (acc - np.asarray(GRAVITY_ROOT))
    sign_l, sign_f = PALM_NORMAL_SIGN["left"], PALM_NORMAL_SIGN["right"]
    out = np.empty((len(delta), 2))
    for j, (q_l, q_f) in enumerate(zip(results["q_l"], results["q_f"], strict=True)):
        R_l, R_f = s.leader.fk(q_l), s.follower.fk(q_f)
        out[j, 0] = friction_margin(mu, sign_l, R_l, squeeze[j], n[j], half_load[j])
        out[j, 1] = friction_margin(mu, sign_f, R_f, -squeeze[j], n[j], half_load[j])
    return out


def _first(mask: np.ndarray, t: np.ndarray) -> float | None:
    """The first time ``mask`` holds (None: never)."""
    hits = np.flatnonzero(mask)
    return float(t[hits[0]]) if hits.size else None


def analytic_losses(results: Results) -> dict[str, Any]:
    """When the analytic rules would lose the ball on this (MuJoCo) run's recorded state.

    Returns
    -------
    dict
        ``friction_cone_s``: the first time a palm's margin is negative; ``palm_tilt_s``: the
        first time a palm tilts beyond ``ball.max_palm_tilt_deg`` (each None if never, over
        the ticks the run ran); ``hands_apart_s``: the first time the hands are 2r or more
        apart (the 1-D model's drop); ``min_margin_n``: the smallest margin [N];
        ``max_tilt_deg``: the largest tilt.
    """
    t = results["t"].ravel()
    margins = grip_margins(results)
    tilt = np.degrees(np.maximum(results["palm_tilt_l"].ravel(), results["palm_tilt_f"].ravel()))
    limit = results.scenario.config.ball.max_palm_tilt_deg
    return {
        "friction_cone_s": _first(np.min(margins, axis=1) < 0.0, t),
        "palm_tilt_s": _first(tilt > limit, t),
        "hands_apart_s": _first(results["compression"].ravel() <= 0.0, t),
        "min_margin_n": float(np.min(margins)) if margins.size else math.nan,
        "max_tilt_deg": float(np.max(tilt)) if tilt.size else math.nan,
    }
