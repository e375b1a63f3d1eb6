"""Damped least squares against NumPy's eigenvalues, pseudo-inverse and SVD."""

import numpy as np
import pytest

from bimanual.ik import damping_sq, dls_scratch, min_eig_sym3, pinv_velocity

RNG_SEED = 20240611


def _qd(J: np.ndarray, xdot: np.ndarray, damping_max: float, sigma_threshold: float) -> np.ndarray:
    """:func:`pinv_velocity` with its scratch and result allocated here."""
    out = np.empty(J.shape[1])
    pinv_velocity(J, xdot, damping_max, sigma_threshold, dls_scratch(), out)
    return out


def test_min_eig_sym3_matches_eigvalsh() -> None:
    rng = np.random.default_rng(RNG_SEED)
    cases = [rng.normal(size=(3, 3)) for _ in range(300)]
    cases = [a + a.T for a in cases]  # symmetric, indefinite
    cases += [a @ a.T for a in (rng.normal(size=(3, 7)) for _ in range(300))]  # like J J^T
    cases += [np.eye(3), np.diag([2.0, 2.0, 1.0]), np.outer([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])]
    for G in cases:
        ref = np.linalg.eigvalsh(G)[0]
        assert min_eig_sym3(G) == pytest.approx(ref, abs=1e-12 * max(1.0, np.abs(G).max()))


def test_damping_rule_hand_worked() -> None:
    eps, lam = 0.02, 0.01
    assert damping_sq(np.diag([0.04, 0.03, eps**2]), lam, eps) == 0.0
    # sigma_min = eps / 2: lambda^2 = (1 - 1/4) lambda_max^2
    assert damping_sq(np.diag([0.04, 0.03, (eps / 2) ** 2]), lam, eps) == pytest.approx(
        0.75 * lam**2
    )
    assert damping_sq(np.diag([0.04, 0.03, 0.0]), lam, eps) == pytest.approx(lam**2)


def test_undamped_solution_is_the_moore_penrose_pseudo_inverse() -> None:
    rng = np.random.default_rng(RNG_SEED + 1)
    for _ in range(50):
        J = rng.normal(scale=0.2, size=(3, 7))
        xdot = rng.normal(size=3)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.05:
            continue  # keep the damping off
        qd = _qd(J, xdot, 0.01, 0.02)
        assert qd == pytest.approx(np.linalg.pinv(J) @ xdot, abs=1e-12)


def test_damped_solution_matches_the_svd_formula() -> None:
    rng = np.random.default_rng(RNG_SEED + 2)
    U, _, Vt = np.linalg.svd(rng.normal(size=(3, 7)))
    s = np.array([0.3, 0.1, 0.005])  # sigma_min below epsilon: damping active
    J = U @ np.diag(s) @ Vt[:3]
    xdot = rng.normal(size=3)
    eps, lam_max = 0.02, 0.01
    lam_sq = (1 - (s[-1] / eps) ** 2) * lam_max**2
    ref = Vt[:3].T @ ((s / (s**2 + lam_sq)) * (U.T @ xdot))  # sum sigma/(sigma^2+l^2) v u^T
    out = np.empty(7)
    assert pinv_velocity(J, xdot, lam_max, eps, dls_scratch(), out) == pytest.approx(
        lam_sq, rel=1e-9
    )
    assert out == pytest.approx(ref, rel=1e-9, abs=1e-12)
    # and it stays bounded at an exact singularity: |qd| <= |xdot| / (2 lambda_max)
    J[:, :] = U @ np.diag([0.3, 0.1, 0.0]) @ Vt[:3]
    qd = _qd(J, xdot, lam_max, eps)
    assert np.all(np.isfinite(qd)) and np.linalg.norm(qd) <= np.linalg.norm(xdot) / (2 * lam_max)
