"""Fuzzification: the two-exp recurrence of regular Gaussian partitions, and saturation."""

from __future__ import annotations

import numpy as np
from fuzzy_reference import skf_membership

from bimanual.fuzzy import MembershipFunction, Variable, fuzzify_pair, read_fis, shipped_fis
from bimanual.fuzzy.system import regular_partition


def test_paper_inputs_use_the_recurrence_and_match_skfuzzy() -> None:
    system = read_fis(shipped_fis("paper_dkp"))
    f = system.compile()
    assert (f.in_regular[:, 0] == 1.0).all()
    n = f.in_kind.shape[0]
    for x0, x1 in np.random.default_rng(7).uniform(-0.2, 1.2, (300, 2)):
        fuzzify_pair(f, x0, x1)
        for i, x in enumerate((x0, x1)):
            xs = np.array([min(max(x, 0.0), 1.0)])  # saturated to the range
            ref = np.array([skf_membership(mf, xs)[0] for mf in system.inputs[i].sets])
            got = f.mu_in[4 * i : 4 * i + 4]
            np.testing.assert_allclose(got, ref, rtol=1e-13, atol=0.0)
            np.testing.assert_allclose(f.mu_in[n + 4 * i : n + 4 * i + 4], 1.0 - ref, atol=1e-15)


def test_irregular_partitions_are_detected() -> None:
    def gauss(sigmas: list[float], centres: list[float]) -> Variable:
        sets = tuple(
            MembershipFunction(f"s{k}", "gaussmf", (s, c))
            for k, (s, c) in enumerate(zip(sigmas, centres, strict=True))
        )
        return Variable("x", (0.0, 1.0), sets)

    assert regular_partition(gauss([0.1, 0.1, 0.1], [0.0, 0.5, 1.0])) is not None
    assert regular_partition(gauss([0.1, 0.12, 0.1], [0.0, 0.5, 1.0])) is None
    assert regular_partition(gauss([0.1, 0.1, 0.1], [0.0, 0.4, 1.0])) is None
    # too narrow for the recurrence's exponents: one exp per set instead
    assert regular_partition(gauss([0.01, 0.01, 0.01], [0.0, 0.5, 1.0])) is None
    tri = Variable("x", (0.0, 1.0), (MembershipFunction("a", "trimf", (0, 0, 1)),) * 2)
    assert regular_partition(tri) is None
