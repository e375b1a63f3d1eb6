"""Defuzzification of a Mamdani output: continuous centroid, centre of sets, sampled centroid.

With min implication and max aggregation, the aggregated output set is

.. math:: \\mu(y) = \\max_j f_j(y), \\qquad f_j(y) = \\min(h_j, \\mu_j(y)),

where :math:`h_j` is the strongest firing of any rule whose consequent is output set
:math:`j` (rules that share a consequent merge, since
:math:`\\max_r \\min(w_r, \\mu_j) = \\min(\\max_r w_r, \\mu_j)`).

The **continuous centroid** :math:`\\int y\\mu / \\int \\mu` over the output range is computed
exactly. The curve :math:`\\mu` is smooth except where the set on top changes or the top set
has a kink of its own, and every such point is one of a finite list of candidates: each
:math:`f_j`'s own kinks (clip points :math:`\\mu_j = h_j`, trapezoid vertices), the points
where :math:`\\mu_j` meets another set's level :math:`h_k`, and the crossings
:math:`\\mu_j = \\mu_k` (closed form for two Gaussians, equal log-quadratics; closed form for
two lines; bracketed bisection for a Gaussian against a line). Candidates off the upper
envelope are dropped, the rest sorted, and on each interval between them the single top
piece is integrated in closed form: a constant, a line (Simpson's rule, exact for it), or a
Gaussian, :math:`\\int g = \\sigma\\sqrt{\\pi/2}\\,[\\operatorname{erf}]`,
:math:`\\int y g = c\\int g + \\sigma^2 [g(a) - g(b)]`. The result is exact up to rounding
(the tests check it against adaptive quadrature to 1e-9).

Comparisons run in the log domain, where a Gaussian is a quadratic, so the pure-Gaussian
case needs no ``exp`` until the integration.

Outputs whose sets are all Gaussians of one sigma (the paper's, and any regular partition)
take a faster exact method, :func:`equal_gauss_centroid`: the envelope is then the lower
envelope of flat-bottomed V's with slopes -1, 0, 1, swept left to right in closed form,
sharing each break's ``erf`` and ``exp`` between the two pieces that meet there. It agrees
with the general method to ~4e-16 on the paper's output (tests: 1e-12 asked) and takes 14
evaluations in a compiled loop from 9.1 us to 3.3-3.4 us; :func:`centroid` picks it itself.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from bimanual._jit import inline_kernel, kernel
from bimanual.fuzzy.membership import GAUSS, mf_value, trap_value

# Relative (log-domain) slack when deciding whether a candidate lies on the envelope: keeps
# true kinks despite rounding; a spurious extra breakpoint costs time, never accuracy.
_ON_ENVELOPE_TOL = 1e-9
# Bracketing grid and bisection steps for a Gaussian crossing a line (mixed-type outputs only).
_BRACKET_STEPS = 48
_BISECT_STEPS = 60
_SQRT_HALF_PI = math.sqrt(0.5 * math.pi)
_UNFILTERED = -1
# Relative slack of the cheap plateau tests in _collect (they only prune, never decide).
_SLACK = 1.0 + 1e-9
# equal_gauss_centroid: how far behind the sweep (relative to the range) a crossing is still
# taken as rounding, and its step budget per active set (an envelope has at most ~3 pieces a
# set; exceeding the budget sends the evaluation to the general method).
_SWEEP_BACK = 1e-12
_SWEEP_CAP_PER_SET = 8


def work_size(n_sets: int) -> int:
    """Length of the candidate buffer the centroid needs for an output with ``n_sets`` sets."""
    pairs = n_sets * (n_sets - 1) // 2
    return 2 + 6 * n_sets + pairs * (4 + 2 * _BRACKET_STEPS + 4) + 2


class CentroidScratch(NamedTuple):
    """Scratch of :func:`centroid` for outputs of up to ``n`` sets (:func:`centroid_scratch`).

    Attributes
    ----------
    buf : (work_size(n),) float64
        Candidate kinks of the envelope, then the kept ones, sorted.
    own : (work_size(n),) int64
        The Gaussian set each candidate belongs to, or ``_UNFILTERED``.
    logh : (n,) float64
        :math:`\\log h_j` of the active sets.
    half : (n,) float64
        Plateau half-widths :math:`w_j` of the active Gaussian sets.
    act : (n,) int64
        Indices of the active sets (level > 0), in order.
    """

    buf: NDArray[np.float64]
    own: NDArray[np.int64]
    logh: NDArray[np.float64]
    half: NDArray[np.float64]
    act: NDArray[np.int64]


def centroid_scratch(n_sets: int, n_work: int | None = None) -> CentroidScratch:
    """A zeroed :class:`CentroidScratch` for outputs of up to ``n_sets`` sets.

    ``n_work`` (default ``work_size(n_sets)``) is the candidate buffer's length.
    """
    n_work = work_size(n_sets) if n_work is None else n_work
    return CentroidScratch(
        buf=np.zeros(n_work),
        own=np.zeros(n_work, dtype=np.int64),
        logh=np.zeros(n_sets),
        half=np.zeros(n_sets),
        act=np.zeros(n_sets, dtype=np.int64),
    )


@inline_kernel
def _log_f(
    kind: int, a: float, b: float, c: float, d: float, h: float, logh: float, y: float
) -> float:
    """:math:`\\log f_j(y) = \\log\\min(h_j, \\mu_j(y))`, ``-inf`` where it is zero.

    Scalars only: an array argument would cost a reference count per call in this hot path.
    For a Gaussian, ``a`` is the centre and ``c`` is :math:`1/(2\\sigma^2)`.
    """
    if kind == GAUSS:
        dx = y - a
        q = -dx * dx * c
        return q if q < logh else logh
    v = trap_value(a, b, c, d, y)
    if v > h:
        v = h
    return math.log(v) if v > 0.0 else -math.inf


@inline_kernel
def _line(pars: NDArray[np.float64], j: int, rising: bool) -> tuple[float, float, bool]:
    """Slope and intercept of a trapezoid's rising or falling edge; False if it is vertical."""
    par = pars[j]
    if rising:
        if par[1] <= par[0]:
            return 0.0, 0.0, False
        s = 1.0 / (par[1] - par[0])
        return s, -par[0] * s, True
    if par[3] <= par[2]:
        return 0.0, 0.0, False
    s = -1.0 / (par[3] - par[2])
    return s, par[3] / (par[3] - par[2]), True


