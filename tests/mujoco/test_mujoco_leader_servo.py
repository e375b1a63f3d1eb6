"""The leader's joint servo in MuJoCo: stable on the arm's coupled inertia, so a human operator's
run completes.

With gains on the inertia matrix's diagonal alone, the leader's velocity feedback held over a
1 ms tick had :math:`h\\,\\lambda_{max}(M^{-1} K_d) = 1.86` at the initial pose, against the
stability limit 2, and every human operator's run ended ``diverged`` after 1-2 s (human-1 with
pd-ff at 1.19 s on configs/paper.toml), the leader ringing at half the tick rate.
"""

from __future__ import annotations

import numpy as np

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.backends.mujoco.controllers import LeaderServo
from bimanual.experiments.comparison import operator_source
from bimanual.scenario.loading import Scenario
from bimanual.tick.step import signal_slices

_COLS = signal_slices()


def test_the_servo_is_critically_damped_in_every_joint_mode_at_the_initial_pose(
    paper: Scenario, engine: MujocoTable
) -> None:
    # Kp = w^2 M(q0), Kd = 2 w M(q0): M(q0)^-1 Kd = 2 w I and M(q0)^-1 Kp = w^2 I, so each
    # mode's held velocity feedback has h * 2 w = 2 pi * 10 Hz * 2 * 1 ms = 0.126 (limit 2)
    servo = LeaderServo(paper, engine.leader.servo_hz, np.full(7, 1e3))
    inertia = paper.leader.mass_matrix(paper.q0_leader)
    w = 2.0 * np.pi * engine.leader.servo_hz
    damping = np.linalg.solve(inertia, servo.kd)
    stiffness = np.linalg.solve(inertia, servo.kp)
    np.testing.assert_allclose(damping, 2.0 * w * np.eye(7), atol=1e-9 * w)
    np.testing.assert_allclose(stiffness, w * w * np.eye(7), atol=1e-9 * w * w)
    assert paper.dt * np.max(np.abs(np.linalg.eigvals(damping))) < 0.13


def test_a_human_operators_run_completes_on_mujoco(paper: Scenario, engine: MujocoTable) -> None:
    scenario = paper.with_overrides({"time.duration_s": 3.0, "controller.name": "pd-ff"})
    result = simulate_engine(scenario, engine, operator_source(scenario, "human-1"))
    assert result.outcome == "completed", result.events
    assert len(result.data) == scenario.n_ticks + 1
    # the leader follows its smooth command: no joint near the speed limit (<= 0.6 rad/s in
    # the command; the old servo rang past 20 rad/s)
    dq_l = result.data[:, _COLS["dq_l"]]
    assert np.max(np.abs(dq_l)) < 1.5
