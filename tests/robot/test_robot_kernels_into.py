"""The allocation-free kernels a compiled tick calls agree exactly with their plain forms."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from bimanual.robot import Arm, arm_data
from bimanual.robot import dynamics as dyn
from bimanual.robot import kinematics as kin


@pytest.mark.parametrize("seed", range(5))
def test_jacobian_gives_the_jacobian_and_the_fk_pose(
    arms: dict[str, Arm], random_state: Callable[[Arm, int], tuple[np.ndarray, ...]], seed: int
) -> None:
    arm = arms["right"]
    q = random_state(arm, seed)[0]
    T, J = np.empty((3, 4)), np.empty((6, 7))
    kin.jacobian(arm.model, q, T, J)
    # Bit for bit: the tick's traces must not change when it shares one pass for both.
    np.testing.assert_array_equal(J, arm.jacobian(q))
    np.testing.assert_array_equal(T, arm.fk(q)[:3])


def test_results_of_successive_calls_do_not_share_memory(arms: dict[str, Arm]) -> None:
    """A kernel compiled without reference counting must not hand its array back to numba.

    (It did once: ``fk`` returned what ``fk_into`` returned, freed on return, so a second
    ``fk`` overwrote the first pose.)
    """
    arm = arms["left"]
    q1, q2 = np.zeros(7), np.full(7, 0.3)
    T1 = arm.fk(q1)
    T2 = arm.fk(q2)
    np.testing.assert_array_equal(T1, arm.fk(q1))
    assert not np.array_equal(T1, T2)
    g1 = arm.gravity(q1)
    g2 = arm.gravity(q2)
    np.testing.assert_array_equal(g1, arm.gravity(q1))
    assert not np.array_equal(g1, g2)
    z = np.zeros(7)
    t1 = arm.inverse_dynamics(q1, z, z, np.zeros(3))
    arm.inverse_dynamics(q2, z, z, np.zeros(3))
    np.testing.assert_array_equal(t1, g1)


@pytest.mark.parametrize("seed", range(5))
def test_prepared_dynamics_match_the_plain_kernels(
    arms: dict[str, Arm], random_state: Callable[[Arm, int], tuple[np.ndarray, ...]], seed: int
) -> None:
    arm = arms["left"]
    q, dq, ddq, f = random_state(arm, seed)
    data = arm_data()
    dyn.prepare(arm.model, data, q)
    tau, M = np.empty(7), np.empty((7, 7))
    dyn.rnea(arm.model, data, dq, ddq, f, tau)
    dyn.mass_matrix(arm.model, data, M)
    np.testing.assert_array_equal(tau, arm.inverse_dynamics(q, dq, ddq, f))
    np.testing.assert_array_equal(M, arm.mass_matrix(q))