@kernel
def _gauss_line_roots(
    pars: NDArray[np.float64],
    g: int,
    slope: float,
    icpt: float,
    x0: float,
    x1: float,
    buf: NDArray[np.float64],
    n: int,
) -> int:
    """Append to ``buf`` the roots of ``gauss(y) - (slope y + icpt)`` on ``[x0, x1]``."""
    if x1 <= x0:
        return n
    step = (x1 - x0) / _BRACKET_STEPS
    a = x0
    fa = mf_value(GAUSS, pars, g, a) - (slope * a + icpt)
    for i in range(1, _BRACKET_STEPS + 1):
        b = x0 + i * step
        fb = mf_value(GAUSS, pars, g, b) - (slope * b + icpt)
        if fa == 0.0:
            buf[n] = a
            n += 1
        elif fa * fb < 0.0:
            lo, hi, flo = a, b, fa
            for _ in range(_BISECT_STEPS):
                mid = 0.5 * (lo + hi)
                fm = mf_value(GAUSS, pars, g, mid) - (slope * mid + icpt)
                if (fm < 0.0) == (flo < 0.0):
                    lo, flo = mid, fm
                else:
                    hi = mid
            buf[n] = 0.5 * (lo + hi)
            n += 1
        a, fa = b, fb
    return n


@inline_kernel
def _level_points(
    kind: int, p0: float, p1: float, p2: float, p3: float, level: float, loglevel: float
) -> tuple[float, float]:
    """The two points where a set (compiled row ``p0..p3``) equals ``level`` (0 < level <= 1)."""
    if kind == GAUSS:
        w = math.sqrt(-loglevel) / p3
        return p0 - w, p0 + w
    return p0 + (p1 - p0) * level, p3 - (p3 - p2) * level


