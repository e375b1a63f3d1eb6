r"""Every metric of a run, defined once, computed from its recording.

A recording is the ``(n, N_COLUMNS)`` array of :mod:`bimanual.tick.step` (columns
:func:`~bimanual.tick.step.signal_slices`): row 0 the initial state at :math:`t = 0`, row
:math:`k` the state after tick :math:`k`, at :math:`t_k = k\,\Delta t`. Each metric below is a
small function of one or two signals with its formula and unit; :func:`run_metrics` evaluates
all of them over three windows and returns one flat ``dict[str, float]`` with stable names
(:data:`METRIC_NAMES`), the unit last in each name:

``all.<metric>``
    every row of the recording;
``startup.<metric>``
    the start-up window, rows with :math:`t < T_s` (:math:`T_s` = ``startup_s``, default
    1 s: the follower's transient from rest and, with the paper's step start, the
    operator's velocity jump at :math:`t = 0` settle within it);
``steady.<metric>``
    the steady window, rows with :math:`t \ge T_s`.

plus the paper's Fig. 7 pair under ``fig7.`` (whole run, the definitions
:class:`bimanual.sim.results.Results` reports, so the paper's numbers stay beside ours).

Names. Per window: ``n_samples`` (rows in the window) and ``duration_s`` (last instant minus
first); the distance error's ``mean_``/``var_distance_error`` (signed :math:`d`) and
``mean_``/``var_abs_distance_error`` (:math:`|d|`), ``rms_``, ``max_abs_distance_error_m``,
``distance_error_drift_m`` and ``_ratio`` (a least-squares line; with the operator's period
``period_s`` also ``distance_error_ramp_m`` and ``_ratio``, the line fitted jointly with the
operator's harmonics, which an oscillation at that period does not bias); the 3-D
``*_hand_to_hand_error_m``; the squeeze force's ``*_force_error_n``; ``joint_rms_error_rad``
(pooled) and ``joint<i>_rms_error_rad``; ``torque_rms_nm`` and ``torque_rate_rms_nm_per_s``,
pooled and per joint; the same two of the feedback torque, ``feedback_torque_rms_nm`` and
``feedback_torque_rate_rms_nm_per_s`` (the ``tau_fb`` column: the commanded torque less its
structure's feed-forward, :func:`bimanual.tick.step._feedback`; what the controller's own
law costs, which gravity and the model terms hide in the total). Units: ``_m``, ``_m2``,
``_n`` (newton), ``_rad``, ``_nm`` (newton metre), ``_nm_per_s``, ``_s``; ``_ratio`` and
``n_samples`` are dimensionless.

Conventions
-----------
- :math:`d` is the ``distance_error`` column, Fig. 7's :math:`(y^f - y^l) - p` [m].
- Means and variances are over a window's samples (instants), variances the population
  variance (:math:`1/n`, as :func:`numpy.var`).
- The torque in row :math:`k \ge 1` is the one applied over tick :math:`k`; row 0 holds no
  applied torque (the recorder writes zeros), so torque metrics (the feedback torque's too)
  use rows :math:`k \ge 1` and
  torque rates the differences of rows :math:`k - 1, k` with :math:`k \ge 2`, each rate
  counted in the window of its later row.
- A window with no samples (a run that ended early, before or at :math:`T_s`), or with too
  few for the metric (a rate needs two torques, a line fit two instants), gives NaN.
- A metric whose samples in the window hold any non-finite value (a diverged run's last
  rows) is NaN: no metric silently drops samples.

Each metric is described (key, unit, formula, caption) in :mod:`bimanual.metrics.descriptors`,
whose registry lists the names in order; a metric added there with its own kernel is
evaluated after the built-in ones, on each of its windows. ``Results.metrics()`` writes
:func:`run_metrics` into every ``summary.json``; from the package this module imports only
the descriptors, the recording's layout and the compiled evaluation of its windows
(:mod:`bimanual.metrics.window`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bimanual.metrics import descriptors
from bimanual.metrics.window import window_values
from bimanual.tick.step import N_COLUMNS, SIGNALS, signal_slices

Array = NDArray[np.float64]

#: Default end of the start-up window [s] (see the module docstring).
STARTUP_S = 1.0
#: Harmonics of the operator's frequency fitted with the ramp (:func:`distance_error_ramp`).
RAMP_HARMONICS = 2
#: The windows, in the order their names appear (:data:`~bimanual.metrics.descriptors.WINDOWS`).
WINDOWS = descriptors.WINDOWS
_N_COLUMNS = sum(width for _, width in SIGNALS)
#: Column slices of the recording's signals (its layout is fixed at import).
_SLICES = signal_slices()

_NAN = float("nan")


# --------------------------------------------------------------------------- sample statistics


def _finite_samples(x: Array) -> bool:
    """True if ``x`` has at least one sample and every value is finite."""
    return x.size > 0 and bool(np.all(np.isfinite(x)))


# Each statistic takes ``ok``, :func:`_finite_samples` of ``x`` when the caller knows it
# already (a window's metrics share their signals' checks), or None to check here.


def _ok(x: Array, ok: bool | None) -> bool:
    return _finite_samples(x) if ok is None else ok


def _mean(x: Array, ok: bool | None = None) -> float:
    """:math:`\\frac1n \\sum x_k`; NaN when empty or non-finite."""
    return float(np.mean(x)) if _ok(x, ok) else _NAN


def _var(x: Array, ok: bool | None = None) -> float:
    """:math:`\\frac1n \\sum (x_k - \\bar x)^2`; NaN when empty or non-finite."""
    return float(np.var(x)) if _ok(x, ok) else _NAN


def _rms(x: Array, ok: bool | None = None) -> float:
    """:math:`\\sqrt{\\frac1n \\sum x_k^2}` over every element; NaN when empty or non-finite."""
    return math.sqrt(float(np.mean(np.square(x)))) if _ok(x, ok) else _NAN


def _max_abs(x: Array, ok: bool | None = None) -> float:
    """:math:`\\max_k |x_k|`; NaN when empty or non-finite."""
    return float(np.max(np.abs(x))) if _ok(x, ok) else _NAN


def _column_rms(x: Array, finite: bool = False) -> tuple[float, Array]:
    """:func:`_rms` of all of ``x`` (n, m) and of each of its columns, shape (m,).

    A column with no samples or a non-finite one is NaN, and so is the pooled value if any
    column is (``finite``: the caller knows every value is finite). Each column's squares
    are summed contiguous and in row order, as :func:`_rms` sums one column alone, and the
    pooled squares in ``x``'s row-major order as :func:`_rms` sums ``x``: the values are the
    same to the bit, for one numpy call per step instead of one per joint.
    """
    if x.shape[0] == 0:
        return _NAN, np.full(x.shape[1], _NAN)
    squares = np.square(x)
    columns = np.sqrt(np.mean(np.ascontiguousarray(squares.T), axis=1))
    if finite:
        return math.sqrt(float(np.mean(squares))), columns
    finite_columns = np.isfinite(x).all(axis=0)
    columns[~finite_columns] = _NAN
    pooled = math.sqrt(float(np.mean(squares))) if finite_columns.all() else _NAN
    return pooled, columns


def _relative(value: float, mean_abs: float) -> float:
    """``value / mean_abs``; NaN unless ``mean_abs > 0`` (the drift and ramp ratios)."""
    return value / mean_abs if mean_abs > 0.0 else _NAN


# ------------------------------------------------------------------ distance error (Fig. 7)


def mean_distance_error(d: Array) -> float:
    r"""Mean of the signed distance error [m].

    .. math:: \bar d = \frac{1}{n} \sum_{k} d_k

    Parameters
    ----------
    d : ndarray, shape (n,)
        The distance error :math:`(y^f - y^l) - p` [m] of the window's instants.
    """
    return _mean(d)


def var_distance_error(d: Array) -> float:
    r"""Population variance of the signed distance error [m^2].

    .. math:: s^2_d = \frac{1}{n} \sum_{k} (d_k - \bar d)^2
    """
    return _var(d)


def mean_abs_distance_error(d: Array) -> float:
    r"""Mean of the distance error's magnitude [m].

    .. math:: \overline{|d|} = \frac{1}{n} \sum_{k} |d_k|
    """
    return _mean(np.abs(d))


def var_abs_distance_error(d: Array) -> float:
    r"""Population variance of the distance error's magnitude [m^2].

    .. math:: s^2_{|d|} = \frac{1}{n} \sum_{k} \left(|d_k| - \overline{|d|}\right)^2
    """
    return _var(np.abs(d))


def rms_distance_error(d: Array) -> float:
    r"""Root mean square of the distance error [m].

    .. math:: d_{rms} = \sqrt{\frac{1}{n} \sum_{k} d_k^2}
    """
    return _rms(d)


def max_abs_distance_error(d: Array) -> float:
    r"""Largest magnitude of the distance error [m].

    .. math:: d_{max} = \max_k |d_k|
    """
    return _max_abs(d)


def distance_error_drift(t: Array, d: Array) -> float:
    r"""Drift of the distance error over the window: fitted slope times window length [m].

    With :math:`\hat b` the slope of the least-squares line :math:`d \approx a + b t`,

    .. math:: \hat b = \frac{\sum_k (t_k - \bar t)(d_k - \bar d)}{\sum_k (t_k - \bar t)^2},
              \qquad \text{drift} = \hat b \,(t_{last} - t_{first})

    the change of :math:`d` the line predicts across the window. A ramping error (the
    reference's drift) shows as a drift comparable to :math:`\overline{|d|}`; an error that
    only oscillates has a drift near 0. NaN with fewer than two distinct instants.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Instants [s].
    d : ndarray, shape (n,)
        Distance error at those instants [m].
    """
    if not (_finite_samples(t) and _finite_samples(d)):
        return _NAN
    return _drift(t, d)


def _drift(t: Array, d: Array) -> float:
    """:func:`distance_error_drift` of finite, non-empty ``t`` and ``d``."""
    tc = t - np.mean(t)
    # products summed as numpy sums (pairwise), not by BLAS's dot, whose order is the
    # library's: the compiled window values take the same sums (bimanual.metrics.window)
    sxx = float(np.sum(tc * tc))
    if sxx == 0.0:
        return _NAN
    slope = float(np.sum(tc * (d - np.mean(d)))) / sxx
    return slope * float(t[-1] - t[0])


def distance_error_drift_ratio(t: Array, d: Array) -> float:
    r"""Drift relative to the mean error magnitude [-].

    .. math:: \rho = \frac{\text{drift}}{\overline{|d|}}

    Issue 12's done-criterion for the default reference form is :math:`|\rho| < 0.01` over the
    steady window. NaN when :math:`\overline{|d|} = 0` or either is NaN.
    """
    return _relative(distance_error_drift(t, d), mean_abs_distance_error(d))


def distance_error_ramp(
    t: Array, d: Array, period_s: float, harmonics: int = RAMP_HARMONICS
) -> float:
    r"""Ramp of the distance error over the window, separated from the operator's oscillation [m].

    :func:`distance_error_drift` fits a line alone, and the least-squares slope of an
    oscillation over a window is not zero: for :math:`A \sin(\omega t)` over :math:`M`
    periods it is about :math:`-6A/(\pi M)` across the window, whole periods or not. The
    ramp fits the line jointly with the operator's harmonics,

    .. math:: d \approx a + b\,(t - t_{first}) + \sum_{h=1}^{H}
              \left(c_h \cos h\omega t + s_h \sin h\omega t\right), \qquad
              \omega = 2\pi / T_{op},
              \qquad \text{ramp} = \hat b\,(t_{last} - t_{first})

    (:math:`T_{op}` = ``period_s``, :math:`H` = ``harmonics``), so that a periodic error at
    the operator's period has a ramp near 0 and a secular drift keeps its size. NaN when the
    window is shorter than one period or has too few samples.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Instants [s].
    d : ndarray, shape (n,)
        Distance error at those instants [m].
    period_s : float
        The operator's period :math:`T_{op}` [s] (``operator.period_s`` of a back-and-forth).
    harmonics : int, optional
        Harmonics :math:`H` of the operator's frequency fitted with the line (default 2).
    """
    if not (_finite_samples(t) and _finite_samples(d)) or not period_s > 0.0:
        return _NAN
    span = float(t[-1] - t[0])
    if span < period_s or t.size < 2 + 2 * harmonics + 1:
        return _NAN
    w = 2.0 * math.pi / period_s
    cols = [np.ones_like(t), t - t[0]]
    for h in range(1, harmonics + 1):
        cols += [np.cos(h * w * t), np.sin(h * w * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), d, rcond=None)
    return float(coef[1]) * span


def distance_error_ramp_ratio(
    t: Array, d: Array, period_s: float, harmonics: int = RAMP_HARMONICS
) -> float:
    r"""Ramp relative to the mean error magnitude [-]: :math:`\text{ramp} / \overline{|d|}`.

    Issue 12's done-criterion for the default reference form: :math:`< 0.01` in magnitude.
    """
    return _relative(distance_error_ramp(t, d, period_s, harmonics), mean_abs_distance_error(d))


def fig7_mean_error(d: Array) -> float:
    r"""The paper's Fig. 7 "mean of error" as this project reports it: :math:`\overline{|d|}` [m].

    .. math:: \overline{|d|} = \frac{1}{n} \sum_k |d_k|

    The paper prints no definition; :class:`bimanual.sim.results.Results` reports the mean
    magnitude, and so does this name, over the whole run.
    """
    return mean_abs_distance_error(d)


def fig7_variance(d: Array) -> float:
    r"""The paper's Fig. 7 "variance" as this project reports it: :math:`s^2_d` [m^2].

    .. math:: s^2_d = \frac{1}{n} \sum_k (d_k - \bar d)^2

    Note this is the variance of the *signed* error while :func:`fig7_mean_error` is the mean
    of its *magnitude* (two different quantities, kept as reported so the numbers compare);
    the consistent pairs are ``mean_/var_distance_error`` and ``mean_/var_abs_distance_error``.
    """
    return var_distance_error(d)


# ------------------------------------------------------------------- hand-to-hand, 3-D


def hand_to_hand_error(hand_l: Array, hand_f: Array, relative0: Array) -> Array:
    r"""Magnitude of the 3-D hand-to-hand error at each instant [m].

    .. math:: \varepsilon_k = \left\| (X^f_k - X^l_k) - (X^f_0 - X^l_0) \right\|_2

    the follower hand's position relative to the leader's against its initial value, in
    every direction (the Fig. 7 error is this vector's component along the hands' line).

    Parameters
    ----------
    hand_l, hand_f : ndarray, shape (n, 3)
        Leader and follower hand positions [m].
    relative0 : ndarray, shape (3,)
        The initial relative position :math:`X^f_0 - X^l_0` [m].
    """
    return np.asarray(np.linalg.norm((hand_f - hand_l) - relative0, axis=1), dtype=np.float64)


def mean_hand_to_hand_error(eps: Array) -> float:
    r"""Mean 3-D hand-to-hand error [m]: :math:`\bar\varepsilon = \frac1n \sum_k \varepsilon_k`."""
    return _mean(eps)


def rms_hand_to_hand_error(eps: Array) -> float:
    r"""RMS 3-D hand-to-hand error [m]: :math:`\sqrt{\frac1n \sum_k \varepsilon_k^2}`."""
    return _rms(eps)


def max_hand_to_hand_error(eps: Array) -> float:
    r"""Largest 3-D hand-to-hand error [m]: :math:`\max_k \varepsilon_k`."""
    return _max_abs(eps)


# ------------------------------------------------------------------------- squeeze force


def force_error(force: Array, force0: float | Array) -> Array:
    r"""Squeeze-force error at each instant [N].

    .. math:: \phi_k = F_k - F_0

    with :math:`F` the ball's contact force magnitude (``contact_force``) and :math:`F_0` its
    initial value: positive when the ball is squeezed harder than at the start.
    """
    return force - force0


def mean_force_error(phi: Array) -> float:
    r"""Mean signed squeeze-force error [N]: :math:`\bar\phi = \frac1n \sum_k \phi_k`."""
    return _mean(phi)


def rms_force_error(phi: Array) -> float:
    r"""RMS squeeze-force error [N]: :math:`\sqrt{\frac1n \sum_k \phi_k^2}`."""
    return _rms(phi)


def max_abs_force_error(phi: Array) -> float:
    r"""Largest squeeze-force error magnitude [N]: :math:`\max_k |\phi_k|`."""
    return _max_abs(phi)


# ------------------------------------------------------------------- joints and torque


def joint_rms_error(e: Array) -> Array:
    r"""RMS joint tracking error of each joint [rad], shape (7,).

    .. math:: e^{(i)}_{rms} = \sqrt{\frac{1}{n} \sum_k \left(e^{(i)}_k\right)^2},
              \qquad e = q_d - q^f

    NaN for a joint with no samples or a non-finite one.
    """
    return _column_rms(e)[1]


def pooled_rms(x: Array) -> float:
    r"""RMS over every joint and instant (unit of ``x``).

    .. math:: x_{rms} = \sqrt{\frac{1}{7n} \sum_k \sum_i \left(x^{(i)}_k\right)^2}
              = \sqrt{\frac17 \sum_i \left(x^{(i)}_{rms}\right)^2}
    """
    return _rms(x)


def torque_rms(tau: Array) -> Array:
    r"""RMS applied torque of each joint [N m], shape (7,): the effort.

    .. math:: \tau^{(i)}_{rms} = \sqrt{\frac{1}{n} \sum_k \left(\tau^{(i)}_k\right)^2}
    """
    return _column_rms(tau)[1]


def torque_rate(tau: Array, dt: float) -> Array:
    r"""Rate of the applied torque between consecutive ticks [N m/s], shape (n - 1, 7).

    .. math:: \dot\tau_k = \frac{\tau_k - \tau_{k-1}}{\Delta t}

    Parameters
    ----------
    tau : ndarray, shape (n, 7)
        Applied torques of consecutive ticks [N m].
    dt : float
        Control period :math:`\Delta t` [s].
    """
    return np.diff(tau, axis=0) / dt


def feedback_torque(tau_cmd: Array, tau_ff: Array) -> Array:
    r"""The feedback torque [N m], shape (n, 7): the command less its feed-forward.

    .. math:: \tau_{fb} = \tau^{ref} - \tau_{ff}

    e.g. for Eq. (15), :math:`\tau_{ff} = M(q_d)\ddot q_d + C(q_d, \dot q_d)\dot q_d
    + G(q_d) + J^T F^f` and :math:`\tau_{fb} = K_p e + K_d \dot e`; the recording's
    ``tau_fb`` column holds it for every structure (:func:`bimanual.tick.step._feedback`).
    Its RMS and its rate's RMS are :func:`torque_rms` and :func:`torque_rate_rms` of it.
    """
    return np.asarray(tau_cmd, dtype=np.float64) - np.asarray(tau_ff, dtype=np.float64)


def torque_rate_rms(rate: Array) -> Array:
    r"""RMS torque rate of each joint [N m/s], shape (7,): the chatter a real motor pays for.

    .. math:: \dot\tau^{(i)}_{rms} = \sqrt{\frac{1}{m} \sum_k \left(\dot\tau^{(i)}_k\right)^2}
    """
    return _column_rms(rate)[1]


# --------------------------------------------------------------------------- entry point


@dataclass(frozen=True)
class Initial:
    """The initial values the error metrics are measured against.

    Attributes
    ----------
    relative_position_m : ndarray, shape (3,)
        :math:`X^f_0 - X^l_0`, the follower hand relative to the leader's at the start [m].
    contact_force_n : float
        :math:`F_0`, the ball's contact force at the start [N].
    """

    relative_position_m: Array
    contact_force_n: float

    @classmethod
    def from_recording(cls, data: Array) -> Initial:
        """Row 0 of a recording (NaN values for an empty one)."""
        if len(data) == 0:
            return cls(np.full(3, _NAN), _NAN)
        sl = _SLICES
        row = data[0]
        rel = row[sl["hand_f"]] - row[sl["hand_l"]]
        return cls(np.asarray(rel, dtype=np.float64), float(row[sl["contact_force"]][0]))


def _columns(data: Array, name: str) -> Array:
    """Signal ``name`` of ``data``: (n,) for a scalar signal, (n, width) otherwise."""
    block = data[:, _SLICES[name]]
    return block[:, 0] if block.shape[1] == 1 else block


def _window_rows(t: Array, dt: float, startup_s: float) -> dict[str, NDArray[np.bool_]]:
    """Row masks of the windows; the boundary is taken half a tick early against rounding."""
    early = t < startup_s - 0.5 * dt
    return {"all": np.ones_like(early), "startup": early, "steady": ~early}


@dataclass(frozen=True)
class _Signals:
    """The signals the metrics read, one value per row of a recording (or of a window).

    The errors against the initial values are evaluated once for the whole run and the rows
    of each window taken from them: both are row by row, so the values are those of the
    window's rows evaluated alone. ``finite``: every value of every signal is finite (a run
    that did not diverge), so that no window's metric needs to check its samples again.
    """

    t: Array  # (n,) [s]
    d: Array  # (n,) distance error [m]
    eps: Array  # (n,) 3-D hand-to-hand error [m]
    phi: Array  # (n,) squeeze-force error [N]
    e: Array  # (n, 7) joint error [rad]
    tau: Array  # (n, 7) applied torque [N m]; row 0 holds none (see :meth:`window`)
    rate: Array  # (n - 1, 7) torque rate [N m/s]; rate j belongs to row j + 1
    fb: Array  # (n, 7) feedback torque [N m], rows as tau's
    fb_rate: Array  # (n - 1, 7) its rate [N m/s], as rate
    finite: bool

    @classmethod
    def of(cls, data: Array, dt: float, initial: Initial) -> _Signals:
        """The signals of a whole recording, each a contiguous copy of its columns."""
        tau = np.ascontiguousarray(_columns(data, "tau"))
        fb = np.ascontiguousarray(_columns(data, "tau_fb"))
        signals = {
            "t": np.ascontiguousarray(_columns(data, "t")),
            "d": np.ascontiguousarray(_columns(data, "distance_error")),
            "eps": hand_to_hand_error(
                _columns(data, "hand_l"), _columns(data, "hand_f"), initial.relative_position_m
            ),
            "phi": force_error(_columns(data, "contact_force"), initial.contact_force_n),
            "e": np.ascontiguousarray(_columns(data, "e")),
            "tau": tau,
            "rate": torque_rate(tau, dt),
            "fb": fb,
            "fb_rate": torque_rate(fb, dt),
        }
        finite = all(bool(np.isfinite(x).all()) for x in signals.values())
        return cls(**signals, finite=finite)

    def ok(self, x: Array) -> bool:
        """:func:`_finite_samples` of one of the signals (or of a function of them)."""
        return x.size > 0 if self.finite else _finite_samples(x)

    def window(self, rows: NDArray[np.bool_]) -> _Signals:
        """The window's rows: torques of rows >= 1, and the rates whose later row is in it.

        A window of consecutive rows (every window of :func:`run_metrics`) is taken as views.
        """
        applied = rows.copy()
        applied[:1] = False
        # rate j is (tau[j + 1] - tau[j]) / dt, counted in the window of its later row j + 1;
        # rate 0 (from row 0, which holds no applied torque) never
        later = rows[1:].copy()
        later[:1] = False
        at, at_tau, at_rate = _index(rows), _index(applied), _index(later)
        return _Signals(
            t=self.t[at],
            d=self.d[at],
            eps=self.eps[at],
            phi=self.phi[at],
            e=self.e[at],
            tau=self.tau[at_tau],
            rate=self.rate[at_rate],
            fb=self.fb[at_tau],
            fb_rate=self.fb_rate[at_rate],
            finite=self.finite,
        )


def _index(rows: NDArray[np.bool_]) -> slice | NDArray[np.bool_]:
    """``rows`` as a slice when its rows are consecutive (or none), else the mask itself."""
    where = np.flatnonzero(rows)
    if where.size == 0:
        return slice(0, 0)
    first, last = int(where[0]), int(where[-1])
    return slice(first, last + 1) if last - first + 1 == where.size else rows


def _distance_metrics(w: _Signals) -> dict[str, float]:
    """The distance error's metrics; each equal to its function's above (one check of d)."""
    t, d = w.t, w.d
    ok = w.ok(d)
    abs_d = np.abs(d)
    mean_abs = _mean(abs_d, ok)
    drift = _drift(t, d) if ok and w.ok(t) else _NAN
    return {
        "mean_distance_error_m": _mean(d, ok),
        "var_distance_error_m2": _var(d, ok),
        "mean_abs_distance_error_m": mean_abs,
        "var_abs_distance_error_m2": _var(abs_d, ok),
        "rms_distance_error_m": _rms(d, ok),
        "max_abs_distance_error_m": _max_abs(abs_d, ok),
        "distance_error_drift_m": drift,
        "distance_error_drift_ratio": _relative(drift, mean_abs),
    }


def _hand_and_force_metrics(w: _Signals) -> dict[str, float]:
    eps, phi = w.eps, w.phi
    ok_eps, ok_phi = w.ok(eps), w.ok(phi)
    return {
        "mean_hand_to_hand_error_m": _mean(eps, ok_eps),
        "rms_hand_to_hand_error_m": _rms(eps, ok_eps),
        "max_hand_to_hand_error_m": _max_abs(eps, ok_eps),
        "mean_force_error_n": _mean(phi, ok_phi),
        "rms_force_error_n": _rms(phi, ok_phi),
        "max_abs_force_error_n": _max_abs(phi, ok_phi),
    }


def _per_joint(pooled_name: str, name: str, x: Array, finite: bool) -> dict[str, float]:
    """``pooled_name``, the RMS of all joints pooled, and ``joint<i>_<name>`` of each."""
    pooled, columns = _column_rms(x, finite)
    out = {pooled_name: pooled}
    out.update({f"joint{i}_{name}": float(v) for i, v in enumerate(columns)})
    return out


def _joint_and_torque_metrics(w: _Signals) -> dict[str, float]:
    return {
        **_per_joint("joint_rms_error_rad", "rms_error_rad", w.e, w.finite),
        **_per_joint("torque_rms_nm", "torque_rms_nm", w.tau, w.finite),
        **_per_joint("torque_rate_rms_nm_per_s", "torque_rate_rms_nm_per_s", w.rate, w.finite),
        **_per_joint("feedback_torque_rms_nm", "feedback_torque_rms_nm", w.fb, w.finite),
        **_per_joint(
            "feedback_torque_rate_rms_nm_per_s",
            "feedback_torque_rate_rms_nm_per_s",
            w.fb_rate,
            w.finite,
        ),
    }


def _ramp_metrics(t: Array, d: Array, period_s: float, mean_abs: float) -> dict[str, float]:
    ramp = distance_error_ramp(t, d, period_s)
    return {"distance_error_ramp_m": ramp, "distance_error_ramp_ratio": _relative(ramp, mean_abs)}


def _metrics_of(w: _Signals, period_s: float | None) -> dict[str, float]:
    """Every per-window metric of the window's signals ``w`` (see :func:`window_metrics`)."""
    distance = _distance_metrics(w)
    return {
        "n_samples": float(w.t.size),
        "duration_s": float(w.t[-1] - w.t[0]) if w.t.size else _NAN,
        **distance,
        **_hand_and_force_metrics(w),
        **_joint_and_torque_metrics(w),
        **(
            {}
            if period_s is None
            else _ramp_metrics(w.t, w.d, period_s, distance["mean_abs_distance_error_m"])
        ),
    }


