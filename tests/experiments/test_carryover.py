"""What carries over between two plants' rankings: hand-worked ranks, correlations and flips."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from bimanual.experiments.carryover import carry_over, markdown, operator_ranks

METRIC = "mean_abs_m"
OPERATORS = ("o1", "o2", "o3", "o4")


def _rows(errors: dict[str, list[float | None]]) -> list[dict[str, Any]]:
    """One row per (operator, variant); an error of None is a dropped ball."""
    return [
        {
            "operator": o,
            "variant": v,
            "outcome": "completed" if e[i] is not None else "ball_dropped",
            METRIC: e[i],
        }
        for i, o in enumerate(OPERATORS)
        for v, e in errors.items()
    ]


def _result(errors: dict[str, list[float | None]]) -> dict[str, Any]:
    return {
        "variants": {v: {} for v in errors},
        "operators": list(OPERATORS),
        "rows": _rows(errors),
    }


def test_a_lost_ball_ranks_below_every_completed_run_and_ties_share_ranks() -> None:
    rows = _rows(
        {"a": [1.0, 1.0, 2.0, 5.0], "b": [2.0, 1.0, None, 4.0], "c": [3.0, None, None, 3.0]}
    )
    ranks = operator_ranks(rows, ["a", "b", "c"], OPERATORS, METRIC)
    # o1: 1 < 2 < 3; o2: a = b tie for 1-2, c lost; o3: a first, b and c lost tie for 2-3
    expected = [[1, 2, 3], [1.5, 1.5, 3], [1, 2.5, 2.5], [3, 2, 1]]
    assert np.array_equal(ranks, expected)


def test_the_same_order_on_both_plants_correlates_fully_and_flips_nothing() -> None:
    analytic = _result({"a": [1.0, 1.1, 1.2, 1.3], "b": [2.0, 2.6, 2.2, 2.3], "c": [3, 3, 4, 3.1]})
    # another scale (millimetres, not micrometres), the same order on every operator
    mujoco = _result({"a": [10.0, 11, 12, 13], "b": [20.0, 21, 22, 23], "c": [30.0, 31, 32, 33]})
    carry = carry_over({"analytic": analytic, "mujoco": mujoco}, METRIC, n_bootstrap=200)
    assert carry["correlation"]["spearman"]["value"] == pytest.approx(1.0)
    assert carry["correlation"]["kendall"]["value"] == pytest.approx(1.0)
    assert carry["flipped"] == []
    assert carry["kept"] == [["a", "b"], ["a", "c"], ["b", "c"]]  # every operator agrees
    assert [carry["ranking"][v]["mujoco"]["place"] for v in "abc"] == [1, 2, 3]


def test_a_swapped_pair_is_the_one_flip_and_the_correlations_are_the_hand_worked_ones() -> None:
    analytic = _result({"a": [1.0, 1, 1, 1], "b": [2.0, 2, 2, 2], "c": [3.0, 3, 3, 3]})
    # on MuJoCo c beats b on every operator: places a 1, b 3, c 2
    mujoco = _result({"a": [1.0, 1, 1, 1], "b": [3.0, 3, 3, 3], "c": [2.0, 2, 2, 2]})
    carry = carry_over({"analytic": analytic, "mujoco": mujoco}, METRIC, n_bootstrap=200)
    # Spearman: 1 - 6 sum d^2 / (n (n^2 - 1)), d = (0, 1, 1): 1 - 12 / 24 = 0.5
    assert carry["correlation"]["spearman"]["value"] == pytest.approx(0.5)
    # Kendall: (concordant - discordant) / pairs = (2 - 1) / 3
    assert carry["correlation"]["kendall"]["value"] == pytest.approx(1.0 / 3.0)
    assert carry["flipped"] == [["b", "c"]]
    (bc,) = [e for e in carry["pairs"] if e["flips"]]
    assert bc["clear"]  # every operator agrees: each interval is one point away from 0
    assert bc["analytic"]["rank_difference"] == -1.0 and bc["mujoco"]["rank_difference"] == 1.0
    assert bc["mujoco"]["metric_difference"]["mean"] == pytest.approx(1.0)
    text = markdown(carry)
    assert "Pairs whose order flips** (1 of 3" in text
    assert "Spearman rho = 0.500" in text


def test_a_ranking_that_depends_on_the_operator_gives_an_interval_around_its_value() -> None:
    rng = np.random.default_rng(5)
    noisy = {v: list(rng.uniform(1.0, 2.0, len(OPERATORS))) for v in "abcd"}
    analytic = _result(noisy)
    mujoco = _result({v: list(reversed(e)) for v, e in noisy.items()})
    carry = carry_over({"analytic": analytic, "mujoco": mujoco}, METRIC, n_bootstrap=500)
    for name in ("spearman", "kendall"):
        c = carry["correlation"][name]
        assert c["ci_low"] < c["ci_high"]  # the operators disagree: a real spread
        assert c["ci_low"] >= -1.0 and c["ci_high"] <= 1.0
    again = carry_over({"analytic": analytic, "mujoco": mujoco}, METRIC, n_bootstrap=500)
    assert again["correlation"] == carry["correlation"]  # seeded