@kernel
def _mixed_crossings(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    j: int,
    k: int,
    lo: float,
    hi: float,
    buf: NDArray[np.float64],
    n: int,
) -> int:
    """Append the points where the unclipped sets ``j`` and ``k``, not both Gaussian, meet."""
    if kinds[j] != GAUSS and kinds[k] != GAUSS:
        for ej in range(2):
            sj, bj, okj = _line(pars, j, ej == 0)
            for ek in range(2):
                sk, bk, okk = _line(pars, k, ek == 0)
                if okj and okk and sj != sk:
                    buf[n] = (bk - bj) / (sj - sk)
                    n += 1
        return n
    g, t = (j, k) if kinds[j] == GAUSS else (k, j)
    for edge in range(2):
        s, b, ok = _line(pars, t, edge == 0)
        if ok:
            x0 = max(lo, pars[t, 0] if edge == 0 else pars[t, 2])
            x1 = min(hi, pars[t, 1] if edge == 0 else pars[t, 3])
            n = _gauss_line_roots(pars, g, s, b, x0, x1, buf, n)
    return n


@kernel
def _collect(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    logh: NDArray[np.float64],
    half: NDArray[np.float64],
    act: NDArray[np.int64],
    n_act: int,
    lo: float,
    hi: float,
    buf: NDArray[np.float64],
    own: NDArray[np.int64],
) -> int:
    """Fill ``buf`` with every candidate kink of the envelope (module docstring).

    ``own[i]`` is a Gaussian set that passes through ``buf[i]``: the candidate is a kink only
    if that set is on the envelope there. Candidates of linear sets and of Gaussian-line
    crossings are marked ``_UNFILTERED`` and always kept: where a line's value is tiny, one
    rounding of the point's position changes its value by more than any relative tolerance,
    and a kink wrongly dropped would lose a whole piece.
    """
    n = 0
    for t in range(n_act):
        j = act[t]
        kj = kinds[j]
        tag = j if kj == GAUSS else _UNFILTERED
        p0, p1, p2, p3 = pars[j, 0], pars[j, 1], pars[j, 2], pars[j, 3]
        if kj != GAUSS:
            buf[n], buf[n + 1], buf[n + 2], buf[n + 3] = p0, p1, p2, p3
            own[n], own[n + 1], own[n + 2], own[n + 3] = tag, tag, tag, tag
            n += 4
        for u in range(n_act):
            k = act[u]
            # mu_j meets level h_k at a kink only where f_j's tail meets f_k's plateau,
            # which needs h_k < h_j; k == j gives f_j's own clip points.
            if (k == j or h[k] < h[j]) and (logh[k] < 0.0 or kj != GAUSS):
                y0, y1 = _level_points(kj, p0, p1, p2, p3, h[k], logh[k])
                both_gauss = k != j and kj == GAUSS and kinds[k] == GAUSS
                # Between Gaussians, the kink needs the point on k's plateau |y - c_k| <= w_k:
                # a cheap test that spares most candidates the envelope test.
                if not both_gauss or abs(y0 - pars[k, 0]) <= half[k] * _SLACK:
                    buf[n], own[n] = y0, tag
                    n += 1
                if not both_gauss or abs(y1 - pars[k, 0]) <= half[k] * _SLACK:
                    buf[n], own[n] = y1, tag
                    n += 1
            if u <= t:
                continue
            if kj == GAUSS and kinds[k] == GAUSS:
                # r_j |y - c_j| = r_k |y - c_k| with r = 1/(sigma sqrt 2): two linear roots,
                # kinks only where both tails are below their plateaus.
                rk, ck = pars[k, 3], pars[k, 0]
                y0 = (p3 * p0 + rk * ck) / (p3 + rk)
                if abs(y0 - p0) * _SLACK >= half[j] and abs(y0 - ck) * _SLACK >= half[k]:
                    buf[n], own[n] = y0, j
                    n += 1
                if p3 != rk:
                    y1 = (p3 * p0 - rk * ck) / (p3 - rk)
                    if abs(y1 - p0) * _SLACK >= half[j] and abs(y1 - ck) * _SLACK >= half[k]:
                        buf[n], own[n] = y1, j
                        n += 1
            else:
                n1 = n
                n = _mixed_crossings(kinds, pars, j, k, lo, hi, buf, n)
                for i in range(n1, n):
                    own[i] = _UNFILTERED
    return n


