"""The paper's open-loop IK (Eq. 9) against an independent ODE solver and FK."""

import itertools

import numpy as np
import pytest
from kinematics_helpers import fk, jacobian
from scipy.integrate import solve_ivp

from bimanual.ik import hand_positions, pinv_scratch, pinv_start, pinv_step, track_paper
from bimanual.robot import ArmModel

XDOT = np.array([0.02, 0.08, -0.05])  # m/s, a brisk hand motion


def _reference(model: ArmModel, q0: np.ndarray, t_end: float) -> np.ndarray:
    """q(t_end) of qd = pinv(J_v) xdot by SciPy's DOP853 with NumPy's pinv (independent)."""

    def rate(_t: float, q: np.ndarray) -> np.ndarray:
        return np.linalg.pinv(jacobian(model, q)[:3]) @ XDOT

    sol = solve_ivp(rate, (0.0, t_end), q0, method="DOP853", rtol=1e-12, atol=1e-14)
    return sol.y[:, -1]


def _rk4(model: ArmModel, q0: np.ndarray, t_end: float, n: int) -> np.ndarray:
    q = q0.copy()
    scr = pinv_scratch()
    for _ in range(n):
        pinv_start(model, q, scr)
        pinv_step(model, q, XDOT, t_end / n, scr, q)
    return q


def test_rk4_matches_an_independent_solver_with_fourth_order_convergence(
    model: ArmModel, q0: np.ndarray
) -> None:
    t_end = 0.5
    ref = _reference(model, q0, t_end)
    err = [np.max(np.abs(_rk4(model, q0, t_end, n) - ref)) for n in (5, 10, 20)]
    assert err[2] < 1e-8
    for coarse, fine in itertools.pairwise(err):
        assert 12.0 < coarse / fine < 20.0  # 2^4 = 16 for a 4th-order method


def test_hand_follows_a_constant_velocity_command(model: ArmModel, q0: np.ndarray) -> None:
    # with J_v J_v^+ = I the exact solution moves the hand along x0 + xdot t (paper Eq. 6)
    n, dt = 1000, 1e-3
    q = track_paper(model, q0, np.tile(XDOT, (n, 1)), dt)
    x = hand_positions(model, q)
    expected = fk(model, q0)[:3, 3] + np.outer(np.arange(n) * dt, XDOT)
    assert np.max(np.linalg.norm(x - expected, axis=1)) < 1e-10


def test_open_loop_keeps_an_initial_offset(model: ArmModel, q0: np.ndarray) -> None:
    # nothing feeds back: a start that violates Eq. (8) by 1 mm stays 1 mm off
    x0 = fk(model, q0)[:3, 3]
    q = track_paper(model, q0, np.tile(XDOT, (300, 1)), 1e-3)
    target = x0 + np.array([0.0, 1e-3, 0.0]) + np.outer(np.arange(300) * 1e-3, XDOT)
    err = np.linalg.norm(hand_positions(model, q) - target, axis=1)
    assert err == pytest.approx(np.full(300, 1e-3), rel=1e-6)
