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

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from bimanual._jit import inline_kernel, kernel
from bimanual.fuzzy.defuzz import CentroidScratch, centre_of_sets, centroid_after, sampled_centroid
from bimanual.fuzzy.membership import mf_value

# CompiledFIS.options = [and, or, defuzz, n_samples, all-AND flag, all-weights-1 flag].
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
    ``*_par``. ``in_regular[i] = (1, c_0, 2 K Delta)`` marks a regular Gaussian partition of
    input ``i`` and ``in_ratio`` its constants :math:`r_k` (see ``_fuzzify_one``).

    ``mu_in`` holds, for the ``n`` input sets, the memberships ``[0, n)``, their
    complements ``[n, 2n)`` and the constants 1 and 0 at ``2n``, ``2n + 1``, so that
    ``ante_idx[r, i]`` (built from MATLAB's index: positive, negative = NOT, 0 = any) points
    at the right value with no branch; ``cons_idx[r, o]`` is the row of ``level`` that rule
    ``r`` concludes for output ``o``, or the spare last row. ``options`` = [and, or, defuzz,
    n_samples, all rules AND, all weights 1].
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
    ante_idx: NDArray[np.int64]
    cons_idx: NDArray[np.int64]
    weight: NDArray[np.float64]
    connect: NDArray[np.int64]
    options: NDArray[np.int64]
    mu_in: NDArray[np.float64]
    level: NDArray[np.float64]
    logh: NDArray[np.float64]
    half: NDArray[np.float64]
    act: NDArray[np.int64]
    buf: NDArray[np.float64]
    own: NDArray[np.int64]
    in_regular: NDArray[np.float64]
    in_ratio: NDArray[np.float64]


#: How each :class:`CompiledFIS` field is stored, by name: ``(dtype kind, ndim)``. A packer
#: generates its unpacker from this and ``CompiledFIS._fields``, and checks the real arrays
#: against it (:mod:`bimanual.control.fuzzy_pd_ff`).
FIELD_KINDS: dict[str, tuple[str, int]] = {
    "in_kind": ("int", 1),
    "in_par": ("float", 2),
    "in_start": ("int", 1),
    "in_range": ("float", 2),
    "out_kind": ("int", 1),
    "out_par": ("float", 2),
    "out_start": ("int", 1),
    "out_range": ("float", 2),
    "out_centre": ("float", 1),
    "ante_idx": ("int", 2),
    "cons_idx": ("int", 2),
    "weight": ("float", 1),
    "connect": ("int", 1),
    "options": ("int", 1),
    "mu_in": ("float", 1),
    "level": ("float", 1),
    "logh": ("float", 1),
    "half": ("float", 1),
    "act": ("int", 1),
    "buf": ("float", 1),
    "own": ("int", 1),
    "in_regular": ("float", 2),
    "in_ratio": ("float", 1),
}
if set(FIELD_KINDS) != set(CompiledFIS._fields):
    raise TypeError("FIELD_KINDS must name every CompiledFIS field once")


@inline_kernel
def _fuzzify_one(f: CompiledFIS, mu_in: NDArray[np.float64], i: int, xi: float) -> None:
    """Memberships (and complements) of input ``i``'s sets at ``xi``, saturated to its range.

    For a regular Gaussian partition (equal sigma, centres :math:`c_k = c_0 + k\\Delta`, see
    :func:`bimanual.fuzzy.system.regular_partition`) the ratio of neighbours is
    :math:`\\mu_k / \\mu_{k-1} = q\\, r_k` with :math:`q = e^{2K\\Delta(x - c_0)}` and constants
    :math:`r_k = e^{-K\\Delta^2(2k - 1)}`, :math:`K = 1/(2\\sigma^2)`: two ``exp`` per input
    instead of one per set (the kernel's main cost), exact up to a few roundings.
    """
    # Fields are read into locals once: each NamedTuple field read costs a reference count.
    kind, par, rng, start, reg = f.in_kind, f.in_par, f.in_range, f.in_start, f.in_regular
    n = f.in_kind.shape[0]
    xi = min(max(xi, rng[i, 0]), rng[i, 1])
    s0, s1 = start[i], start[i + 1]
    if reg[i, 0] == 1.0:
        d = xi - reg[i, 1]
        v = math.exp(-d * d * par[s0, 2])
        q = math.exp(reg[i, 2] * d)
        ratio = f.in_ratio
        for s in range(s0, s1):
            if s > s0:
                v *= q * ratio[s]
            mu_in[s] = v
            mu_in[n + s] = 1.0 - v
        return
    for s in range(s0, s1):
        v = mf_value(kind[s], par, s, xi)
        mu_in[s] = v
        mu_in[n + s] = 1.0 - v


@inline_kernel
def _fire(f: CompiledFIS, mu_in: NDArray[np.float64]) -> None:
    """Steps 2-3: output-set levels ``f.level`` from input memberships ``mu_in``."""
    level, ante, cons, weight, connect = f.level, f.ante_idx, f.cons_idx, f.weight, f.connect
    for j in range(level.shape[0]):
        level[j] = 0.0
    and_prod = f.options[0] == AND_PROD
    or_probor = f.options[1] == OR_PROBOR
    n_in, n_out = ante.shape[1], cons.shape[1]
    if f.options[4] == 1 and n_in == 2 and n_out == 1 and not and_prod:
        # The common case (the paper's): two inputs, one output, every rule an AND by min
        # (measured 2x faster than the general loop). A rule that concludes nothing for
        # the output writes the spare last level.
        unweighted = f.options[5] == 1
        for r in range(ante.shape[0]):
            w = min(mu_in[ante[r, 0]], mu_in[ante[r, 1]])
            if not unweighted:
                w *= weight[r]
            j = cons[r, 0]
            if w > level[j]:
                level[j] = w
        return
    for r in range(ante.shape[0]):
        w = mu_in[ante[r, 0]]
        is_and = connect[r] == CONNECT_AND
        for i in range(1, n_in):
            mu = mu_in[ante[r, i]]
            if is_and:
                w = w * mu if and_prod else min(w, mu)
            else:
                w = w + mu - w * mu if or_probor else max(w, mu)
        w *= weight[r]
        for o in range(n_out):
            j = cons[r, o]
            level[j] = max(level[j], w)


@inline_kernel
def _defuzz(f: CompiledFIS, o: int) -> float:
    """Step 4 for output ``o``, by the system's method."""
    return _defuzz_after(f, o, f.level, f.logh, 0)


@inline_kernel
def _defuzz_after(
    f: CompiledFIS, o: int, h0: NDArray[np.float64], logh0: NDArray[np.float64], n0: int
) -> float:
    """:func:`_defuzz`; a centroid reuses the logs of equal levels among ``h0[:n0]``
    (:func:`~bimanual.fuzzy.defuzz.centroid_after`)."""
    s0, s1 = f.out_start[o], f.out_start[o + 1]
    lo, hi = f.out_range[o, 0], f.out_range[o, 1]
    method = f.options[2]
    if method == CENTRE_OF_SETS:
        return centre_of_sets(f.level, f.out_centre, s0, s1, lo, hi)
    level = f.level[s0:s1]
    kind, par = f.out_kind[s0:s1], f.out_par[s0:s1]
    if method == SAMPLED_CENTROID:
        return sampled_centroid(kind, par, level, lo, hi, f.options[3])
    scr = CentroidScratch(buf=f.buf, own=f.own, logh=f.logh, half=f.half, act=f.act)
    return centroid_after(kind, par, level, lo, hi, scr, h0, logh0, n0)


@inline_kernel
def evaluate_into(f: CompiledFIS, x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """Evaluate one input vector ``x`` (n_inputs,) into ``out`` (n_outputs,); no allocation."""
    mu_in = f.mu_in
    for i in range(x.shape[0]):
        _fuzzify_one(f, mu_in, i, x[i])
    _fire(f, mu_in)
    for o in range(out.shape[0]):
        out[o] = _defuzz(f, o)


@inline_kernel
def fuzzify_pair(f: CompiledFIS, x0: float, x1: float) -> None:
    """Fill ``f.mu_in`` for a two-input system at ``(x0, x1)``."""
    mu_in = f.mu_in
    _fuzzify_one(f, mu_in, 0, x0)
    _fuzzify_one(f, mu_in, 1, x1)


@inline_kernel
def infer_output(f: CompiledFIS, mu_in: NDArray[np.float64]) -> float:
    """Output 0 from input memberships ``mu_in`` (laid out as ``f.mu_in``; may be another
    system's with the same input sets)."""
    _fire(f, mu_in)
    return _defuzz(f, 0)


@inline_kernel
def infer_output_after(f: CompiledFIS, mu_in: NDArray[np.float64], prior: CompiledFIS) -> float:
    """:func:`infer_output` right after ``prior``'s, on the same inputs.

    Where ``prior``'s output 0 was defuzzified by its centroid, its levels and their logs
    are still in its record, and equal levels of ``f`` take their logs from there
    (:func:`~bimanual.fuzzy.defuzz.centroid_after`): bit-identical to :func:`infer_output`.
    """
    _fire(f, mu_in)
    s0, s1 = prior.out_start[0], prior.out_start[1]
    n0 = s1 - s0 if prior.options[2] == CENTROID else 0
    return _defuzz_after(f, 0, prior.level[s0:s1], prior.logh, n0)


@inline_kernel
def evaluate_output(f: CompiledFIS, x0: float, x1: float) -> float:
    """Output 0 of a two-input system at ``(x0, x1)``."""
    fuzzify_pair(f, x0, x1)
    return infer_output(f, f.mu_in)


@kernel
def evaluate_batch(f: CompiledFIS, x: NDArray[np.float64], out: NDArray[np.float64]) -> None:
    """Evaluate each row of ``x`` (n, n_inputs) into the rows of ``out`` (n, n_outputs)."""
    mu_in = f.mu_in
    for r in range(x.shape[0]):
        for i in range(x.shape[1]):
            _fuzzify_one(f, mu_in, i, x[r, i])
        _fire(f, mu_in)
        for o in range(out.shape[1]):
            out[r, o] = _defuzz(f, o)
