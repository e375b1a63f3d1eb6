"""A Mamdani reference built from scikit-fuzzy's primitives, and seeded random systems.

The reference samples the output universe every ``REF_STEP`` (2,001 points on the paper's
[0, 1], 6,001 on the random systems' [-1, 2]) and uses skfuzzy's centroid (exact for the
piecewise-linear interpolant of the samples), so its own error is O(dy^2): measured below
2e-7 on the paper systems and 1e-6 on the random ones, inside the 1e-5 asked of the engine.
"""

from __future__ import annotations

import numpy as np
import skfuzzy as fuzz

from bimanual.fuzzy import FuzzySystem, MembershipFunction, Rule, Variable

REF_STEP = 5e-4


def skf_membership(mf: MembershipFunction, x: np.ndarray) -> np.ndarray:
    """``mf`` evaluated by scikit-fuzzy (note its (mean, sigma) order for gaussmf)."""
    p = mf.params
    if mf.kind == "gaussmf":
        return fuzz.gaussmf(x, p[1], p[0])
    if mf.kind == "trimf":
        return fuzz.trimf(x, list(p))
    return fuzz.trapmf(x, list(p))


def skf_levels(system: FuzzySystem, x: np.ndarray) -> list[np.ndarray]:
    """Per output, the (n, n_sets) clip levels: min/prod AND, max OR, weight, max over rules."""
    mus = [
        np.stack([skf_membership(mf, x[:, i]) for mf in var.sets], axis=1)
        for i, var in enumerate(system.inputs)
    ]
    levels = [np.zeros((x.shape[0], len(v.sets))) for v in system.outputs]
    for rule in system.rules:
        terms = []
        for i, a in enumerate(rule.antecedent):
            if a != 0:
                mu = mus[i][:, abs(a) - 1]
                terms.append(1.0 - mu if a < 0 else mu)
        if rule.connection == "and":
            op = np.fmin if system.and_method == "min" else np.multiply
        else:
            op = np.fmax if system.or_method == "max" else (lambda p, q: p + q - p * q)
        w = terms[0]
        for t in terms[1:]:
            w = op(w, t)
        w = w * rule.weight
        for o, c in enumerate(rule.consequent):
            if c > 0:
                levels[o][:, c - 1] = np.fmax(levels[o][:, c - 1], w)
    return levels


def skf_centroid(system: FuzzySystem, x: np.ndarray) -> np.ndarray:
    """Reference continuous centroid (n, n_outputs) via skfuzzy on a fine universe."""
    out = np.empty((x.shape[0], len(system.outputs)))
    for o, (var, lev) in enumerate(zip(system.outputs, skf_levels(system, x), strict=True)):
        lo, hi = var.range
        y = np.linspace(lo, hi, round((hi - lo) / REF_STEP) + 1)
        sets = np.stack([skf_membership(mf, y) for mf in var.sets])
        for r in range(x.shape[0]):
            agg = np.max(np.fmin(lev[r][:, None], sets), axis=0)
            # An empty output set has no centroid; like MATLAB, the engine gives mid-range.
            out[r, o] = fuzz.defuzz(y, agg, "centroid") if agg.any() else 0.5 * sum(var.range)
    return out


def random_sets(rng: np.random.Generator, kinds: list[str], lo: float, hi: float) -> tuple:
    """Seeded random sets of the given kinds spread over [lo, hi]."""
    width = hi - lo
    sets = []
    for k, kind in enumerate(kinds):
        centre = lo + width * (k + rng.uniform(0.2, 0.8)) / len(kinds)
        half = width * rng.uniform(0.12, 0.45)
        if kind == "gaussmf":
            params = (half / 2.0, centre)
        elif kind == "trimf":
            params = (centre - half, centre + rng.uniform(-0.3, 0.3) * half, centre + half)
        else:
            inner = half * rng.uniform(0.1, 0.6)
            params = (centre - half, centre - inner, centre + inner * 0.8, centre + half)
        sets.append(MembershipFunction(f"s{k}", kind, params))
    return tuple(sets)


def random_system(seed: int, kinds: list[str], and_method: str = "min") -> FuzzySystem:
    """A seeded random 2-input 2-output system with sets of the given kinds.

    Every pair of input sets has a rule (random consequents, some weights 0.7), plus an OR
    rule with a NOT antecedent and one concluding only the second output.
    """
    rng = np.random.default_rng(seed)
    inputs = tuple(
        Variable(f"x{i}", (0.0, 1.0), random_sets(rng, kinds, 0.0, 1.0)) for i in range(2)
    )
    outputs = tuple(
        Variable(f"y{o}", (-1.0, 2.0), random_sets(rng, kinds, -1.0, 2.0)) for o in range(2)
    )
    n = len(kinds)
    grid = tuple(
        Rule(
            (a, b),
            (int(rng.integers(1, n + 1)), int(rng.integers(1, n + 1))),
            weight=float(rng.choice([1.0, 0.7])),
        )
        for a in range(1, n + 1)
        for b in range(1, n + 1)
    )
    extra = (Rule((-1, 0), (2, 0), connection="or"), Rule((1, 2), (0, 1), connection="or"))
    return FuzzySystem(inputs, outputs, (*grid, *extra), and_method=and_method)