@inline_kernel
def _insert(buf: NDArray[np.float64], kept: int, y: float) -> int:
    """Insert ``y`` into the sorted prefix ``buf[:kept]`` (it never overtakes unread items)."""
    p = kept
    while p > 0 and buf[p - 1] > y:
        buf[p] = buf[p - 1]
        p -= 1
    buf[p] = y
    return kept + 1


@kernel
def _filter_sort(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    logh: NDArray[np.float64],
    act: NDArray[np.int64],
    n_act: int,
    lo: float,
    hi: float,
    buf: NDArray[np.float64],
    own: NDArray[np.int64],
    n: int,
) -> int:
    """Keep the candidates inside ``(lo, hi)`` that lie on the envelope; sort them in place."""
    kept = 0
    for i in range(n):
        y = buf[i]
        if not (lo < y < hi):
            continue
        j = own[i]
        if j == _UNFILTERED:
            kept = _insert(buf, kept, y)
            continue
        top_v = -math.inf
        for t in range(n_act):
            k = act[t]
            v = _log_f(kinds[k], pars[k, 0], pars[k, 1], pars[k, 2], pars[k, 3], h[k], logh[k], y)
            if v > top_v:
                top_v = v
        # Every kink of the envelope is a kink of, or a crossing with, the set on top; a
        # candidate whose set lies below the envelope cannot be one.
        v = _log_f(kinds[j], pars[j, 0], pars[j, 1], pars[j, 2], pars[j, 3], h[j], logh[j], y)
        if v >= top_v - _ON_ENVELOPE_TOL:
            kept = _insert(buf, kept, y)
    return kept


@inline_kernel
def _erf_difference(u: float, v: float) -> float:
    r""":math:`\operatorname{erf}(v) - \operatorname{erf}(u)` without cancellation in the tails.

    Beyond ~6 both erf values round to +-1 and their difference to 0, while the Gaussian's
    mass there is still far above the smallest double; the complementary function keeps it:
    :math:`\operatorname{erfc}(u) - \operatorname{erfc}(v)` for :math:`u \ge 0`, and the
    mirror image for :math:`v \le 0`.
    """
    if u >= 0.0:
        return math.erfc(u) - math.erfc(v)
    if v <= 0.0:
        return math.erfc(-v) - math.erfc(-u)
    return math.erf(v) - math.erf(u)


@inline_kernel
def _piece_moments(
    kind: int,
    p0: float,
    p1: float,
    p2: float,
    p3: float,
    hj: float,
    logh: float,
    a: float,
    b: float,
) -> tuple[float, float]:
    """Exact :math:`\\int_a^b f_j` and :math:`\\int_a^b y f_j` where ``f_j`` is one smooth piece.

    ``p0..p3`` is set ``j``'s compiled row; for a Gaussian ``(c, sigma, 1/(2 sigma^2),
    1/(sigma sqrt 2))``.
    """
    m = 0.5 * (a + b)
    if kind == GAUSS:
        c, sigma, k2, r = p0, p1, p2, p3
        # On the plateau (clipped, h_j < 1) the piece is the constant h_j.
        if logh < 0.0 and -(m - c) * (m - c) * k2 >= logh:
            return hj * (b - a), hj * (b - a) * m
        area = sigma * _SQRT_HALF_PI * _erf_difference((a - c) * r, (b - c) * r)
        ga = math.exp(-(a - c) * (a - c) * k2)
        gb = math.exp(-(b - c) * (b - c) * k2)
        return area, c * area + sigma * sigma * (ga - gb)
    fa = min(hj, trap_value(p0, p1, p2, p3, a))
    fm = min(hj, trap_value(p0, p1, p2, p3, m))
    fb = min(hj, trap_value(p0, p1, p2, p3, b))
    w = b - a
    # Simpson's rule: exact for the line f and the quadratic y f.
    return w * (fa + 4.0 * fm + fb) / 6.0, w * (a * fa + 4.0 * m * fm + b * fb) / 6.0