def window_metrics(
    data: Array,
    dt: float,
    rows: NDArray[np.bool_],
    initial: Initial,
    period_s: float | None = None,
) -> dict[str, float]:
    """Every per-window metric over the rows ``rows`` of ``data`` (names without the prefix).

    Parameters
    ----------
    data : ndarray, shape (n, N_COLUMNS)
        The whole recording (row 0 the initial state).
    dt : float
        Control period [s].
    rows : ndarray of bool, shape (n,)
        The window's rows.
    initial : Initial
        The initial values the hand-to-hand and force errors are measured against.
    period_s : float, optional
        The operator's period [s]: adds the :data:`RAMP_NAMES` (none without it).
    """
    return _metrics_of(_Signals.of(data, dt, initial).window(rows), period_s)


def run_metrics(
    data: Array,
    dt: float,
    *,
    startup_s: float = STARTUP_S,
    initial: Initial | None = None,
    period_s: float | None = None,
) -> dict[str, float]:
    """Every metric of a recording, flat: ``<window>.<metric>`` and ``fig7.<metric>``.

    Parameters
    ----------
    data : ndarray, shape (n, N_COLUMNS)
        A recording (columns :func:`bimanual.tick.step.signal_slices`, row 0 the initial
        state), possibly of a run that ended early.
    dt : float
        Control period [s] (the torque rate's difference quotient, the window boundary's
        rounding).
    startup_s : float, optional
        End of the start-up window [s], default :data:`STARTUP_S` (1 s). The steady window is
        the rest of the run; 0 (or less) puts every row in it, a value past the run's end
        every row in the start-up window.
    initial : Initial, optional
        Initial values of the hand-to-hand and force errors; default row 0 of ``data``.
    period_s : float, optional
        The operator's period [s], when it has one: each window then adds the ramp of the
        distance error, :data:`RAMP_NAMES` (:func:`distance_error_ramp`), after the others.

    Returns
    -------
    dict of str to float
        Names :data:`METRIC_NAMES` (plus the ramp's with ``period_s``), in that order; NaN
        where a window holds no samples, too few, or non-finite ones (see the module
        docstring).
    """
    if data.ndim != 2 or data.shape[1] != _N_COLUMNS:
        raise ValueError(f"metrics: expected a (n, {_N_COLUMNS}) recording, got {data.shape}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"metrics: dt must be a finite number > 0 s, got {dt}")
    if not math.isfinite(startup_s):
        raise ValueError(f"metrics: startup_s must be finite, got {startup_s}")
    initial = Initial.from_recording(data) if initial is None else initial
    values = _compiled_values(data, dt, startup_s, initial) if len(data) else None
    if values is None:
        out = _checked_run_metrics(data, dt, startup_s, initial, period_s)
    else:
        out = _with_ramps(values, period_s)
    extra = descriptors.added()
    return _with_added(out, extra, data, dt, startup_s, period_s) if extra else out


def _with_added(
    out: dict[str, float],
    extra: tuple[descriptors.Metric, ...],
    data: Array,
    dt: float,
    startup_s: float,
    period_s: float | None,
) -> dict[str, float]:
    """The built-in metrics ``out`` with the added ones' (their kernels on each of their
    windows), in :func:`~bimanual.metrics.descriptors.flat_names`' order."""
    rows = _window_rows(data[:, _SLICES["t"].start], dt, startup_s)
    for metric in extra:
        if metric.periodic and period_s is None:
            continue
        for window in metric.windows:
            assert callable(metric.kernel)
            out[f"{window}.{metric.name}"] = float(metric.kernel(data, rows[window], dt))
    return {name: out[name] for name in descriptors.flat_names(period_s is not None)}


def _checked_run_metrics(
    data: Array, dt: float, startup_s: float, initial: Initial, period_s: float | None
) -> dict[str, float]:
    """:func:`run_metrics` of one recording, each statistic checking its own samples."""
    signals = _Signals.of(data, dt, initial)
    windows = {
        window: _metrics_of(signals.window(rows), period_s)
        for window, rows in _window_rows(signals.t, dt, startup_s).items()
    }
    # Fig. 7's pair over the whole run are the "all" window's values of the same functions
    # (fig7_mean_error, fig7_variance) of the same samples.
    whole = windows["all"]
    out = {
        "fig7.mean_error_m": whole["mean_abs_distance_error_m"],
        "fig7.variance_m2": whole["var_distance_error_m2"],
    }
    for window, metrics in windows.items():
        out.update(zip(_prefixed(window, tuple(metrics)), metrics.values(), strict=True))
    return out


@functools.lru_cache(maxsize=64)
def _prefixed(window: str, names: tuple[str, ...]) -> tuple[str, ...]:
    """``<window>.<name>`` of each of ``names`` (the same few tuples every run)."""
    return tuple(f"{window}.{name}" for name in names)


@dataclass(frozen=True)
class _WindowValues:
    """The values of one run's windows, from the compiled evaluation (:func:`_compiled_values`).

    ``windows``: per window (:data:`WINDOWS`' order) its values but the ramp's, in
    :data:`_WINDOW_NAMES`' order, and the window's instants and distance errors (the ramp's
    fit, per run, needs them).
    """

    windows: list[tuple[list[float], Array, Array]]


def _with_ramps(computed: _WindowValues, period_s: float | None) -> dict[str, float]:
    """A run's flat metrics from its window values, the ramps fitted if periodic."""
    values: list[float] = []
    for own, t, d in computed.windows:
        values += own
        if period_s is not None:
            mean_abs = own[_MEAN_ABS]
            values += _ramp_metrics(t, d, period_s, mean_abs).values()
    whole = computed.windows[0][0]
    flat = [whole[_MEAN_ABS], whole[_VAR_D], *values]
    return dict(zip(_flat_names(period_s is not None), flat, strict=True))


def _compiled_values(
    data: Array, dt: float, startup_s: float, initial: Initial
) -> _WindowValues | None:
    """The run's window values from :func:`~bimanual.metrics.window.window_values`, or
    None for a run it does not evaluate (a non-finite signal, an empty window, or a window
    whose rows are not consecutive)."""
    t = data[:, _SLICES["t"].start]
    bounds = []
    for rows in _window_rows(t, dt, startup_s).values():
        at = _index(rows)
        if not isinstance(at, slice) or at.stop <= at.start:
            return None
        bounds.append((at.start, at.stop))
    values = window_values(
        np.ascontiguousarray(data),
        _READ_COLUMNS,
        np.ascontiguousarray(initial.relative_position_m, dtype=np.float64),
        float(initial.contact_force_n),
        dt,
        np.array(bounds, dtype=np.int64),
    )
    if values.shape[0] == 0:
        return None
    d = data[:, _SLICES["distance_error"].start]
    per_window = zip(values.tolist(), bounds, strict=True)
    return _WindowValues([(v, t[a:b], d[a:b]) for v, (a, b) in per_window])


#: First columns of the signals :func:`~bimanual.metrics.window.window_values` reads.
_READ = ("t", "distance_error", "hand_l", "hand_f", "contact_force", "e", "tau", "tau_fb")
_READ_COLUMNS = np.array([_SLICES[name].start for name in _READ], dtype=np.int64)


def compile_window_values() -> None:
    """Compile (or load from numba's cache) the runs' window values, on a 3-row recording.

    ``reproduce``'s compile stage calls it: left to the first run's metrics, its compilation
    took 11 s of CPU in each worker process that evaluated a run first, two at once, after
    the stage had ended.
    """
    data = np.zeros((3, N_COLUMNS))
    bounds = np.array([[0, 3]], dtype=np.int64)
    window_values(data, _READ_COLUMNS, np.zeros(3), 0.0, 1e-3, bounds)


def _window_names(periodic: bool) -> tuple[str, ...]:
    """:func:`_metrics_of`'s names, in order, with the ramp's (``periodic``) or not."""
    z = np.zeros(3)
    j3, j2 = np.zeros((3, 7)), np.zeros((2, 7))
    signals = _Signals(z, z, z, z, j3, j3, j2, j3, j2, True)
    return tuple(_metrics_of(signals, 1.0 if periodic else None))


@functools.cache
def _flat_names(periodic: bool) -> tuple[str, ...]:
    """The built-in names of :func:`run_metrics`, in order, with the ramps' (``periodic``)
    or not: :func:`~bimanual.metrics.descriptors.flat_names` of the built-in metrics."""
    return descriptors.flat_names(periodic, with_added=False)


#: A window's names but the ramp's: the order of :func:`~bimanual.metrics.window
#: .window_values`' values.
_WINDOW_NAMES = _window_names(False)
#: Positions there of the mean |d| and of the variance of d (the ramp's ratio, Fig. 7's pair).
_MEAN_ABS = _WINDOW_NAMES.index("mean_abs_distance_error_m")
_VAR_D = _WINDOW_NAMES.index("var_distance_error_m2")


#: Every name :func:`run_metrics` returns without a period, in order (derived from it).
METRIC_NAMES: tuple[str, ...] = tuple(run_metrics(np.zeros((1, _N_COLUMNS)), 1.0))
#: The per-window names :func:`run_metrics` adds with the operator's period ``period_s``.
RAMP_NAMES = ("distance_error_ramp_m", "distance_error_ramp_ratio")
