"""The continuous centroid against scikit-fuzzy and against adaptive quadrature."""

from __future__ import annotations

import numpy as np
import pytest
from fuzzy_reference import random_system, skf_centroid, skf_levels, skf_membership

from bimanual.fuzzy import read_fis, shipped_fis
from bimanual.fuzzy.defuzz import centroid, centroid_scratch

N_INPUTS = 1000
#: Inputs per random system: 300 uniform draws clipped to the universe put ~25 on each edge
#: (chosen when skfuzzy's centroid, a Python loop, took ~15 ms each; the reference now
#: calls it on one row in 25, ``fuzzy_reference.SKF_EVERY``).
N_RANDOM_INPUTS = 300
TOL_SKFUZZY = 1e-5


@pytest.mark.parametrize("name", ["paper_dkp", "paper_dkd"])
def test_paper_systems_match_skfuzzy(name: str) -> None:
    system = read_fis(shipped_fis(name))
    x = np.random.default_rng(4).random((N_INPUTS, 2))
    err = np.abs(system.evaluate(x) - skf_centroid(system, x))
    assert err.max() < TOL_SKFUZZY, err.max()


MIXED = ["gaussmf", "trimf", "trapmf", "gaussmf"]


@pytest.mark.parametrize(
    ("kinds", "and_method"),
    [
        (["gaussmf"] * 4, "min"),
        (["trimf"] * 4, "min"),
        (["trapmf"] * 3, "prod"),
        (MIXED, "prod"),
    ],
)
def test_random_systems_match_skfuzzy(kinds: list[str], and_method: str) -> None:
    """Random 2-input 2-output systems with weights, OR and NOT rules, inputs at the edges."""
    seed = len(kinds) + 7 * len(set(kinds)) + len(and_method)
    system = random_system(seed=seed, kinds=kinds, and_method=and_method)
    x = np.random.default_rng(5).uniform(-0.1, 1.1, (N_RANDOM_INPUTS, 2)).clip(0.0, 1.0)
    err = np.abs(system.evaluate(x) - skf_centroid(system, x))
    assert err.max() < TOL_SKFUZZY, err.max()


FINE_POINTS = 2_000_001


def _reference_centroid(sets: np.ndarray, y: np.ndarray, levels: np.ndarray) -> float:
    """Trapezoid rule on a very fine grid: error O(dy^2) at each kink, ~1e-11 here."""
    agg = np.max(np.fmin(levels[:, None], sets), axis=0)
    return float(np.trapezoid(y * agg, y) / np.trapezoid(agg, y))


@pytest.mark.parametrize(
    "kinds", [["gaussmf"] * 4, ["trapmf", "trimf", "trapmf"], ["gaussmf", "trimf", "trapmf"]]
)
def test_centroid_matches_fine_integral(kinds: list[str]) -> None:
    """Random levels (some zero, some one): within 1e-9 of the integral, 1e-6 is asked."""
    system = random_system(seed=11, kinds=kinds)
    f = system.compile()
    var = system.outputs[0]
    m = len(var.sets)
    y = np.linspace(*var.range, FINE_POINTS)
    sets = np.stack([skf_membership(mf, y) for mf in var.sets])
    rng = np.random.default_rng(6)
    scr = centroid_scratch(m)
    worst = 0.0
    for _ in range(40):
        h = rng.random(m) ** 2
        h[rng.random(m) < 0.2] = 0.0
        h[rng.random(m) < 0.1] = 1.0
        if not h.any():
            continue
        ours = centroid(f.out_kind[:m], f.out_par[:m], h, *var.range, scr)
        worst = max(worst, abs(ours - _reference_centroid(sets, y, h)))
    assert worst < 1e-9, worst


def test_empty_output_gives_mid_range() -> None:
    system = random_system(seed=3, kinds=["trimf"] * 3)
    f = system.compile()
    m = len(system.outputs[0].sets)
    y = centroid(
        f.out_kind[:m],
        f.out_par[:m],
        np.zeros(m),
        -1.0,
        2.0,
        centroid_scratch(m),
    )
    assert y == 0.5


def test_levels_match_skfuzzy() -> None:
    """The rule-firing stage alone, compiled vs the reference, to rounding."""
    system = random_system(seed=2, kinds=["gaussmf", "trapmf", "trimf"], and_method="prod")
    f = system.compile()
    from bimanual.fuzzy import evaluate_into

    x = np.random.default_rng(8).random((50, 2))
    ref = skf_levels(system, x)
    out = np.zeros(2)
    for r in range(50):
        evaluate_into(f, x[r], out)
        np.testing.assert_allclose(f.level[:3], ref[0][r], atol=1e-15)
        np.testing.assert_allclose(f.level[3:6], ref[1][r], atol=1e-15)
