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
from conftest import skf_membership

from bimanual.fuzzy import MembershipFunction, Variable, read_fis, shipped_fis
from bimanual.fuzzy.defuzz import (
    _active,
    _equal_gaussians,
    centroid,
    equal_gauss_centroid,
    general_centroid,
    work_size,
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
    buf, own = np.zeros(work_size(m)), np.zeros(work_size(m), dtype=np.int64)
    logh, half, act = np.zeros(m), np.zeros(m), np.zeros(m, dtype=np.int64)
    ref = general_centroid(kinds, pars, h, lo, hi, buf, own, logh, half, act)
    n_act = _active(kinds, pars, h, logh, half, act)
    if n_act == 0:
        return ref, ref
    fast = equal_gauss_centroid(pars, h, lo, hi, logh, half, act, n_act)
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
    buf, own = np.zeros(work_size(m)), np.zeros(work_size(m), dtype=np.int64)
    logh, half, act = np.zeros(m), np.zeros(m), np.zeros(m, dtype=np.int64)
    for h in _levels(np.random.default_rng(23), 200, m):
        got = centroid(kinds, pars, h, *var.range, buf, own, logh, half, act)
        fast, _ = _both(kinds, pars, h, *var.range)
        assert got == fast