@inline_kernel
def _active(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    logh: NDArray[np.float64],
    half: NDArray[np.float64],
    act: NDArray[np.int64],
) -> int:
    """List the sets with a positive level in ``act``; store their log levels and, for
    Gaussians, the plateau half-width :math:`w_j = \\sigma_j\\sqrt{-2\\log h_j}`."""
    return _active_known(kinds, pars, h, logh, half, act, h, logh, 0)


@inline_kernel
def _active_known(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    logh: NDArray[np.float64],
    half: NDArray[np.float64],
    act: NDArray[np.int64],
    h0: NDArray[np.float64],
    logh0: NDArray[np.float64],
    n0: int,
) -> int:
    """:func:`_active`, taking :math:`\\log h_j` from ``logh0[k]`` where ``h0[k]`` (k < ``n0``)
    is the same number: the log levels of another output just defuzzified.

    With min-max inference and unit weights every level is one of the input memberships,
    so two rule bases over the same inputs share most of their levels (the paper's dKp and
    dKd share three of four); the same number has the same log, so nothing changes but the
    ``log`` calls saved.
    """
    n_act = 0
    for j in range(h.shape[0]):
        if h[j] > 0.0:
            known = False
            for k in range(n0):
                if h0[k] == h[j]:
                    logh[j] = logh0[k]
                    known = True
                    break
            if not known:
                logh[j] = math.log(h[j])
            half[j] = math.sqrt(-logh[j]) / pars[j, 3] if kinds[j] == GAUSS else 0.0
            act[n_act] = j
            n_act += 1
    return n_act


@inline_kernel
def active_sets(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    scr: CentroidScratch,
) -> int:
    """The sets with a positive level into ``scr.act``, their ``scr.logh`` and ``scr.half``.

    Returns how many there are (see :func:`_active`); what :func:`equal_gauss_centroid` reads.
    """
    return _active(kinds, pars, h, scr.logh, scr.half, scr.act)


@kernel
def general_centroid(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    lo: float,
    hi: float,
    scr: CentroidScratch,
) -> float:
    """:func:`centroid` by the candidate-kink method of the module docstring, for any sets.

    Same arguments and result as :func:`centroid`, which calls it unless the faster
    :func:`equal_gauss_centroid` applies. Writes every field of ``scr``.
    """
    buf, own, logh, half, act = scr.buf, scr.own, scr.logh, scr.half, scr.act
    n_act = _active(kinds, pars, h, logh, half, act)
    if n_act == 0:
        return 0.5 * (lo + hi)
    n = _collect(kinds, pars, h, logh, half, act, n_act, lo, hi, buf, own)
    n = _filter_sort(kinds, pars, h, logh, act, n_act, lo, hi, buf, own, n)
    area = 0.0
    moment = 0.0
    a = lo
    for i in range(n + 1):
        b = buf[i] if i < n else hi
        if b > a:
            m = 0.5 * (a + b)
            j = act[0]
            top_v = -math.inf
            for t in range(n_act):
                k = act[t]
                v = _log_f(
                    kinds[k], pars[k, 0], pars[k, 1], pars[k, 2], pars[k, 3], h[k], logh[k], m
                )
                if v > top_v:
                    j, top_v = k, v
            if top_v > -math.inf:
                da, dm = _piece_moments(
                    kinds[j], pars[j, 0], pars[j, 1], pars[j, 2], pars[j, 3], h[j], logh[j], a, b
                )
                area += da
                moment += dm
        a = b
    if area <= 0.0:
        return 0.5 * (lo + hi)
    return moment / area


@inline_kernel
def _right_slope(c: float, w: float, y: float) -> int:
    """Slope just right of ``y`` of :math:`F(y) = \\max(w, |y - c|)`: -1, 0 (plateau) or 1."""
    if y < c - w:
        return -1
    if y < c + w:
        return 0
    return 1


