"""grasp-impedance: its orientation error, Jacobians, null space and stiffness, on references.

References: scipy's ``Rotation`` (the rotation vector of the log map), finite differences of
the follower's forward kinematics (``ArmModel`` through numpy), numpy's inverses of the model's
``M`` and of :math:`J M^{-1} J^T` (the null space's property through the dynamics, and the
stiffness the law's set bandwidths give), and the static balance of the hand under a known
unmodelled load (a payload's weight across the line, a centre-of-mass offset's moment).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bimanual.control import grasp
from bimanual.control import view as slots
from bimanual.control.model_terms import cartesian_terms
from bimanual.control.view import fill_view
from bimanual.errors import InputError
from bimanual.robot.kinematics import fk, hand_jacobian_at
from bimanual.robot.model import arm_data
from bimanual.scenario.loading import Scenario
from bimanual.sim.run import tick_inputs

FD_STEP = 1e-6  # [rad] central differences
JAC_TOL = 1e-7  # absolute, on entries of order 1
STIFFNESS_TOL = 0.02  # relative, of a first-order push of 0.1 mm


def _grasp(paper: Scenario, **overrides: object) -> Scenario:
    return paper.with_overrides({"controller.name": "grasp-impedance", **overrides})


def _rotation(model, q: np.ndarray) -> np.ndarray:
    T = np.zeros((4, 4))
    fk(model, np.ascontiguousarray(q, dtype=np.float64), T)
    return T[:3, :3].copy()


def _view(model, q, dq=None, leader=None, force=None):
    """The law's view at ``q``: the hand, both Jacobians, M; target at the hand."""
    data = arm_data()
    hand, J = np.zeros(3), np.zeros((3, 7))
    hand_jacobian_at(model, data, q, hand, J)
    view = np.zeros(slots.SIZE)
    z7 = np.zeros(7)
    dq = z7 if dq is None else dq
    leader = hand + np.array([0.0, -0.1, 0.0]) if leader is None else leader
    force = np.zeros(3) if force is None else force
    fill_view(view, q, dq, q, z7, z7, hand, J, force, leader, hand - leader, np.zeros(3))
    cartesian_terms(model, data, q, view, np.zeros(7))
    return view, hand


def _jacobian6(view: np.ndarray) -> np.ndarray:
    J = np.zeros((6, 7))
    J[:3] = view[slots.JAC : slots.JAC + 21].reshape(3, 7)
    J[3:] = view[slots.JAC_W : slots.JAC_W + 21].reshape(3, 7)
    return J


@pytest.fixture(scope="module")
def model_q0(paper: Scenario):
    prep = tick_inputs(_grasp(paper))
    return prep.params.follower, np.array(prep.state.q_f, dtype=np.float64)


def test_rotation_log_is_scipys_rotation_vector() -> None:
    rng = np.random.default_rng(5)
    for angle in (1e-9, 1e-5, 0.3, 1.5, 3.0):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = Rotation.from_rotvec(angle * axis).as_matrix()
        e = np.zeros(3)
        theta = grasp.rotation_log(np.ascontiguousarray(R), e)
        ref = Rotation.from_matrix(R).as_rotvec()
        assert np.allclose(e, ref, rtol=1e-9, atol=1e-15), (angle, e, ref)
        assert theta == pytest.approx(angle, rel=1e-6, abs=1e-12)


def test_angular_jacobian_is_the_finite_difference_of_the_hands_rotation(model_q0) -> None:
    model, q0 = model_q0
    view, _ = _view(model, q0)
    J_w = view[slots.JAC_W : slots.JAC_W + 21].reshape(3, 7)
    R0 = _rotation(model, q0)
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = FD_STEP
        Rp, Rm = _rotation(model, q0 + dq), _rotation(model, q0 - dq)
        omega = Rotation.from_matrix(Rp @ Rm.T).as_rotvec() / (2 * FD_STEP)  # world frame
        assert np.allclose(J_w[:, j], omega, atol=JAC_TOL), (j, J_w[:, j], omega)
    assert np.allclose(view[slots.ROT : slots.ROT + 9].reshape(3, 3), R0, atol=1e-14)


