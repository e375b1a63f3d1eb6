"""The realistic follower's effects, each against a reference worked independently of the tick.

Reflected inertia against the hand-worked sum through the shoulder's coupling; friction
against the closed-form decay of free rotors; the torque loop's step response against its
first-order solution; quantisation and latency exactly; the F/T noise's statistics against
the configured values; the multi-rate schedule against the hand-worked one; convergence in
the plant step; bad values refused with the key named.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bimanual.ball import Ball
from bimanual.robot import icub_arm
from bimanual.robot.drive import friction_torque, joint_friction, reflected_inertia
from bimanual.robot.model import with_armature
from bimanual.scenario.loading import Scenario, load_scenario, scenario_from_mapping
from bimanual.sim.run import simulate, tick_inputs, true_follower
from bimanual.tick.board import board_torque, integrate_torque_error
from bimanual.tick.plant import plant_buffers, rk4_hold_step
from bimanual.tick.sensors import normal
from bimanual.tick.step import tick_scratch

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
REALISTIC = CONFIGS / "icub-realistic.toml"
EFFECTS = ("motors", "friction", "torque_loop", "sensing", "timing")


@pytest.fixture(scope="module")
def realistic() -> Scenario:
    return load_scenario(REALISTIC)


def only(realistic: Scenario, *on: str, **overrides: object) -> Scenario:
    """The realistic scenario with only the effects ``on`` enabled (and ideal model)."""
    changes: dict[str, object] = {f"follower.{e}.enabled": e in on for e in EFFECTS}
    changes["follower.plant.link_mass_scale"] = [1.0] * 7
    changes["follower.plant.com_offset_m"] = [[0.0, 0.0, 0.0]] * 7
    changes.update(overrides)
    return realistic.with_overrides(changes)


def test_reflected_inertia_is_the_hand_worked_sum_through_the_coupling(
    realistic: Scenario,
) -> None:
    """M's diagonal gains J_m N^2 (1 + 2/c^2), J_m N^2 (2/c^2), J_m N^2 / c^2 on the shoulder.

    With the cable coupling K (c = 0.615), T = K^-1 has rows (1, 0, 0), (-1/c, 1/c, 0),
    (-1/c, 1/c, 1/c): worked by hand from matrixM2J. The elbow gets N^2 J_m; the wrist's
    pitch and yaw (K = [[1, 1], [0, 1]], T = [[1, -1], [0, 1]]) N^2 J_m and 2 N^2 J_m.
    """
    motors = realistic.config.follower.motors
    assert motors is not None
    c = 0.615
    d = 100.0**2 * 8.47e-6
    w = 159.0**2 * 1.0e-7
    expected = [
        d * (1 + 2 / c**2),
        d * 2 / c**2,
        d / c**2,
        100.0**2 * 5.15e-6,
        1e4 * 1e-7,
        w,
        2 * w,
    ]
    np.testing.assert_allclose(np.diag(reflected_inertia(motors)), expected, rtol=1e-12)
    # ... and the plant's mass matrix is the links' plus that, at any pose.
    arm = icub_arm("right")
    plant = arm.__class__("right")
    plant.model = with_armature(arm.model, reflected_inertia(motors))
    q = np.deg2rad([-30.0, 20.0, 10.0, 60.0, 10.0, -5.0, 5.0])
    np.testing.assert_allclose(
        plant.mass_matrix(q) - arm.mass_matrix(q), reflected_inertia(motors), atol=1e-15
    )


def _free_rotors(viscous: float, coulomb: float, v0: float, t_end: float) -> np.ndarray:
    """Seven decoupled rotors (no links, no gravity), inertia 0.01, spun at ``v0`` and let go."""
    raw = load_scenario(REALISTIC).raw
    from bimanual.robot.drive import FrictionConfig, MotorsConfig

    motors = MotorsConfig.model_validate(
        {
            **raw["follower"]["motors"],
            "motor_to_joint": np.eye(7).tolist(),
            "gear_ratio": [10.0] * 7,
        }
    )
    friction = FrictionConfig.model_validate(
        {
            **raw["follower"]["friction"],
            "viscous_nm_s_per_rad": [viscous] * 7,
            "coulomb_nm": [coulomb] * 7,
            "velocity_scale_rad_per_s": 1e-3,
        }
    )
    fr = joint_friction(friction, motors)
    arm = icub_arm("right")
    model = with_armature(arm.model, 0.01 * np.eye(7))._replace(
        mass=np.zeros(7), inertia=np.zeros((7, 3, 3)), gravity=np.zeros(3)
    )
    ball = Ball(radius=0.01, stiffness=1.0, damping=0.0, damage_compression=0.005)
    q, v = np.zeros(7), np.full(7, v0)
    far = np.array([10.0, 10.0, 10.0])  # the other hand: no contact
    buf, tau, h = plant_buffers(7), np.zeros(7), 1e-4
    out = [v[0]]
    for _ in range(round(t_end / h)):
        rk4_hold_step(model, ball, q, v, h, 0.0, far, np.zeros(3), tau, fr, buf, False)
        out.append(v[0])
    return np.array(out)


def test_viscous_friction_decays_a_free_rotor_exponentially() -> None:
    """J dv/dt = -N^2 b v: v(t) = v0 exp(-N^2 b t / J), to RK4's accuracy."""
    v = _free_rotors(viscous=2e-4, coulomb=0.0, v0=1.0, t_end=0.5)
    t = np.arange(v.size) * 1e-4
    np.testing.assert_allclose(v, np.exp(-100.0 * 2e-4 * t / 0.01), rtol=1e-9)