@inline_kernel
def equal_gauss_centroid(
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    lo: float,
    hi: float,
    scr: CentroidScratch,
    n_act: int,
) -> float:
    """:func:`centroid` when every set is a Gaussian of one sigma (``scr.logh``, ``scr.half``,
    ``scr.act`` filled by :func:`active_sets`, ``n_act > 0``); NaN if the sweep fails to close
    (never seen). Reads ``scr`` only.

    With one :math:`K = 1/(2\\sigma^2)`, :math:`\\min(h_j, \\mu_j(y)) = \\exp(-K F_j(y)^2)`
    with :math:`F_j(y) = \\max(w_j, |y - c_j|)`, :math:`w_j` the plateau half-width, so the
    envelope is :math:`\\exp(-K D^2)` with :math:`D = \\min_j F_j`: the lower envelope of
    flat-bottomed V's of slopes -1, 0, 1. It is swept left to right: on the current piece
    (set ``j``, slope ``s``) the next break is ``j``'s own kink or the first point where
    another :math:`F_k` drops below the piece, both in closed form (no root finding, no
    candidate list, no envelope tests, no sort). Each break's ``erfc`` and ``exp`` serve both
    pieces that meet there (:math:`|y - c|` is continuous across it), and a plateau edge needs
    no ``exp`` (the Gaussian equals :math:`h_k` there).
    """
    half, act = scr.half, scr.act
    sigma, r = pars[act[0], 1], pars[act[0], 3]
    # Crossings up to this far behind the sweep are rounding, not history: taken at once.
    eps = _SWEEP_BACK * (hi - lo)
    # The piece at lo: the lowest F, ties to the smallest slope (it stays lowest going right).
    j, s, best = act[0], 2, math.inf
    for u in range(n_act):
        k = act[u]
        fk = max(half[k], abs(lo - pars[k, 0]))
        sk = _right_slope(pars[k, 0], half[k], lo)
        if fk < best or (fk == best and sk < s):
            j, s, best = k, sk, fk
    # The break at y: erfc and exp of its scaled distance d_arg, each computed when needed.
    y, d_arg = lo, best * r
    have_e, have_g, e_y, g_y = False, False, 0.0, 0.0
    area = 0.0
    moment = 0.0
    for _ in range(_SWEEP_CAP_PER_SET * n_act + _SWEEP_CAP_PER_SET):
        cj, wj = pars[j, 0], half[j]
        # j's own next kink, then the earliest crossing by another set (its slope below s).
        t_next, j_next, s_next = math.inf, j, s + 1
        if s < 0:
            t_next = cj - wj
        elif s == 0:
            t_next = cj + wj
        if s >= 0:
            for u in range(n_act):
                k = act[u]
                if k == j:
                    continue
                ck, wk = pars[k, 0], half[k]
                if s == 0:
                    # A lower plateau's V is below the level on (ck - wj, ck + wj).
                    if wk >= wj or ck + wj <= y:
                        continue
                    t = ck - wj
                else:
                    # F_k - (y - cj) never increases: one crossing, on k's fall or plateau.
                    if ck <= cj:
                        continue
                    m = 0.5 * (cj + ck)
                    t = m if m <= ck - wk else cj + wk
                if t < y - eps:
                    continue
                t = max(t, y)
                sk = _right_slope(ck, wk, t)
                if t < t_next or (t == t_next and sk < s_next):
                    t_next, j_next, s_next = t, k, sk
        b = min(t_next, hi)
        if b > y:
            if s == 0:
                hj = h[j]
                area += hj * (b - y)
                moment += hj * (b - y) * 0.5 * (y + b)
                d_arg, g_y, have_g, have_e = wj * r, hj, True, False
            else:
                if not have_e:
                    e_y = math.erfc(d_arg)  # erfc: exact differences far out in the tails
                if not have_g:
                    g_y = math.exp(-d_arg * d_arg)
                d_b = abs(b - cj) * r
                e_b = math.erfc(d_b)
                g_b = math.exp(-d_b * d_b)
                da = sigma * _SQRT_HALF_PI * s * (e_y - e_b)
                area += da
                moment += cj * da + sigma * sigma * (g_y - g_b)
                d_arg, e_y, g_y, have_e, have_g = d_b, e_b, g_b, True, True
            y = b
        if t_next >= hi:
            if area <= 0.0:
                return 0.5 * (lo + hi)
            return moment / area
        j, s = j_next, s_next
        if s > 1:
            # A rising tail has no kink of its own: only a crossing can end it.
            return math.nan
    return math.nan