def test_orientation_errors_jacobian_is_its_finite_difference(model_q0) -> None:
    """de_o/dq = -J_r^-1(e_o) J_w against scipy's log of R_d R(q)^T, R_d 0.4 rad away."""
    model, q0 = model_q0
    R_d = Rotation.from_rotvec([0.2, -0.3, 0.1]).as_matrix() @ _rotation(model, q0)
    view, _ = _view(model, q0)
    e = Rotation.from_matrix(R_d @ _rotation(model, q0).T).as_rotvec()
    Ji = np.zeros((3, 3))
    grasp.right_jacobian_inverse(e, Ji)
    analytic = -Ji @ view[slots.JAC_W : slots.JAC_W + 21].reshape(3, 7)
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = FD_STEP
        ep = Rotation.from_matrix(R_d @ _rotation(model, q0 + dq).T).as_rotvec()
        em = Rotation.from_matrix(R_d @ _rotation(model, q0 - dq).T).as_rotvec()
        assert np.allclose(analytic[:, j], (ep - em) / (2 * FD_STEP), atol=JAC_TOL), j


def _law(paper: Scenario, view: np.ndarray, memory: np.ndarray, e=None) -> np.ndarray:
    scenario = _grasp(paper)
    params = scenario.law_params
    z7 = np.zeros(7)
    kp, kd, tau = np.zeros(7), np.zeros(7), np.zeros(7)
    e = z7 if e is None else e
    grasp.grasp_law(params, memory, e, z7, view, 0.001, kp, kd, tau)
    return tau


def test_posture_task_gives_the_hand_no_acceleration(paper: Scenario, model_q0) -> None:
    """J M^-1 N^T tau_0 = 0: the posture torque moves the arm in the 6-D task's null space."""
    model, q0 = model_q0
    view, _ = _view(model, q0)
    memory = np.zeros(grasp.CONTROLLER.memory_size)
    base = _law(paper, view, memory.copy())
    e = np.array([0.05, -0.04, 0.03, 0.06, -0.05, 0.04, 0.02])
    posture = _law(paper, view, memory.copy(), e) - base
    M = view[slots.MASS : slots.MASS + 49].reshape(7, 7)
    J = _jacobian6(view)
    tau0 = np.array(paper.config.controller.table("grasp").nullspace_stiffness_nm_per_rad) * e
    assert np.linalg.norm(posture) > 0.1 * np.linalg.norm(tau0)  # it does act
    hand_acc = J @ np.linalg.solve(M, posture)
    # 1e-7: the projector inverts J M^-1 J^T + eps I, eps = 1e-9 of its mean diagonal
    assert np.linalg.norm(hand_acc) < 1e-7 * np.linalg.norm(np.linalg.solve(M, posture))


