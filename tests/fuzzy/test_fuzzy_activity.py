"""Input and rule activity: the ZO definition and the firing strengths, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
import skfuzzy as skf

from bimanual.errors import InputError
from bimanual.fuzzy import MembershipFunction, read_fis, shipped_fis
from bimanual.fuzzy.activity import (
    activity,
    leaves_zero,
    membership_values,
    rule_firing,
    rule_matrix,
    universe_inputs,
)

DKP = read_fis(shipped_fis("paper_dkp"))
DKD = read_fis(shipped_fis("paper_dkd"))
E_SETS = DKP.inputs[0]


def test_normalisation_is_the_schedulers() -> None:
    x = universe_inputs([[-0.01, 0.04]], [0.02, 0.02], (0.0, 1.0))
    assert x.tolist() == [[0.5, 1.0]]  # |e| / scale, saturated at the top
    assert universe_inputs([[0.01]], [0.02], (2.0, 4.0)).tolist() == [[3.0]]
    with pytest.raises(InputError):
        universe_inputs([[0.0]], [0.0], (0.0, 1.0))


def test_zo_and_s_cross_at_one_sixth() -> None:
    # Gaussians of sigma 0.15 at 0 and 1/3 are equal at x = 1/6: a tie stays in ZO.
    eps = 1e-9
    assert leaves_zero(E_SETS, [0.0, 1 / 6 - eps, 1 / 6 + eps, 0.5, 1.0]).tolist() == [
        False, False, True, True, True,
    ]  # fmt: skip
    # In scale units: |e| > scale / 6 leaves ZO.
    x = universe_inputs([[0.02 / 6 * 0.99], [0.02 / 6 * 1.01]], [0.02], E_SETS.range)
    assert leaves_zero(E_SETS, x).ravel().tolist() == [False, True]


def test_leaves_zero_is_the_zero_sets_loss_to_the_best_other() -> None:
    # The definition over scikit-fuzzy's memberships (seeded values across the universe and
    # beyond it, where the input saturates), on a (ticks, joints) array as the runs give.
    x = np.random.default_rng(7).uniform(-0.3, 1.3, size=(400, 7))
    xs = np.clip(x, *E_SETS.range)
    mu = {mf.name: skf.gaussmf(xs, mf.params[1], mf.params[0]) for mf in E_SETS.sets}
    zero = mu.pop("ZO")
    expected = zero < np.max(np.stack(list(mu.values())), axis=0)
    assert 0.1 < expected.mean() < 0.9  # both outcomes occur
    assert (leaves_zero(E_SETS, x) == expected).all()


def test_memberships_match_scikit_fuzzy() -> None:
    x = np.linspace(-0.2, 1.2, 57)
    assert membership_values(MembershipFunction("g", "gaussmf", (0.15, 0.4)), x) == pytest.approx(
        skf.gaussmf(x, 0.4, 0.15), abs=1e-15
    )
    assert membership_values(MembershipFunction("t", "trimf", (0.0, 0.3, 0.9)), x) == pytest.approx(
        skf.trimf(x, [0.0, 0.3, 0.9]), abs=1e-12
    )
    assert membership_values(
        MembershipFunction("p", "trapmf", (0.1, 0.2, 0.5, 0.9)), x
    ) == pytest.approx(skf.trapmf(x, [0.1, 0.2, 0.5, 0.9]), abs=1e-12)


def test_firing_by_hand() -> None:
    # x_e = 1/3 (S's centre), x_de = 0 (ZO's centre): rule (S, ZO) fires at 1.
    w = rule_firing(DKP, [[1 / 3, 0.0]])[0]
    g = lambda d: math.exp(-(d**2) / (2 * 0.15**2))  # noqa: E731
    by_cell = rule_matrix(DKP, w)
    assert by_cell[1, 0] == pytest.approx(1.0)
    # (ZO, ZO): min(mu_ZO(1/3), mu_ZO(0)) = g(1/3); (M, S): min(g(1/3), g(1/3)).
    assert by_cell[0, 0] == pytest.approx(g(1 / 3))
    assert by_cell[2, 1] == pytest.approx(g(1 / 3))
    assert by_cell[3, 3] == pytest.approx(min(g(2 / 3), g(1.0)))


def test_activity_counts_ticks_and_sums_firing() -> None:
    # Two joints, three ticks, scale 1: joint 0 always at 0 (ZO), joint 1 at S's centre.
    abs_e = np.array([[0.0, 1 / 3]] * 3)
    abs_de = np.array([[0.0, 0.0]] * 3)
    act = activity({"dkp": DKP, "dkd": DKD}, abs_e, abs_de, [1.0, 1.0], [1.0, 1.0])
    assert act.n_ticks == 3
    assert act.e_leaves_zero.tolist() == [0.0, 1.0]
    assert act.de_leaves_zero.tolist() == [0.0, 0.0]
    assert act.firing["dkp"][0, 0, 0] == pytest.approx(3.0)
    assert act.firing["dkd"][1, 1, 0] == pytest.approx(3.0)
    assert act.set_labels == (("ZO", "S", "M", "L"), ("ZO", "S", "M", "L"))
    # Table III, row S: (S, ZO) -> L; Table IV (S, ZO) -> S.
    assert act.consequents["dkp"][1][0] == "L" and act.consequents["dkd"][1][0] == "S"
