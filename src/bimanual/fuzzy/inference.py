"""Compiled Mamdani inference: a record of arrays and the njit functions that evaluate it.

One evaluation (Eqs. 19-21 of the paper, in MATLAB's conventions):

1. fuzzify each crisp input (saturated to its range) in each of its sets;
2. fire each rule: AND (min or product) or OR (max or probabilistic OR) over its antecedents,
   times the rule's weight; antecedent index 0 means "any", a negative index "NOT" (1 - mu);
3. per output set, the level :math:`h_j` = the strongest firing among the rules that conclude
   it (min implication, max aggregation, see :mod:`bimanual.fuzzy.defuzz`);
4. defuzzify each output by the system's method.

:class:`CompiledFIS` holds the system and its scratch buffers, so an evaluation allocates
nothing; the scratch makes one record unsafe to share between threads evaluating at once.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

from bimanual.fuzzy._jit import kernel
from bimanual.fuzzy.defuzz import centre_of_sets, centroid, sampled_centroid
from bimanual.fuzzy.membership import mf_value

# Codes stored in CompiledFIS.options = [and, or, defuzz, n_samples].
AND_MIN, AND_PROD = 0, 1
OR_MAX, OR_PROBOR = 0, 1
CENTROID, CENTRE_OF_SETS, SAMPLED_CENTROID = 0, 1, 2
DEFUZZ_CODES = {
    "centroid": CENTROID,
    "centre-of-sets": CENTRE_OF_SETS,
    "sampled-centroid": SAMPLED_CENTROID,
}
CONNECT_AND, CONNECT_OR = 1, 2


class CompiledFIS(NamedTuple):
    """A Mamdani system as arrays (numba-passable). Sets of all variables are stacked.

    ``*_start[v]:*_start[v + 1]`` are the rows of variable ``v``'s sets in ``*_kind`` /
    ``*_par``; ``ante`` and ``cons`` hold MATLAB's 1-based rule indices.
    """

    in_kind: NDArray[np.int64]
    in_par: NDArray[np.float64]
    in_start: NDArray[np.int64]
    in_range: NDArray[np.float64]
    out_kind: NDArray[np.int64]
    out_par: NDArray[np.float64]
    out_start: NDArray[np.int64]
    out_range: NDArray[np.float64]
    out_centre: NDArray[np.float64]
    ante: NDArray[np.int64]
    cons: NDArray[np.int64]
    weight: NDArray[np.float64]
    connect: NDArray[np.int64]
    options: NDArray[np.int64]
    mu_in: NDArray[np.float64]
    level: NDArray[np.float64]
    logh: NDArray[np.float64]
    act: NDArray[np.int64]
    buf: NDArray[np.float64]
    own: NDArray[np.int64]


@njit(cache=True, inline="always")
def _fuzzify_one(f: CompiledFIS, i: int, xi: float) -> None:
    """Memberships of input ``i``'s sets at ``xi`` (saturated to the input's range)."""
    # Fields are read into locals once: each NamedTuple field read costs a reference count.
    mu_in, kind, par, rng = f.mu_in, f.in_kind, f.in_par, f.in_range
    xi = min(max(xi, rng[i, 0]), rng[i, 1])
    for s in range(f.in_start[i], f.in_start[i + 1]):
        mu_in[s] = mf_value(kind[s], par, s, xi)


@njit(cache=True, inline="always")
def _fire(f: CompiledFIS) -> None:
    """Steps 2-3: output-set levels ``f.level`` from the input memberships ``f.mu_in``."""
    level, mu_in, ante, cons, in_start, out_start = (
        f.level,
        f.mu_in,
        f.ante,
        f.cons,
        f.in_start,
        f.out_start,
    )
    weight, connect = f.weight, f.connect
    level[:] = 0.0
    and_prod = f.options[0] == AND_PROD
    or_probor = f.options[1] == OR_PROBOR
    n_in = ante.shape[1]
    for r in range(ante.shape[0]):
        is_and = connect[r] == CONNECT_AND
        w = 1.0 if is_and else 0.0
        for i in range(n_in):
            a = ante[r, i]
            if a == 0:
                continue
            mu = mu_in[in_start[i] + abs(a) - 1]
            if a < 0:
                mu = 1.0 - mu
            if is_and:
                w = w * mu if and_prod else min(w, mu)
            else:
                w = w + mu - w * mu if or_probor else max(w, mu)
        w *= weight[r]
        for o in range(cons.shape[1]):
            c = cons[r, o]
            if c > 0:
                j = out_start[o] + c - 1
                if w > level[j]:
                    level[j] = w


@njit(cache=True, inline="always")
def _defuzz(f: CompiledFIS, o: int) -> float:
    s0, s1 = f.out_start[o], f.out_start[o + 1]
    lo, hi = f.out_range[o, 0], f.out_range[o, 1]
    method = f.options[2]
    level = f.level[s0:s1]
    if method == CENTRE_OF_SETS:
        return centre_of_sets(level, f.out_centre[s0:s1], lo, hi)
    kind, par = f.out_kind[s0:s1], f.out_par[s0:s1]
    if method == SAMPLED_CENTROID:
        return sampled_centroid(kind, par, level, lo, hi, f.options[3])
    return centroid(kind, par, level, lo, hi, f.buf, f.own, f.logh, f.act)


@njit(cache=True, inline="always")
def evaluate_into(f: CompiledFIS, x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """Evaluate one input vector ``x`` (n_inputs,) into ``out`` (n_outputs,); no allocation."""
    for i in range(x.shape[0]):
        _fuzzify_one(f, i, x[i])
    _fire(f)
    for o in range(out.shape[0]):
        out[o] = _defuzz(f, o)


@njit(cache=True, inline="always")
def evaluate_output(f: CompiledFIS, x0: float, x1: float) -> float:
    """Output 0 of a two-input system at ``(x0, x1)``: the gain scheduler's inner call."""
    _fuzzify_one(f, 0, x0)
    _fuzzify_one(f, 1, x1)
    _fire(f)
    return _defuzz(f, 0)


@kernel
def evaluate_batch(f: CompiledFIS, x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """Evaluate each row of ``x`` (n, n_inputs) into the rows of ``out`` (n, n_outputs)."""
    for r in range(x.shape[0]):
        for i in range(x.shape[1]):
            _fuzzify_one(f, i, x[r, i])
        _fire(f)
        for o in range(out.shape[1]):
            out[r, o] = _defuzz(f, o)