def test_static_stiffness_is_the_set_bandwidth_on_the_task_inertia(
    paper: Scenario, model_q0
) -> None:
    """A 0.1 mm push along and across the line: the wrench's change is -K dx, with
    K_v = w_a^2 (u^T L u) u u^T + w_c^2 P L P and L = (J_v M^-1 J_v^T)^-1 by numpy."""
    model, q0 = model_q0
    view0, hand = _view(model, q0)
    leader = hand + 0.1 * _rotation(model, q0)[:, 2]  # the palm faces the leader: e_o = 0
    u = (leader - hand) / np.linalg.norm(leader - hand)
    squeeze = -paper.config.controller.table("grasp").squeeze_force_n * u  # f_n = F_s: no integral
    view0, hand = _view(model, q0, leader=leader, force=squeeze)
    J = _jacobian6(view0)
    M = view0[slots.MASS : slots.MASS + 49].reshape(7, 7)
    A = J @ np.linalg.solve(M, J.T)
    P = np.eye(3) - np.outer(u, u)
    params = _grasp(paper).law_params
    w_a, w_c = params[0], params[1]
    L = np.linalg.inv(A[:3, :3])
    K = w_a**2 * (u @ L @ u) * np.outer(u, u) + w_c**2 * P @ L @ P
    memory = np.zeros(grasp.CONTROLLER.memory_size)
    tau_base = _law(paper, view0, memory)
    across = np.cross(u, [0.0, 0.0, 1.0])
    for direction in (u, across / np.linalg.norm(across)):
        dx = 1e-4 * direction
        dq = np.linalg.pinv(J) @ np.concatenate([dx, np.zeros(3)])
        view, _ = _view(model, q0 + dq, leader=leader, force=squeeze)
        view[slots.TARGET : slots.TARGET + 3] = view0[slots.TARGET : slots.TARGET + 3]
        tau = _law(paper, view, memory.copy())
        dW = np.linalg.pinv(_jacobian6(view).T) @ tau - np.linalg.pinv(J.T) @ tau_base
        expected = -K @ dx
        assert np.linalg.norm(dW[:3] - expected) < STIFFNESS_TOL * np.linalg.norm(expected), (
            dW[:3],
            expected,
        )


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("bandwidth_across_rad_per_s", -1.0),
        ("bandwidth_tilt_rad_per_s", float("nan")),
        ("squeeze_force_n", -3.0),
        ("force_integral_gain_per_s", float("inf")),
        ("damping_ratio", 0.2),  # too little damping for 45 deg at any bandwidth
        ("damping_ratio", 50.0),  # the delayed damping costs the margin
    ],
)
def test_bad_grasp_values_are_refused_naming_the_key(
    paper: Scenario, key: str, value: float
) -> None:
    with pytest.raises(InputError, match=rf"grasp\.{key}"):
        _grasp(paper, **{f"controller.grasp.{key}": value})


def test_a_bandwidth_beyond_the_delay_rule_is_refused(paper: Scenario) -> None:
    """On the paper's 1 ms, 1000 rad/s (sqrt 2 x, the coupling's bound) at zeta 1: refused."""
    with pytest.raises(InputError, match=r"grasp\.bandwidth_twist_rad_per_s.*phase margin"):
        _grasp(paper, **{"controller.grasp.bandwidth_twist_rad_per_s": 1000.0})
    assert np.degrees(grasp.phase_margin(18.85, 1.0, 0.013)) == pytest.approx(47.4, abs=0.1)


SETTLE_S = 4.0  # [s] the 3 Hz loops settle in well under a second; the force integral in ~1 s
CLOSED_LOOP_TOL = 0.03  # relative, of the known load's component (its linearisation and the
# force loop's residual along the line, which the across and rotational checks leave out)


def _settled(paper: Scenario, **overrides: object):
    from closed_loop import run_from

    scenario = _grasp(paper, **{"time.duration_s": SETTLE_S, **overrides})
    rec = run_from(scenario)
    assert rec["t"][-1, 0] == pytest.approx(SETTLE_S)  # the ball held throughout
    return scenario, rec


def _inertia_at(model, q, leader):
    """The hand's apparent inertias (J_v M^-1 J_v^T)^-1 and (J_w M^-1 J_w^T)^-1 at ``q``."""
    view, hand = _view(model, q, leader=leader)
    J = _jacobian6(view)
    M = view[slots.MASS : slots.MASS + 49].reshape(7, 7)
    A = J @ np.linalg.solve(M, J.T)
    B = np.zeros((6, 6))
    B[:3, :3], B[3:, 3:] = np.linalg.inv(A[:3, :3]), np.linalg.inv(A[3:, 3:])
    return B, hand