def test_coulomb_friction_stops_a_free_rotor_linearly() -> None:
    """J dv/dt = -N c sign(v) while |v| >> v_s: v(t) = v0 - N c t / J (tanh = 1 to 1e-8)."""
    v = _free_rotors(viscous=0.0, coulomb=1e-3, v0=1.0, t_end=1.1)
    t = np.arange(v.size) * 1e-4
    fast = v > 0.02  # 20 v_s: tanh(20) = 1 - 8e-18
    np.testing.assert_allclose(v[fast], 1.0 - 10.0 * 1e-3 * t[fast] / 0.01, atol=1e-9)
    assert abs(v[-1]) < 1e-6  # stopped at t = J v0 / (N c) = 1 s, and held there


def test_friction_torque_is_the_motor_side_law_through_gears_and_coupling(
    realistic: Scenario,
) -> None:
    """tau_f = T^T N (b N T v + c tanh(T v / v_s)), written out with numpy."""
    motors, friction = realistic.config.follower.motors, realistic.config.follower.friction
    assert motors is not None and friction is not None
    fr = joint_friction(friction, motors)
    rng = np.random.default_rng(13)
    T = np.linalg.inv(np.array(motors.motor_to_joint))
    N = np.array(motors.gear_ratio)
    b, c = np.array(friction.viscous_nm_s_per_rad), np.array(friction.coulomb_nm)
    out = np.zeros(7)
    for _ in range(5):
        v = rng.normal(scale=0.2, size=7)
        w = T @ v  # gearbox outputs
        expected = T.T @ (N * (b * N * w + c * np.tanh(w / friction.velocity_scale_rad_per_s)))
        friction_torque(fr, v, out)
        np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-15)


