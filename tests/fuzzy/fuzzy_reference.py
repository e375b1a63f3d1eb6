"""A Mamdani reference built from scikit-fuzzy's primitives, and seeded random systems.

The reference samples the output universe every ``REF_STEP`` (2,001 points on the paper's
[0, 1], 6,001 on the random systems' [-1, 2]) and takes skfuzzy's centroid (exact for the
piecewise-linear interpolant of the samples), so its own error is O(dy^2): measured below
2e-7 on the paper systems and 1e-6 on the random ones, inside the 1e-5 asked of the engine.
skfuzzy computes that centroid in a Python loop over the samples (~15 ms a row, most of the
fuzzy tests' time), so the reference evaluates the same formula on whole arrays and checks it
against skfuzzy's own on a sample of each call's rows.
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


def trapezoid_centroid(y: np.ndarray, agg: np.ndarray) -> np.ndarray:
    """Row-wise centroid of the piecewise-linear interpolant of ``agg`` (n, M) sampled at ``y``.

    On each segment [y1, y2] with values a1, a2 the interpolant has area
    (y2 - y1) (a1 + a2) / 2 and first moment (y2 - y1) (y1 (2 a1 + a2) + y2 (a1 + 2 a2)) / 6;
    the centroid is the ratio of their sums: what ``skfuzzy.defuzz(y, a, "centroid")``
    computes segment by segment in a Python loop (its rectangles and triangles are these
    trapezoids' special cases). :func:`skf_centroid` checks the two agree on sampled rows.
    """
    dy = np.diff(y)
    a1, a2 = agg[:, :-1], agg[:, 1:]
    area = (dy * (a1 + a2)).sum(axis=1) / 2.0
    moment = (dy * (y[:-1] * (2.0 * a1 + a2) + y[1:] * (a1 + 2.0 * a2))).sum(axis=1) / 6.0
    return moment / area


#: Rows of each :func:`skf_centroid` call also defuzzified by skfuzzy itself (its Python loop
#: takes ~15 ms a row): every ``SKF_EVERY``-th row, the first and the last.
SKF_EVERY = 25
#: Largest difference allowed between :func:`trapezoid_centroid` and skfuzzy's centroid
#: (the same sums in another order: rounding, below 1e-13 measured).
SKF_AGREE = 1e-12


def skf_centroid(system: FuzzySystem, x: np.ndarray) -> np.ndarray:
    """Reference continuous centroid (n, n_outputs) on a fine universe, skfuzzy's formula.

    Each row's aggregate (skfuzzy's sets clipped at the levels, max over sets) is defuzzified
    by :func:`trapezoid_centroid`; on the rows of :data:`SKF_EVERY` by ``skfuzzy.defuzz`` too,
    and the two must agree to :data:`SKF_AGREE`.
    """
    n = x.shape[0]
    checked = sorted({*range(0, n, SKF_EVERY), n - 1})
    out = np.empty((n, len(system.outputs)))
    for o, (var, lev) in enumerate(zip(system.outputs, skf_levels(system, x), strict=True)):
        lo, hi = var.range
        y = np.linspace(lo, hi, round((hi - lo) / REF_STEP) + 1)
        sets = np.stack([skf_membership(mf, y) for mf in var.sets])
        for start in range(0, n, 100):
            rows = slice(start, min(start + 100, n))
            agg = np.max(np.fmin(lev[rows][:, :, None], sets[None]), axis=1)
            empty = ~agg.any(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                found = trapezoid_centroid(y, agg)
            # An empty output set has no centroid; like MATLAB, the engine gives mid-range.
            out[rows, o] = np.where(empty, 0.5 * sum(var.range), found)
            for r in (r for r in checked if rows.start <= r < rows.stop):
                if not empty[r - start]:
                    skf = fuzz.defuzz(y, agg[r - start], "centroid")
                    assert abs(out[r, o] - skf) < SKF_AGREE, (r, out[r, o], skf)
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
