"""The allocation-free kernels a compiled tick calls agree exactly with their plain forms."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from bimanual.robot import Arm
from bimanual.robot import dynamics as dyn
from bimanual.robot import kinematics as kin


@pytest.mark.parametrize("seed", range(5))
def test_jacobian_hand_into_gives_the_jacobian_and_the_fk_pose(
    arms: dict[str, Arm], random_state: Callable[[Arm, int], tuple[np.ndarray, ...]], seed: int
) -> None:
    arm = arms["right"]
    q = random_state(arm, seed)[0]
    T, J = np.empty((3, 4)), np.empty((6, 7))
    kin.jacobian_hand_into(arm.model, q, T, J)
    # Bit for bit: the tick's traces must not change when it shares one pass for both.
    np.testing.assert_array_equal(J, kin.jacobian(arm.model, q))
    np.testing.assert_array_equal(T, kin.fk(arm.model, q)[:3])


def test_results_of_successive_calls_do_not_share_memory(arms: dict[str, Arm]) -> None:
    """A kernel compiled without reference counting must not hand its array back to numba.

    (It did once: ``fk`` returned what ``fk_into`` returned, freed on return, so a second
    ``fk`` overwrote the first pose.)
    """
    arm = arms["left"]
    q1, q2 = np.zeros(7), np.full(7, 0.3)
    T1 = kin.fk(arm.model, q1)
    T2 = kin.fk(arm.model, q2)
    np.testing.assert_array_equal(T1, kin.fk(arm.model, q1))
    assert not np.array_equal(T1, T2)
    g1 = dyn.gravity(arm.model, q1)
    g2 = dyn.gravity(arm.model, q2)
    np.testing.assert_array_equal(g1, dyn.gravity(arm.model, q1))
    assert not np.array_equal(g1, g2)
    z = np.zeros(7)
    t1 = dyn.inverse_dynamics(arm.model, q1, z, z, np.zeros(3))
    dyn.inverse_dynamics(arm.model, q2, z, z, np.zeros(3))
    np.testing.assert_array_equal(t1, g1)


@pytest.mark.parametrize("seed", range(5))
def test_prepared_dynamics_match_the_plain_kernels(
    arms: dict[str, Arm], random_state: Callable[[Arm, int], tuple[np.ndarray, ...]], seed: int
) -> None:
    arm = arms["left"]
    q, dq, ddq, f = random_state(arm, seed)
    work = np.empty(dyn.work_size())
    dyn.prepare_state_into(arm.model, q, work)
    tau, M = np.empty(7), np.empty((7, 7))
    dyn.inverse_dynamics_prepared(arm.model, dq, ddq, f, work, tau)
    dyn.mass_matrix_prepared(arm.model, work, M)
    np.testing.assert_array_equal(tau, dyn.inverse_dynamics(arm.model, q, dq, ddq, f))
    np.testing.assert_array_equal(M, dyn.mass_matrix(arm.model, q))
