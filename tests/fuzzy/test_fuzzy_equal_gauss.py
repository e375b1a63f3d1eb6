"""The sweep for Gaussian outputs of one sigma against the general centroid and an integral.

:func:`bimanual.fuzzy.defuzz.centroid` takes the sweep on its own for such outputs (the
paper's); these tests call both methods directly, on level vectors that stress the sweep's
break logic: zero levels (inactive sets), levels of 1 (zero-width plateaus), equal levels
(coincident plateaus), levels down to 1e-300 (plateaus wider than the range), and sets
whose centres lie outside the range or out of order.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fuzzy_reference import skf_membership
from scipy.integrate import quad

from bimanual.fuzzy import MembershipFunction, Variable, read_fis, shipped_fis
from bimanual.fuzzy.defuzz import (
    _equal_gaussians,
    active_sets,
    centroid,
    centroid_scratch,
    equal_gauss_centroid,
    general_centroid,
)
from bimanual.fuzzy.membership import GAUSS

N_LEVELS = 12_000
TOL_GENERAL = 1e-12


def _levels(rng: np.random.Generator, n: int, m: int) -> np.ndarray:
    """``n`` seeded level vectors of ``m`` sets with zeros, ones, ties and tiny levels."""
    h = rng.random((n, m))
    h[rng.random((n, m)) < 0.25] = 0.0
    h[rng.random((n, m)) < 0.1] = 1.0
    for a, b, share in ((1, 2, 0.3), (0, m - 1, 0.2), (0, 1, 0.1)):
        if max(a, b) >= m:
            continue
        tie = rng.random(n) < share
        h[tie, a] = h[tie, b]
    tiny = rng.random((n, m)) < 0.05
    h[tiny] = 10.0 ** rng.uniform(-300.0, -1.0, int(tiny.sum()))
    return h


def _both(
    kinds: np.ndarray, pars: np.ndarray, h: np.ndarray, lo: float, hi: float
) -> tuple[float, float]:
    """(sweep, general) centroids of one level vector; the sweep must close (not NaN)."""
    m = kinds.shape[0]
    scr = centroid_scratch(m)
    ref = general_centroid(kinds, pars, h, lo, hi, scr)
    n_act = active_sets(kinds, pars, h, scr)
    if n_act == 0:
        return ref, ref
    fast = equal_gauss_centroid(pars, h, lo, hi, scr, n_act)
    assert not math.isnan(fast), h
    return fast, ref


def _paper_output() -> tuple[np.ndarray, np.ndarray, Variable]:
    system = read_fis(shipped_fis("paper_dkp"))
    f = system.compile()
    m = len(system.outputs[0].sets)
    return f.out_kind[:m], f.out_par[:m], system.outputs[0]


def test_paper_outputs_take_the_sweep() -> None:
    kinds, pars, _ = _paper_output()
    assert _equal_gaussians(kinds, pars)
    mixed = pars.copy()
    mixed[2, 1] *= 1.0 + 1e-15  # one sigma off by a rounding: the general method
    assert not _equal_gaussians(kinds, mixed)
    assert not _equal_gaussians(np.array([GAUSS, GAUSS, 1, GAUSS]), pars)


def test_sweep_matches_general_on_paper_outputs() -> None:
    """>= 10,000 seeded level vectors; measured worst difference 4e-16."""
    kinds, pars, var = _paper_output()
    rng = np.random.default_rng(21)
    worst = 0.0
    for h in _levels(rng, N_LEVELS, kinds.shape[0]):
        fast, ref = _both(kinds, pars, h, *var.range)
        worst = max(worst, abs(fast - ref))
    assert worst <= TOL_GENERAL, worst


@pytest.mark.parametrize("seed", range(6))
def test_sweep_matches_general_on_random_equal_sigma_sets(seed: int) -> None:
    """Unsorted centres, some outside the range, one random sigma, random range."""
    rng = np.random.default_rng(100 + seed)
    m = int(rng.integers(1, 7))
    lo = float(rng.uniform(-2.0, 0.0))
    hi = lo + float(rng.uniform(0.5, 3.0))
    sigma = float(rng.uniform(0.03, 0.8)) * (hi - lo)
    centres = rng.uniform(lo - 0.3 * (hi - lo), hi + 0.3 * (hi - lo), m)
    rows = [
        MembershipFunction(f"s{k}", "gaussmf", (sigma, c)).compiled_row()
        for k, c in enumerate(centres)
    ]
    kinds = np.array([k for k, _ in rows], dtype=np.int64)
    pars = np.array([p for _, p in rows], dtype=np.float64)
    assert _equal_gaussians(kinds, pars)
    worst = 0.0
    for h in _levels(rng, 2_000, m):
        fast, ref = _both(kinds, pars, h, lo, hi)
        worst = max(worst, abs(fast - ref) / (hi - lo))
    assert worst <= TOL_GENERAL, worst


def test_sweep_matches_fine_integral() -> None:
    """The paper's outputs against the trapezoid rule on 2,000,001 points (error ~1e-11)."""
    kinds, pars, var = _paper_output()
    lo, hi = var.range
    y = np.linspace(lo, hi, 2_000_001)
    sets = np.stack([skf_membership(mf, y) for mf in var.sets])
    rng = np.random.default_rng(22)
    worst = 0.0
    for h in _levels(rng, 60, kinds.shape[0]):
        if not h.any():
            continue
        fast, _ = _both(kinds, pars, h, *var.range)
        agg = np.max(np.fmin(h[:, None], sets), axis=0)
        ref = float(np.trapezoid(y * agg, y) / np.trapezoid(agg, y))
        worst = max(worst, abs(fast - ref))
    assert worst < 1e-9, worst


