"""Dynamics against Pinocchio models built from the same parameter tables, and identities.

Pinocchio (CRBA, RNEA, ABA, its Coriolis matrix) is an independent implementation; our
kernels are Newton-Euler over scalars and composite rigid bodies in the root frame.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest
from robot_reference import hand_force, pinocchio_from_tables, relative_error

from bimanual.robot import Arm, icub_arm
from bimanual.robot import dynamics as dyn
from bimanual.robot.model import arm_data

REL_TOL = 1e-9  # the criterion against Pinocchio
N_STATES = 10
FD_STEP = 1e-6  # rad, central differences of M
FD_TOL = 1e-7  # FD error of dM/dq: round-off ~1e-16 * |M| / h ~ 1e-11, truncation ~ h^2

CASES = [(side, version) for side in ("left", "right") for version in ("1", "1.7", "2")]

State = Callable[[Arm, int], tuple[np.ndarray, ...]]


@pytest.fixture(scope="module", params=CASES, ids=[f"{s}-v{v}" for s, v in CASES])
def case(request: pytest.FixtureRequest) -> tuple[Arm, pin.Model, pin.Data, int]:
    arm = icub_arm(*request.param)
    pm, hand = pinocchio_from_tables(arm.model)
    return arm, pm, pm.createData(), hand


def test_mass_matrix_gravity_and_coriolis_match_pinocchio(
    case: tuple[Arm, pin.Model, pin.Data, int], random_state: State
) -> None:
    arm, pm, data, _ = case
    for seed in range(N_STATES):
        q, dq, _, _ = random_state(arm, seed)
        M_ref = pin.crba(pm, data, q)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T  # Pinocchio fills the upper triangle
        assert relative_error(arm.mass_matrix(q), M_ref) <= REL_TOL
        G_ref = pin.computeGeneralizedGravity(pm, data, q)
        assert relative_error(arm.gravity(q), G_ref) <= REL_TOL
        Cdq_ref = pin.rnea(pm, data, q, dq, np.zeros(7)) - G_ref
        C = arm.coriolis_matrix(q, dq)
        assert relative_error(C @ dq, Cdq_ref) <= REL_TOL
        assert relative_error(C, pin.computeCoriolisMatrix(pm, data, q, dq)) <= REL_TOL


def test_inverse_and_forward_dynamics_match_pinocchio(
    case: tuple[Arm, pin.Model, pin.Data, int], random_state: State
) -> None:
    arm, pm, data, hand = case
    for seed in range(N_STATES):
        q, dq, ddq, f = random_state(arm, seed)
        pin.forwardKinematics(pm, data, q)
        fext = hand_force(pm, data, hand, f)
        tau_ref = pin.rnea(pm, data, q, dq, ddq, fext)
        tau = arm.inverse_dynamics(q, dq, ddq, f)
        assert relative_error(tau, tau_ref) <= REL_TOL
        J_v = pin.computeFrameJacobian(pm, data, q, hand, pin.LOCAL_WORLD_ALIGNED)[:3]
        tau_no_force = arm.inverse_dynamics(q, dq, ddq)
        assert relative_error(tau_no_force - J_v.T @ f, tau_ref) <= REL_TOL
        ddq_ref = pin.aba(pm, data, q, dq, tau_ref, fext)
        assert relative_error(arm.forward_dynamics(q, dq, tau_ref, f), ddq_ref) <= REL_TOL


def test_mass_matrix_is_symmetric_positive_definite(
    arms: dict[str, Arm], random_state: State
) -> None:
    for arm in arms.values():
        for seed in range(N_STATES):
            M = arm.mass_matrix(random_state(arm, seed)[0])
            np.testing.assert_array_equal(M, M.T)
            assert np.linalg.eigvalsh(M).min() > 0.0


def _mass_matrix_derivatives(arm: Arm, q: np.ndarray) -> np.ndarray:
    """dM[i, j, k] = dM_ij / dq_k by central differences."""
    dM = np.empty((7, 7, 7))
    for k in range(7):
        step = np.zeros(7)
        step[k] = FD_STEP
        dM[:, :, k] = (arm.mass_matrix(q + step) - arm.mass_matrix(q - step)) / (2 * FD_STEP)
    return dM


def test_coriolis_is_christoffel_and_mdot_minus_2c_is_skew(
    arms: dict[str, Arm], random_state: State
) -> None:
    for arm in arms.values():
        for seed in range(5):
            q, dq, _, _ = random_state(arm, seed)
            dM = _mass_matrix_derivatives(arm, q)
            # Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2
            gamma = 0.5 * (dM + np.einsum("ikj->ijk", dM) - np.einsum("jki->ijk", dM))
            C = arm.coriolis_matrix(q, dq)
            np.testing.assert_allclose(C, gamma @ dq, atol=FD_TOL)
            S = dM @ dq - 2.0 * C  # dM/dt = sum_k dM/dq_k dq_k
            np.testing.assert_allclose(S + S.T, 0.0, atol=FD_TOL)
            # A non-trivial check: the skew part is not zero in general.
            assert np.abs(S).max() > 1e3 * FD_TOL


def test_forward_dynamics_inverts_inverse_dynamics(
    arms: dict[str, Arm], random_state: State
) -> None:
    for arm in arms.values():
        for seed in range(N_STATES):
            q, dq, ddq, f = random_state(arm, seed)
            tau = arm.inverse_dynamics(q, dq, ddq, f)
            np.testing.assert_allclose(
                arm.forward_dynamics(q, dq, tau, f), ddq, rtol=1e-9, atol=1e-9
            )


def test_into_kernels_match_the_allocating_ones(arms: dict[str, Arm], random_state: State) -> None:
    arm = arms["right"]
    q, dq, ddq, f = random_state(arm, 42)
    data = arm_data()
    for field in data:  # the kernels must not read stale scratch values
        field.fill(0.0 if field is data.zero else np.nan)
    tau, ddq_out, M = np.empty(7), np.empty(7), np.empty((7, 7))
    dyn.prepare(arm.model, data, q)
    dyn.rnea(arm.model, data, dq, ddq, f, tau)
    np.testing.assert_array_equal(tau, arm.inverse_dynamics(q, dq, ddq, f))
    dyn.mass_matrix(arm.model, data, M)
    np.testing.assert_array_equal(M, arm.mass_matrix(q))
    assert dyn.forward_dynamics(arm.model, data, dq, tau, f, ddq_out)
    np.testing.assert_allclose(ddq_out, ddq, rtol=1e-9, atol=1e-9)


def _potential_energy(arm: Arm, q: np.ndarray) -> float:
    """U(q) = -sum_i m_i g . p_i, with p_i link i's centre of mass in the root frame."""
    data = arm_data()
    dyn.prepare(arm.model, data, q)
    rot, pos = data.rot, data.pos
    centres = pos[1:] + np.einsum("ijk,ik->ij", rot[1:], arm.model.com)
    return float(-arm.model.mass @ centres @ arm.model.gravity)


def test_gravity_is_the_gradient_of_potential_energy(
    arms: dict[str, Arm], random_state: State
) -> None:
    """G(q) = dU/dq by central differences of the potential energy."""
    for arm in arms.values():
        for seed in range(5):
            q = random_state(arm, seed)[0]
            grad = np.empty(7)
            for k in range(7):
                step = np.zeros(7)
                step[k] = FD_STEP
                grad[k] = (_potential_energy(arm, q + step) - _potential_energy(arm, q - step)) / (
                    2 * FD_STEP
                )
            np.testing.assert_allclose(arm.gravity(q), grad, atol=1e-8)
            assert np.abs(arm.gravity(q)).max() > 0.1  # N m: the shoulder carries the arm