def test_the_torque_loop_s_step_response_is_first_order(realistic: Scenario) -> None:
    """k_ff = 0, an exact estimate each tick: u_k = tau (1 - exp(-2 pi f_tau k dt))."""
    scenario = only(
        realistic,
        "torque_loop",
        **{"follower.torque_loop.feedforward_gain": 0.0, "follower.friction.compensation": False},
    )
    prep = tick_inputs(scenario)
    p, st, s = prep.params, prep.state, tick_scratch()
    step = np.array([1.0, -2.0, 0.5, 0.3, 0.01, -0.02, 0.03])
    st.tau_cmd[:] = step
    f_tau, dt = scenario.config.follower.torque_loop.bandwidth_hz, scenario.dt  # type: ignore[union-attr]
    for k in range(400):
        board_torque(
            p.torque_loop, p.compensation, p.torque_limit, st.tau_cmd, st.torque_integral,
            np.zeros(7), s.fric, s.tau,
        )  # fmt: skip
        np.testing.assert_allclose(
            s.tau, step * (1 - np.exp(-2 * np.pi * f_tau * k * dt)), rtol=1e-12, atol=1e-15
        )
        st.tau_est[:] = s.tau  # the estimate is the torque
        integrate_torque_error(
            p.torque_loop, p.torque_limit, st.tau_cmd, st.tau_est, st.torque_integral
        )
    assert abs(s.tau[0] - 1.0) < 0.01  # 400 ms = 5 time constants at 2 Hz


def test_encoders_quantise_exactly(realistic: Scenario) -> None:
    """q_meas is round(q / q_j) q_j on the absolute encoders, the rotor count / N without one."""
    scenario = only(realistic, "motors", "sensing", **{"time.duration_s": 1.0})
    res = simulate(scenario)
    q, q_meas = res["q_f"], res["q_meas"]
    qj = 2 * np.pi / 4096
    absolute = [0, 1, 2, 3, 5, 6]
    np.testing.assert_array_equal(q_meas[:, absolute], np.floor(q[:, absolute] / qj + 0.5) * qj)
    qm = 2 * np.pi / 2048  # the prosupination's quadrature encoder, 100:1, no coupling
    np.testing.assert_allclose(
        q_meas[:, 4], np.floor(100 * q[:, 4] / qm + 0.5) * qm / 100, atol=1e-15
    )
    assert np.unique(q_meas[:, 3]).size > 3  # the elbow moved through several ticks


def test_the_controller_sees_the_sensed_state_latency_ticks_late(realistic: Scenario) -> None:
    """q_seen after tick k is q_meas of tick k - L, exactly (the controller at every tick)."""
    scenario = only(
        realistic,
        "motors",
        "sensing",
        "timing",
        **{"follower.timing.controller_rate_hz": 1000.0, "follower.timing.state_latency_ms": 3.0,
           "time.duration_s": 0.5},
    )  # fmt: skip
    res = simulate(scenario)
    q_seen, q_meas = res["q_seen"], res["q_meas"]
    L = 3
    np.testing.assert_array_equal(q_seen[1 + L :], q_meas[: -1 - L])
    np.testing.assert_array_equal(q_seen[1 : 1 + L], np.broadcast_to(q_meas[0], (L, 7)))


def test_the_controller_updates_on_its_own_schedule(realistic: Scenario) -> None:
    """At 200 Hz on a 1 kHz tick the torque reference changes at ticks 0, 5, 10, ... only."""
    scenario = only(realistic, "motors", "timing", **{"time.duration_s": 0.5})
    res = simulate(scenario)
    cmd = res["tau_cmd"]
    rows = np.arange(1, len(cmd))  # row r is after tick r - 1
    changed = np.any(cmd[1:] != cmd[:-1], axis=1)
    updates = (rows - 1) % 5 == 0
    assert not changed[~updates].any()  # held between updates
    assert changed[updates].mean() > 0.95  # and renewed at them