def test_dispatch_returns_the_sweep() -> None:
    kinds, pars, var = _paper_output()
    m = kinds.shape[0]
    scr = centroid_scratch(m)
    for h in _levels(np.random.default_rng(23), 200, m):
        got = centroid(kinds, pars, h, *var.range, scr)
        fast, _ = _both(kinds, pars, h, *var.range)
        assert got == fast


def _tail_reference(pars: np.ndarray, h: np.ndarray, lo: float, hi: float) -> float:
    """The centroid by adaptive quadrature (QUADPACK), in the log domain scaled by the
    envelope's top so that sets seen only through their far tails (mass ~1e-100 in the range)
    do not underflow; the plateau edges are given as break points."""
    logh = np.log(h)
    sets = list(zip(pars[:, 0].tolist(), pars[:, 2].tolist(), logh.tolist(), strict=True))

    def log_mu(y: float) -> float:  # plain floats: quad calls it ~10^5 times
        return max(min(lh, -(y - c) * (y - c) * k) for c, k, lh in sets)

    width = pars[:, 1] * np.sqrt(-2.0 * logh)
    edges = np.concatenate([pars[:, 0] - width, pars[:, 0] + width])
    points = sorted(e for e in edges if lo < e < hi)
    grid = np.linspace(lo, hi, 20_001)[:, None]
    top = float(np.max(np.minimum(logh, -((grid - pars[:, 0]) ** 2) * pars[:, 2])))
    opts = {"points": points or None, "limit": 1000, "epsabs": 0.0, "epsrel": 1e-11}
    area = quad(lambda y: math.exp(log_mu(y) - top), lo, hi, **opts)[0]
    moment = quad(lambda y: y * math.exp(log_mu(y) - top), lo, hi, **opts)[0]
    return moment / area


@pytest.mark.parametrize("equal_sigma", [True, False])
def test_sets_seen_only_through_their_far_tails(equal_sigma: bool) -> None:
    # Centres 6-30 sigma outside the range: erf(v) - erf(u) rounds to 0 there, which made
    # the centroid fall back to mid-range (411 of 3000 random cases before erfc was used).
    rng = np.random.default_rng(17)
    lo, hi = -1.0, 2.0
    for _ in range(200):
        m = int(rng.integers(1, 4))
        sigma = 10 ** rng.uniform(-2.5, -1.0, 1 if equal_sigma else m) * np.ones(m)
        side = rng.choice([-1.0, 1.0], m)
        centre = np.where(side < 0, lo, hi) + side * sigma * rng.uniform(6.0, 30.0, m)
        h = 10 ** rng.uniform(-6.0, 0.0, m)
        pars = np.column_stack([centre, sigma, 0.5 / sigma**2, 1.0 / (sigma * math.sqrt(2.0))])
        kinds = np.full(m, GAUSS, dtype=np.int64)
        ref = _tail_reference(pars, h, lo, hi)
        fast, general = _both(kinds, pars, h, lo, hi)  # the sweep is exact for equal sigmas
        assert abs(general - ref) <= 1e-6 * (hi - lo), (centre, sigma, h)
        if equal_sigma:
            assert abs(fast - ref) <= 1e-6 * (hi - lo), (centre, sigma, h)
