"""Centre of sets (Eq. 21) against hand-worked values; MATLAB's sampled centroid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fuzzy_reference import random_system, skf_levels, skf_membership

from bimanual.fuzzy import FuzzySystem, MembershipFunction, Rule, Variable, read_fis, shipped_fis


def _two_triangle_system(defuzz: str) -> FuzzySystem:
    lo_hi = (
        MembershipFunction("lo", "trimf", (0, 0, 1)),
        MembershipFunction("hi", "trimf", (0, 1, 1)),
    )
    return FuzzySystem(
        inputs=(Variable("x", (0.0, 1.0), lo_hi),),
        outputs=(Variable("y", (0.0, 1.0), lo_hi),),
        rules=(Rule((1,), (2,)), Rule((2,), (1,))),
        defuzz=defuzz,
    )


def test_centre_of_sets_two_triangles_by_hand() -> None:
    """x = 0.25: lo = 0.75 fires 'hi' (centre 1), hi = 0.25 fires 'lo' (centre 0): y = 0.75."""
    y = _two_triangle_system("centre-of-sets").evaluate([[0.25], [0.6]])
    assert y[0, 0] == pytest.approx(0.75, abs=1e-15)
    assert y[1, 0] == pytest.approx(0.4, abs=1e-15)


def test_centre_of_sets_paper_dkp_at_zero_error_by_hand() -> None:
    """|e| = |de| = 0 on the paper's dKp rule base, worked from Table III by hand.

    Memberships of 0: ZO 1, S g1 = exp(-(1/3)^2 / (2 0.15^2)), M g2 (distance 2/3),
    L g3 (distance 1). Levels: ZO 1 (rule ZO,ZO); S min(L, M) = g3 (rule L,M);
    M max(min(L,ZO), min(S,M), min(ZO,M)) = g2; L max over (S,ZO), (ZO,S), ... = g1.
    """
    g = [math.exp(-((k / 3) ** 2) / (2 * 0.15**2)) for k in range(4)]
    levels = {"ZO": 1.0, "S": g[3], "M": g[2], "L": g[1]}
    centres = {"ZO": 0.0, "S": 1 / 3, "M": 2 / 3, "L": 1.0}
    expected = sum(levels[k] * centres[k] for k in levels) / sum(levels.values())
    system = read_fis(shipped_fis("paper_dkp")).with_defuzz("centre-of-sets")
    assert system.evaluate([[0.0, 0.0]])[0, 0] == pytest.approx(expected, abs=1e-14)


def test_centre_of_sets_weights_by_hand() -> None:
    """A rule weight scales its firing: lo 0.75 * 0.5 = 0.375 for 'hi', 0.25 for 'lo'."""
    base = _two_triangle_system("centre-of-sets")
    system = FuzzySystem(
        base.inputs,
        base.outputs,
        (Rule((1,), (2,), 0.5), Rule((2,), (1,))),
        defuzz="centre-of-sets",
    )
    assert system.evaluate([[0.25]])[0, 0] == pytest.approx(0.375 / 0.625, abs=1e-15)


def test_sampled_centroid_is_matlabs_sum() -> None:
    """MATLAB's centroid: sum(y mu) / sum(mu) over 101 samples of the output range."""
    system = random_system(seed=9, kinds=["gaussmf", "trimf", "trapmf"]).with_defuzz(
        "sampled-centroid"
    )
    x = np.random.default_rng(3).random((200, 2))
    ours = system.evaluate(x)
    for o, (var, lev) in enumerate(zip(system.outputs, skf_levels(system, x), strict=True)):
        y = np.linspace(*var.range, 101)
        sets = np.stack([skf_membership(mf, y) for mf in var.sets])
        agg = np.max(np.fmin(lev[:, :, None], sets[None]), axis=1)
        ref = (agg @ y) / agg.sum(axis=1)
        np.testing.assert_allclose(ours[:, o], ref, atol=1e-12)


def test_eq21_differs_from_centroid_on_paper_system() -> None:
    """The two methods differ markedly on [0, 1] with sigma 0.15; neither is a stub.

    (docs/sources.md, 'Errata in the paper'.)
    """
    system = read_fis(shipped_fis("paper_dkd"))
    x = np.random.default_rng(1).random((500, 2))
    gap = np.abs(system.evaluate(x) - system.with_defuzz("centre-of-sets").evaluate(x))
    assert gap.max() > 0.05