def test_f_t_noise_has_the_configured_statistics(realistic: Scenario) -> None:
    """Unfiltered samples: force_meas - force is bias + white noise of the configured std."""
    scenario = only(
        realistic, "motors", "sensing", **{"follower.sensing.ft_filter_hz": 1e6,
                                           "time.duration_s": 10.0}
    )  # fmt: skip
    res = simulate(scenario)
    sampled = slice(10, None, 10)  # rows after ticks 9, 19, ...: the sensor's samples
    residual = (res["force_meas"] - res["force"])[sampled]
    sensing = scenario.config.follower.sensing
    assert sensing is not None
    n = residual.shape[0]
    sigma = sensing.ft_noise_std_n
    np.testing.assert_allclose(
        residual.mean(axis=0), sensing.ft_bias_n, atol=4 * sigma / np.sqrt(n)
    )
    np.testing.assert_allclose(residual.std(axis=0), sigma, rtol=0.1)  # n = 1000: +-2.2% (1 std)


def test_the_noise_generator_is_standard_normal_and_seeded() -> None:
    state = np.array([np.uint64(7)], dtype=np.uint64)
    draws = np.array([normal(state) for _ in range(40_000)])
    assert abs(draws.mean()) < 4 / np.sqrt(draws.size)
    assert abs(draws.std() - 1.0) < 0.02
    again = np.array([np.uint64(7)], dtype=np.uint64)
    assert normal(again) == draws[0]


@pytest.mark.parametrize("controller", ["pd-ff", "fuzzy-pd-ff"])
def test_halving_the_plant_step_changes_the_realistic_trace_by_under_one_percent(
    realistic: Scenario, controller: str
) -> None:
    """Every effect on: the file's 2 RK4 substeps a tick against 4, Fig. 7's error over 4 s."""
    scenario = realistic.with_controller(controller).with_overrides({"time.duration_s": 4.0})
    one = simulate(scenario)
    two = simulate(scenario.with_overrides({"time.plant_substeps": 4}))
    assert one.outcome == two.outcome == "completed"
    d1, d2 = one["distance_error"], two["distance_error"]
    assert np.linalg.norm(d1 - d2) < 0.01 * np.linalg.norm(d1)


def test_the_realistic_plant_is_the_configured_one(realistic: Scenario) -> None:
    """The plant has the drives' inertia and the per-link masses; the controller's model not."""
    plant = true_follower(realistic)
    model = tick_inputs(realistic).params.follower
    nominal = realistic.follower.model.mass
    np.testing.assert_allclose(plant.mass, nominal * [1.05, 0.95, 1.1, 0.9, 1.1, 1.2, 1.2])
    assert np.count_nonzero(plant.armature) > 7 and not model.armature.any()


@pytest.mark.parametrize(
    ("key", "value", "named"),
    [
        ("follower.motors.rotor_inertia_kg_m2", "[-1e-6, 0, 0, 0, 0, 0, 0]", "rotor_inertia_kg_m2"),
        ("follower.timing.state_latency_ms", "2.5", "state_latency_ms"),
        ("follower.timing.controller_rate_hz", "2000.0", "controller_rate_hz"),
        ("follower.sensing.ft_noise_std_n", "-0.1", "ft_noise_std_n"),
        ("follower.timing.controller_rate_hz", "300.0", "controller_rate_hz"),
    ],
)
def test_a_bad_hardware_value_is_one_line_naming_the_key(
    tmp_path: Path, cli: Any, key: str, value: str, named: str
) -> None:
    proc = cli("simulate", "--scenario", str(REALISTIC), "--set", f"{key}={value}",
               "--out", str(tmp_path))  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert named in proc.stderr


def test_the_paper_file_has_every_effect_off(realistic: Scenario) -> None:
    """configs/paper.toml is the ideal plant: no hardware table, so every effect is off."""
    paper = load_scenario(CONFIGS / "paper.toml")
    for effect in EFFECTS:
        assert getattr(paper.config.follower, effect) is None
    params = tick_inputs(paper).params
    assert params.controller_every == 1 and params.latency_ticks == 0 and params.view_exact
    raw = dict(realistic.raw)
    raw["follower"] = {**raw["follower"], "servo": "implicit"}
    with pytest.raises(Exception, match=r"follower\.servo"):
        scenario_from_mapping(raw, "realistic")