@inline_kernel
def _equal_gaussians(kinds: NDArray[np.int64], pars: NDArray[np.float64]) -> bool:
    """Whether every set is a Gaussian with the first one's sigma (bit for bit)."""
    for j in range(kinds.shape[0]):
        if kinds[j] != GAUSS or pars[j, 1] != pars[0, 1] or pars[j, 3] != pars[0, 3]:
            return False
    return True


@inline_kernel
def centroid(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    lo: float,
    hi: float,
    scr: CentroidScratch,
) -> float:
    """Exact continuous centroid of :math:`\\max_j \\min(h_j, \\mu_j)` over ``[lo, hi]``.

    .. math:: y^* = \\int_{lo}^{hi} y \\mu(y)\\,dy \\Big/ \\int_{lo}^{hi} \\mu(y)\\,dy

    ``scr`` (a :class:`CentroidScratch` for at least as many sets) is written.
    An empty output set (every level zero) gives the middle of the range, as MATLAB does.
    Gaussians of one sigma (the paper's outputs) take :func:`equal_gauss_centroid`, measured
    2.7x faster than :func:`general_centroid` in the scheduler; levels above 1 (never
    produced by inference) and a sweep that does not close fall back to the general method.
    """
    return centroid_after(kinds, pars, h, lo, hi, scr, h, scr.logh, 0)


@inline_kernel
def centroid_after(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    lo: float,
    hi: float,
    scr: CentroidScratch,
    h0: NDArray[np.float64],
    logh0: NDArray[np.float64],
    n0: int,
) -> float:
    """:func:`centroid`, right after another output's: its levels ``h0[:n0]`` and their logs
    ``logh0`` (that centroid's ``scr.logh``) spare the logs of equal levels
    (:func:`_active_known`); the same result, bit for bit. ``n0 = 0``: :func:`centroid`.
    """
    if _equal_gaussians(kinds, pars):
        n_act = 0
        top = 0.0
        for j in range(h.shape[0]):
            top = max(top, h[j])
        if top <= 1.0:
            n_act = _active_known(kinds, pars, h, scr.logh, scr.half, scr.act, h0, logh0, n0)
            if n_act == 0:
                return 0.5 * (lo + hi)
            y = equal_gauss_centroid(pars, h, lo, hi, scr, n_act)
            if not math.isnan(y):
                return y
    return general_centroid(kinds, pars, h, lo, hi, scr)


@inline_kernel
def centre_of_sets(
    h: NDArray[np.float64], centres: NDArray[np.float64], s0: int, s1: int, lo: float, hi: float
) -> float:
    """Eq. (21) over sets ``s0:s1``: :math:`y = \\sum_j h_j c_j / \\sum_j h_j`, the sets'
    centres :math:`c_j` weighted by their levels (index range, not views: no slicing cost)."""
    num = 0.0
    den = 0.0
    for j in range(s0, s1):
        num += h[j] * centres[j]
        den += h[j]
    if den <= 0.0:
        return 0.5 * (lo + hi)
    return num / den


@inline_kernel
def sampled_centroid(
    kinds: NDArray[np.int64],
    pars: NDArray[np.float64],
    h: NDArray[np.float64],
    lo: float,
    hi: float,
    n_points: int,
) -> float:
    """MATLAB's centroid, :math:`\\sum_i y_i\\mu(y_i) / \\sum_i \\mu(y_i)` on even samples."""
    num = 0.0
    den = 0.0
    step = (hi - lo) / (n_points - 1)
    for i in range(n_points):
        y = lo + i * step
        top = 0.0
        for j in range(h.shape[0]):
            if h[j] > top:
                v = min(h[j], mf_value(kinds[j], pars, j, y))
                if v > top:
                    top = v
        num += y * top
        den += top
    if den <= 0.0:
        return 0.5 * (lo + hi)
    return num / den
