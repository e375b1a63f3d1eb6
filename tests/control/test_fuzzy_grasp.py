"""fuzzy-grasp: its scheduled scales against the rule bases (their Python evaluation and their
output range), its reduction to grasp-impedance at a fixed output, and its bad input."""

from __future__ import annotations

import numpy as np
import pytest

from bimanual.control import fuzzy_grasp, grasp
from bimanual.control import view as slots
from bimanual.control.model_terms import cartesian_terms
from bimanual.control.view import fill_view
from bimanual.errors import InputError
from bimanual.fuzzy.output_range import output_range
from bimanual.fuzzy.scheduler import load_rule_base
from bimanual.robot.kinematics import hand_jacobian_at
from bimanual.robot.model import arm_data
from bimanual.scenario.loading import Scenario
from bimanual.sim.run import tick_inputs

RANGE_TOL = 1e-9  # the output range is a numerical search (grid + Nelder-Mead)


def _fuzzy(paper: Scenario, **overrides: object) -> Scenario:
    return paper.with_overrides({"controller.name": "fuzzy-grasp", **overrides})


def _box(kappa: tuple[float, float], delta: tuple[float, float]) -> dict[str, float]:
    t = "controller.fuzzy_grasp."
    return {t + "stiffness_scale_min": kappa[0], t + "stiffness_scale_max": kappa[1],
            t + "damping_scale_min": delta[0], t + "damping_scale_max": delta[1]}  # fmt: skip


@pytest.fixture(scope="module")
def model_q0(paper: Scenario):
    prep = tick_inputs(_fuzzy(paper))
    return prep.params.follower, np.array(prep.state.q_f, dtype=np.float64)


def _view(model, q, dq, leader_offset, target_offset):
    """The law's view at ``q``: the leader and the target offset from the hand."""
    data = arm_data()
    hand, J = np.zeros(3), np.zeros((3, 7))
    hand_jacobian_at(model, data, q, hand, J)
    view = np.zeros(slots.SIZE)
    z7 = np.zeros(7)
    leader = hand + leader_offset  # TARGET = leader + offset = hand + target_offset
    offset = target_offset - leader_offset
    fill_view(view, q, dq, q, z7, z7, hand, J, np.zeros(3), leader, offset, np.zeros(3))
    cartesian_terms(model, data, q, view, np.zeros(7))
    return view


def _views(model, q0, n: int):
    """``n`` views around ``q0``: joint offsets and velocities, targets from 0 to 2 cm off."""
    rng = np.random.default_rng(11)
    for k in range(n):
        size = 10.0 ** rng.uniform(-4, -1)
        q = q0 + size * rng.normal(size=7)
        dq = size * 10.0 * rng.normal(size=7)
        target = 0.02 * rng.uniform() ** 2 * rng.normal(size=3)
        yield _view(model, q, dq, np.array([0.0, -0.1, 0.0]), target), k


def _call(law, params, memory, view):
    z7 = np.zeros(7)
    kp, kd, tau = np.zeros(7), np.zeros(7), np.zeros(7)
    law(params, memory, z7, z7, view, 0.001, kp, kd, tau)
    return tau