def test_closed_loop_stiffness_across_the_line_under_a_weight(paper: Scenario, model_q0) -> None:
    """An unmodelled 0.2 kg at the hand: P K_v (x_d - x) = P m g, K_v = w_c^2 P Lambda_v P
    (the reference's M qdd_d is zero at rest)."""
    model, _ = model_q0
    mass = 0.2
    scenario, rec = _settled(paper, **{"follower.plant.payload_kg": mass})
    q, leader = rec["q_f"][-1], rec["hand_l"][-1]
    Lam, x = _inertia_at(model, q, leader)
    u = (leader - x) / np.linalg.norm(leader - x)
    P = np.eye(3) - np.outer(u, u)
    w_c = scenario.law_params[1]
    target = leader + (rec["hand_f"][0] - rec["hand_l"][0])
    restoring = w_c**2 * P @ Lam[:3, :3] @ P @ (target - x)
    expected = P @ np.array([0.0, 0.0, mass * 9.81])
    error = np.linalg.norm(restoring - expected) / np.linalg.norm(expected)
    assert error < CLOSED_LOOP_TOL, f"{error:.2%}; sag {1e3 * (target - x)} mm"


def _facing_error(model, q0, q, hand_l, hand_f) -> np.ndarray:
    """e_o = log(R_d R^T) by scipy, R_d the law's target rebuilt from R(q0) and the line."""
    R0, R = _rotation(model, q0), _rotation(model, q)
    u0 = hand_l[0] - hand_f[0]
    sigma = 1.0 if R0[:, 2] @ u0 >= 0 else -1.0
    u = (hand_l[-1] - hand_f[-1]) / np.linalg.norm(hand_l[-1] - hand_f[-1])
    nu0 = sigma * R0[:, 2]
    axis = np.cross(nu0, u)
    turn = Rotation.from_rotvec(
        axis / np.linalg.norm(axis) * np.arctan2(np.linalg.norm(axis), nu0 @ u)
    )
    return Rotation.from_matrix(turn.as_matrix() @ R0 @ R.T).as_rotvec()


@pytest.mark.parametrize("about", ["line", "across"])
def test_closed_loop_rotational_stiffness_under_a_known_moment(
    paper: Scenario, model_q0, about: str
) -> None:
    """The hand link's centre of mass 1 cm off the model's: a moment r x m_7 g at the hand,
    which J_r^-T(e_o) K_w e_o balances (K_w = w_w^2 (u^T L_w u) u u^T + w_t^2 P L_w P)."""
    model, q0 = model_q0
    R0 = _rotation(model, q0)
    _, hand0 = _view(model, q0)
    prep = tick_inputs(_grasp(paper))
    u0 = prep.state.hand_l - hand0
    u0 /= np.linalg.norm(u0)
    down = np.array([0.0, 0.0, -1.0])
    side = np.cross(u0, down) / np.linalg.norm(np.cross(u0, down))  # horizontal, across u
    # r along the line: r x g turns the palm off it (tilt); r across: about it (twist)
    r_world = 0.01 * (u0 if about == "across" else side)
    offsets = [[0.0, 0.0, 0.0]] * 6 + [list(R0.T @ r_world)]
    scenario, rec = _settled(paper, **{"follower.plant.com_offset_m": offsets})
    m7 = float(prep.params.plant.mass[-1])
    q = rec["q_f"][-1]
    R = _rotation(model, q)
    weight = m7 * 9.81 * down
    moment = np.cross(R @ (R0.T @ r_world), weight)
    Lam, x = _inertia_at(model, q, rec["hand_l"][-1])
    u = (rec["hand_l"][-1] - x) / np.linalg.norm(rec["hand_l"][-1] - x)
    P = np.eye(3) - np.outer(u, u)
    p = scenario.law_params
    Lw = Lam[3:, 3:]
    K = p[3] ** 2 * (u @ Lw @ u) * np.outer(u, u) + p[2] ** 2 * P @ Lw @ P
    e = _facing_error(model, q0, q, rec["hand_l"], rec["hand_f"])
    Ji = np.zeros((3, 3))
    grasp.right_jacobian_inverse(e, Ji)
    restoring = Ji.T @ K @ e
    error = np.linalg.norm(restoring + moment) / np.linalg.norm(moment)
    assert error < CLOSED_LOOP_TOL, f"{error:.2%}: {restoring} vs {-moment}, e_o {e}"