def test_the_scales_are_the_rule_bases_outputs_within_their_range(
    paper: Scenario, model_q0
) -> None:
    """kappa = kappa_min + (kappa_max - kappa_min) y_p(x_e, x_de), y_p by the rule base's own
    Python evaluation on the saturated inputs; and inside [y_min, y_max] of output_range."""
    model, q0 = model_q0
    scenario = _fuzzy(paper)
    table = scenario.config.controller.table("fuzzy_grasp")
    dkp = load_rule_base(table.dkp_fis, table.defuzz)
    dkd = load_rule_base(table.dkd_fis, table.defuzz)
    rp, rd = output_range(dkp), output_range(dkd)
    k_lo, k_hi = table.stiffness_scale_min, table.stiffness_scale_max
    d_lo, d_hi = table.damping_scale_min, table.damping_scale_max
    e_scale = np.array([table.position_e_scale_m, table.orientation_e_scale_rad])
    de_scale = np.array([table.position_de_scale_m_per_s, table.orientation_de_scale_rad_per_s])
    law = fuzzy_grasp.CONTROLLER.compiled_law()
    seen = []
    for view, _ in _views(model, q0, 40):
        memory = np.zeros(fuzzy_grasp.CONTROLLER.memory_size)
        _call(law, scenario.law_params, memory, view)
        x = memory[fuzzy_grasp._IN : fuzzy_grasp._IN + 4]
        kappa = memory[fuzzy_grasp._OUT : fuzzy_grasp._OUT + 2]
        delta = memory[fuzzy_grasp._OUT + 2 : fuzzy_grasp._OUT + 4]
        # the inputs are the errors' norms the grasp law computed
        assert x[0] == pytest.approx(np.linalg.norm(memory[grasp.EX : grasp.EX + 3]))
        assert x[1] == pytest.approx(np.linalg.norm(memory[grasp.EO : grasp.EO + 3]))
        points = np.column_stack(
            [np.minimum(x[:2] / e_scale, 1.0), np.minimum(x[2:] / de_scale, 1.0)]
        )
        y_p, y_d = dkp.evaluate(points)[:, 0], dkd.evaluate(points)[:, 0]
        np.testing.assert_allclose(kappa, k_lo + (k_hi - k_lo) * y_p, rtol=1e-9)
        np.testing.assert_allclose(delta, d_lo + (d_hi - d_lo) * y_d, rtol=1e-9)
        assert np.all(kappa >= k_lo + (k_hi - k_lo) * rp.y_min - RANGE_TOL)
        assert np.all(kappa <= k_lo + (k_hi - k_lo) * rp.y_max + RANGE_TOL)
        assert np.all(delta >= d_lo + (d_hi - d_lo) * rd.y_min - RANGE_TOL)
        assert np.all(delta <= d_lo + (d_hi - d_lo) * rd.y_max + RANGE_TOL)
        seen.append(np.concatenate([kappa, delta]))
    seen_a = np.array(seen)
    assert np.ptp(seen_a, axis=0).min() > 0.05  # the errors spanned the rules: the scales moved


def test_a_fixed_output_is_grasp_impedance_with_scaled_loops(paper: Scenario, model_q0) -> None:
    """kappa = delta = 1 (the neutral point): grasp-impedance's torque bit for bit. kappa =
    1.44, delta = 1.5: grasp-impedance with every bandwidth x 1.2 and zeta x 1.5 / 1.2."""
    model, q0 = model_q0
    fuzzy_law = fuzzy_grasp.CONTROLLER.compiled_law()
    grasp_law = grasp.CONTROLLER.compiled_law()
    g = paper.config.controller.table("grasp")
    faster = {f"controller.grasp.{k}": 1.2 * getattr(g, k) for k in grasp.BANDWIDTHS}
    faster["controller.grasp.damping_ratio"] = g.damping_ratio * 1.5 / 1.2
    pairs = (
        (_fuzzy(paper, **_box((1.0, 1.0), (1.0, 1.0))), _fuzzy(paper), 0.0),
        (_fuzzy(paper, **_box((1.44, 1.44), (1.5, 1.5))), _fuzzy(paper, **faster), 1e-12),
    )
    for fixed, same, rtol in pairs:
        for view, _ in _views(model, q0, 8):
            m_f = np.zeros(fuzzy_grasp.CONTROLLER.memory_size)
            m_g = np.zeros(grasp.CONTROLLER.memory_size)
            for _tick in range(3):  # the latch and the force integral carried over
                tau_f = _call(fuzzy_law, fixed.law_params, m_f, view)
                params = same.law_params[: grasp.N_PARAMS]
                tau_g = _call(grasp_law, params, m_g, view)
                if rtol == 0.0:
                    assert np.array_equal(tau_f, tau_g)
                else:
                    np.testing.assert_allclose(tau_f, tau_g, rtol=rtol, atol=1e-12)
            assert np.linalg.norm(tau_g) > 0.0


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("position_e_scale_m", -1e-3, "fuzzy_grasp.position_e_scale_m"),
        ("orientation_de_scale_rad_per_s", float("nan"), "orientation_de_scale_rad_per_s"),
        ("stiffness_scale_min", 0.0, "fuzzy_grasp.stiffness_scale_min"),
        ("damping_scale_max", float("inf"), "fuzzy_grasp.damping_scale_max"),
        ("stiffness_scale_min", 3.0, "fuzzy_grasp.stiffness_scale_max.*below"),
        ("dkp_fis", "no_such_rules", "fuzzy_grasp.dkp_fis"),
        ("stiffness_scale_max", 40.0, r"fuzzy_grasp.stiffness_scale_max.*phase margin"),
        ("damping_scale_max", 60.0, r"fuzzy_grasp.damping_scale_max.*phase margin"),
        ("damping_scale_min", 0.3, r"fuzzy_grasp.damping_scale_min.*phase margin"),
    ],
)
def test_bad_fuzzy_grasp_values_are_refused_naming_the_key(
    paper: Scenario, key: str, value: object, match: str
) -> None:
    with pytest.raises(InputError, match=match):
        _fuzzy(paper, **{f"controller.fuzzy_grasp.{key}": value})
