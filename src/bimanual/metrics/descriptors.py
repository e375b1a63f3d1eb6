r"""Every metric of a run described once: its key, unit, formula, window, caption and kernel.

A :class:`Metric` is what every consumer of a metric reads: ``summary.json``'s keys
(:func:`flat_names`, written by :func:`bimanual.metrics.offline.run_metrics`), the fields of
:class:`bimanual.experiments.comparison.RunSummary` and its ``HEADLINE_METRICS``
(:func:`headline`), the reproduction's compared statistics (:func:`reported`) and the
reports' captions (:meth:`Metric.caption_in`). The registry (:func:`register`,
:func:`unregister`, :func:`metrics`) holds the built-in metrics of
:mod:`bimanual.metrics.offline`, in the order ``summary.json`` lists them; a metric added
with a ``kernel`` (a function of the recording and a window's rows) and, for streamed runs,
a ``running`` form reaches all of them with no other edit:

.. code-block:: python

    register(Metric(
        "follower_peak_speed_m_per_s", "m/s",
        r"\max_k \lVert X^f_k - X^f_{k-1} \rVert / \Delta t",
        "follower hand's peak speed", kernel=peak_speed, running=PeakSpeed,
        headline=("steady",),
    ))

Keys. A per-window metric ``name`` is written as ``<window>.<name>`` for each of its
``windows`` (``all``, ``startup``, ``steady``: :data:`WINDOW_TEXT`); a per-joint one
(``per_joint``) adds ``joint<i>_<per_joint>`` after it. The paper's Fig. 7 pair are the
``fig7`` window's. :data:`PAPER_MEASURES` are the paper's whole-run statistics that
``summary.json`` keeps under their original names (``distance_error.mean_abs_m``, ...) and
:class:`~bimanual.experiments.comparison.RunSummary` carries first.

The kernels of the built-in metrics are named (``kernel`` a dotted name into
:mod:`bimanual.metrics.offline`, whose compiled windows evaluate them), an added metric's
is its function; an added metric that every run should have is registered at the end of
this module (or by a module of :mod:`bimanual.metrics` that its ``__init__`` imports),
before :mod:`~bimanual.metrics.offline` lists the names.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, overload

import numpy as np
from numpy.typing import NDArray

from bimanual.operator.reactive import trace_slices

Array = NDArray[np.float64]
Rows = NDArray[np.bool_]

#: The windows of a run, in the order ``summary.json`` lists them, and what each is.
WINDOW_TEXT = {
    "all": "whole run",
    "startup": "start-up window",
    "steady": "steady window",
}
WINDOWS = tuple(WINDOW_TEXT)
#: The paper's Fig. 7 pair, over the whole run (listed first in ``summary.json``).
FIG7 = "fig7"


class WindowKernel(Protocol):
    """An added metric's value over one window: ``kernel(data, rows, dt)``.

    ``data``: the whole recording ``(n, N_COLUMNS)`` (row 0 the initial state); ``rows``:
    the window's rows (a boolean mask, shape (n,)); ``dt``: the control period [s]. NaN for
    a window with too few or non-finite samples.
    """

    def __call__(self, data: Array, rows: Rows, dt: float) -> float: ...


class RunningKernel(Protocol):
    """An added metric accumulated chunk by chunk (:mod:`bimanual.metrics.running`).

    Made per window with the control period (``running(dt)``); ``add(block, keep)`` gets
    every block of the recording in order (row 0 first) and the mask of its rows in the
    window; ``value()`` the metric at the end, equal to the kernel's on the whole recording.
    """

    def add(self, block: Array, keep: Rows) -> None: ...

    def value(self) -> float: ...


@dataclass(frozen=True)
class Metric:
    r"""One metric of a run: what every consumer needs of it.

    Attributes
    ----------
    name : str
        Its key in a window (``summary.json``'s ``metrics`` holds ``<window>.<name>``); the
        unit last (``_m``, ``_m2``, ``_n``, ``_rad``, ``_nm``, ``_nm_per_s``, ``_s``;
        ``_ratio`` and ``n_samples`` dimensionless).
    unit : str
        The unit as the reports print it (``"m"``, ``"m^2"``, ``"N m/s"``, ``"-"``).
    formula : str
        The definition in LaTeX (:math:`d` the distance error, :math:`k` the window's rows).
    caption : str
        What a report's table calls it (the window and unit are added, :meth:`caption_in`).
    kernel : str or WindowKernel
        How it is computed: a built-in's definition by dotted name (evaluated by
        :func:`bimanual.metrics.offline.run_metrics`'s compiled windows), or an added
        metric's function of the recording (:class:`WindowKernel`).
    windows : tuple of str
        The windows it is evaluated over (:data:`WINDOWS`, or :data:`FIG7`).
    equation : str or None
        The paper's equation or figure it belongs to, where it has one.
    lower_is_better : bool or None
        True for an error or an effort; None for a count or a signed quantity.
    magnitude : bool
        Compared by its absolute value (a signed drift: -1 mm is not better than +0.1 mm).
    headline : tuple of str
        The windows whose value a ``RunSummary`` carries (field ``<window>_<name>``) and
        ``bimanual compare`` pairs.
    reported : bool
        Whether the reproduction's paired statistics and report tables include its headline
        windows.
    per_joint : str or None
        ``joint<i>_<per_joint>`` (i = 0..6) follow the pooled value: the same per joint.
    periodic : bool
        Only with a periodic operator (the ramp: ``run_metrics(period_s=...)``).
    running : callable or None
        An added metric's running form, ``running(dt)`` a :class:`RunningKernel`; without
        one a streamed run writes it as null.
    """

    name: str
    unit: str
    formula: str
    caption: str
    kernel: str | WindowKernel
    windows: tuple[str, ...] = WINDOWS
    equation: str | None = None
    lower_is_better: bool | None = True
    magnitude: bool = False
    headline: tuple[str, ...] = ()
    reported: bool = True
    per_joint: str | None = None
    periodic: bool = False
    running: Callable[[float], RunningKernel] | None = None

    @property
    def builtin(self) -> bool:
        """Evaluated by the built-in windows (its kernel a name), not by its own function."""
        return isinstance(self.kernel, str)

    def names(self) -> tuple[str, ...]:
        """Its keys within a window: the name, then the per-joint ones."""
        if self.per_joint is None:
            return (self.name,)
        return (self.name, *(f"joint{i}_{self.per_joint}" for i in range(7)))

    def caption_in(self, window: str) -> str:
        """The caption of its value over ``window``: ``"mean |d|, steady window [m]"``."""
        return f"{self.caption}, {WINDOW_TEXT.get(window, window)} [{self.unit}]"


@dataclass(frozen=True)
class PaperMeasure:
    """One of the paper's whole-run statistics, as ``summary.json`` keeps it by its old name.

    Attributes
    ----------
    field : str
        Its ``RunSummary`` field (a column of ``runs.csv``).
    key : str
        Where ``Results.metrics()`` writes it: ``group.name`` (``distance_error.mean_abs_m``).
    unit, formula, caption, equation
        As :class:`Metric`'s.
    compared : bool
        ``bimanual compare`` pairs it; ``reported``: so does the reproduction.
    pooled : bool
        The key holds one value per joint and the field is their RMS,
        :math:`\\sqrt{\\frac17 \\sum_i x_i^2}`.
    """

    field: str
    key: str
    unit: str
    formula: str
    caption: str
    equation: str | None = None
    compared: bool = True
    reported: bool = False
    pooled: bool = False

    def caption_in(self) -> str:
        """Its caption with the unit: ``"the paper's Fig. 7 mean |d| over the whole run [m]"``."""
        return f"{self.caption} [{self.unit}]"


_D = r"d = (y^f - y^l) - p"
#: The paper's statistics a ``RunSummary`` carries first, in its order.
PAPER_MEASURES = (
    PaperMeasure(
        "mean_abs_m", "distance_error.mean_abs_m", "m", r"\frac1n \sum_k |d_k|, " + _D,
        "the paper's Fig. 7 mean |d| over the whole run", "Fig. 7", reported=True,
    ),
    PaperMeasure(
        "var_m2", "distance_error.var_m2", "m^2", r"\frac1n \sum_k (d_k - \bar d)^2",
        "the paper's Fig. 7 variance of d over the whole run", "Fig. 7",
    ),
    PaperMeasure(
        "max_abs_m", "distance_error.max_abs_m", "m", r"\max_k |d_k|",
        "largest |d| over the whole run", "Fig. 7",
    ),
    PaperMeasure(
        "rms_m", "distance_error.rms_m", "m", r"\sqrt{\frac1n \sum_k d_k^2}",
        "RMS of d over the whole run", "Fig. 7", compared=False,
    ),
    PaperMeasure(
        "joint_rms_rad", "joint_error.rms_rad", "rad",
        r"\sqrt{\frac17 \sum_i \frac1n \sum_k (e^{(i)}_k)^2}, e = q_d - q^f",
        "joint tracking error, RMS of the joints' RMS, whole run", "Fig. 8", pooled=True,
    ),
)  # fmt: skip


def _m(name: str, unit: str, formula: str, caption: str, kernel: str, **kw: Any) -> Metric:
    """A built-in metric, its kernel a definition of :mod:`bimanual.metrics.offline`."""
    return Metric(name, unit, formula, caption, "bimanual.metrics.offline." + kernel, **kw)


_STEADY = ("steady",)
_RMS = r"\sqrt{\frac1n \sum_k x_k^2}"
_JOINT_RMS = r"\sqrt{\frac{1}{7n} \sum_k \sum_i (x^{(i)}_k)^2}"
#: The built-in metrics, in the order ``summary.json`` lists them within a window (the order
#: of :mod:`bimanual.metrics.window`'s compiled values, then the ramp's).
_BUILTIN = (
    _m("mean_error_m", "m", r"\frac1n \sum_k |d_k|", "the paper's Fig. 7 mean |d|",
       "fig7_mean_error", windows=(FIG7,), equation="Fig. 7"),
    _m("variance_m2", "m^2", r"\frac1n \sum_k (d_k - \bar d)^2", "the paper's Fig. 7 variance",
       "fig7_variance", windows=(FIG7,), equation="Fig. 7"),
    _m("n_samples", "-", "n", "samples", "window_metrics", lower_is_better=None),
    _m("duration_s", "s", "t_{last} - t_{first}", "duration", "window_metrics",
       lower_is_better=None),
    _m("mean_distance_error_m", "m", r"\bar d = \frac1n \sum_k d_k", "mean of d",
       "mean_distance_error", equation="Fig. 7", lower_is_better=None),
    _m("var_distance_error_m2", "m^2", r"\frac1n \sum_k (d_k - \bar d)^2", "variance of d",
       "var_distance_error", equation="Fig. 7", headline=_STEADY),
    _m("mean_abs_distance_error_m", "m", r"\frac1n \sum_k |d_k|", "mean |d|",
       "mean_abs_distance_error", equation="Fig. 7", headline=_STEADY),
    _m("var_abs_distance_error_m2", "m^2", r"\frac1n \sum_k (|d_k| - \overline{|d|})^2",
       "variance of |d|", "var_abs_distance_error"),
    _m("rms_distance_error_m", "m", r"\sqrt{\frac1n \sum_k d_k^2}", "RMS of d",
       "rms_distance_error"),
    _m("max_abs_distance_error_m", "m", r"\max_k |d_k|", "largest |d|",
       "max_abs_distance_error", headline=("startup",)),
    _m("distance_error_drift_m", "m", r"\hat b\,(t_{last} - t_{first}), d \approx a + b t",
       "drift of d", "distance_error_drift", magnitude=True, headline=_STEADY, reported=False),
    _m("distance_error_drift_ratio", "-", r"\text{drift} / \overline{|d|}",
       "drift of d over mean |d|", "distance_error_drift_ratio", magnitude=True),
    _m("mean_hand_to_hand_error_m", "m",
       r"\frac1n \sum_k \lVert (X^f_k - X^l_k) - (X^f_0 - X^l_0) \rVert",
       "3-D hand-to-hand error, mean", "mean_hand_to_hand_error"),
    _m("rms_hand_to_hand_error_m", "m", r"\sqrt{\frac1n \sum_k \varepsilon_k^2}",
       "3-D hand-to-hand error, RMS", "rms_hand_to_hand_error", headline=_STEADY),
    _m("max_hand_to_hand_error_m", "m", r"\max_k \varepsilon_k",
       "3-D hand-to-hand error, largest", "max_hand_to_hand_error"),
    _m("mean_force_error_n", "N", r"\frac1n \sum_k (F_k - F_0)", "squeeze-force error, mean",
       "mean_force_error", lower_is_better=None),
    _m("rms_force_error_n", "N", r"\sqrt{\frac1n \sum_k (F_k - F_0)^2}",
       "squeeze-force error F - F0, RMS", "rms_force_error", headline=_STEADY),
    _m("max_abs_force_error_n", "N", r"\max_k |F_k - F_0|", "squeeze-force error, largest",
       "max_abs_force_error"),
    _m("joint_rms_error_rad", "rad", _JOINT_RMS + r", x = e = q_d - q^f",
       "joint tracking error, RMS", "joint_rms_error", per_joint="rms_error_rad",
       headline=_STEADY),
    _m("torque_rms_nm", "N m", _JOINT_RMS + r", x = \tau, k \ge 1", "torque, RMS",
       "torque_rms", per_joint="torque_rms_nm", headline=_STEADY, reported=False),
    _m("torque_rate_rms_nm_per_s", "N m/s",
       _JOINT_RMS + r", x_k = (\tau_k - \tau_{k-1}) / \Delta t, k \ge 2",
       "torque rate, RMS (effort)", "torque_rate_rms", per_joint="torque_rate_rms_nm_per_s",
       headline=_STEADY),
    _m("feedback_torque_rms_nm", "N m", _JOINT_RMS + r", x = \tau_{fb} = \tau^{ref} - \tau_{ff}",
       "feedback torque (tau less the feed-forward), RMS (the controller's own effort)",
       "feedback_torque", per_joint="feedback_torque_rms_nm", headline=_STEADY),
    _m("feedback_torque_rate_rms_nm_per_s", "N m/s",
       _JOINT_RMS + r", x = \dot\tau_{fb}", "feedback torque rate, RMS", "torque_rate_rms",
       per_joint="feedback_torque_rate_rms_nm_per_s", headline=_STEADY),
    _m("distance_error_ramp_m", "m",
       r"\hat b\,(t_{last} - t_{first}), d \approx a + b t + \sum_h c_h \cos h\omega t"
       r" + s_h \sin h\omega t", "ramp of d (the operator's oscillation fitted out)",
       "distance_error_ramp", periodic=True, magnitude=True),
    _m("distance_error_ramp_ratio", "-", r"\text{ramp} / \overline{|d|}",
       "ramp of d over mean |d|", "distance_error_ramp_ratio", periodic=True, magnitude=True),
)  # fmt: skip

_registry: dict[str, Metric] = {m.name: m for m in _BUILTIN}
_version = 0


def register(metric: Metric) -> Metric:
    """Add ``metric`` after the others: its name new, its kernel a function giving one value
    per window, over windows of :data:`WINDOWS` (its headline windows among them)."""
    global _version
    where = f"metric {metric.name!r}"
    if metric.name in _registry:
        raise ValueError(f"{where} is already registered")
    if metric.builtin:
        raise ValueError(f"{where}: an added metric's kernel is its function")
    if not set(metric.headline) <= set(metric.windows) <= set(WINDOWS):
        raise ValueError(f"{where}: windows {metric.windows} and headline {metric.headline}")
    if metric.per_joint is not None:
        raise ValueError(f"{where}: an added metric's kernel gives one value (no per_joint)")
    _registry[metric.name] = metric
    _version += 1
    return metric


def unregister(name: str) -> None:
    """Remove an added metric (the built-in ones stay)."""
    global _version
    if name not in _registry or _registry[name].builtin:
        raise ValueError(f"metric {name!r} is not an added metric")
    del _registry[name]
    _version += 1


def metrics() -> tuple[Metric, ...]:
    """Every registered metric, in the order ``summary.json`` lists them."""
    return tuple(_registry.values())


def get(name: str) -> Metric:
    """The registered metric ``name`` (a window's key, without the window)."""
    return _registry[name]


def added() -> tuple[Metric, ...]:
    """The metrics with their own kernel (not the built-in windows')."""
    return tuple(m for m in _registry.values() if not m.builtin)


def flat_names(periodic: bool, with_added: bool = True) -> tuple[str, ...]:
    """``summary.json``'s ``metrics`` keys, in order: ``fig7.*``, then per window its
    metrics (the ramp's with a ``periodic`` operator; the added ones unless not
    ``with_added``)."""
    chosen = [
        m for m in _registry.values() if (periodic or not m.periodic) and (with_added or m.builtin)
    ]
    fig7 = [f"{FIG7}.{n}" for m in chosen if FIG7 in m.windows for n in m.names()]
    per_window = [f"{w}.{n}" for w in WINDOWS for m in chosen if w in m.windows for n in m.names()]
    return (*fig7, *per_window)


@dataclass(frozen=True)
class Headline:
    """A metric over one window that a ``RunSummary`` carries.

    ``key``: its key in ``summary.json``'s ``metrics`` (``steady.mean_abs_distance_error_m``);
    ``field``: its ``RunSummary`` field (``steady_mean_abs_distance_error_m``).
    """

    metric: Metric
    window: str

    @property
    def key(self) -> str:
        return f"{self.window}.{self.metric.name}"

    @property
    def field(self) -> str:
        return f"{self.window}_{self.metric.name}"

    def caption(self) -> str:
        return self.metric.caption_in(self.window)


#: The order of the headline metrics: the steady window's first, then the start-up's.
_HEADLINE_ORDER = ("steady", "startup", "all")


def headline() -> tuple[Headline, ...]:
    """The headline metrics: per window (steady, start-up, all) the metrics that name it in
    their ``headline``, in the metrics' order."""
    return tuple(
        Headline(m, w) for w in _HEADLINE_ORDER for m in _registry.values() if w in m.headline
    )


def reported() -> dict[str, str]:
    """The reproduction's compared statistics, ``RunSummary`` field to caption: the reported
    headline metrics, then the reported paper measures."""
    out = {h.field: h.caption() for h in headline() if h.metric.reported}
    out.update({p.field: p.caption_in() for p in PAPER_MEASURES if p.reported})
    return out


def caption(field: str) -> str:
    """The caption of a ``RunSummary`` metric field (its name when it is no metric's)."""
    for h in headline():
        if h.field == field:
            return h.caption()
    for p in PAPER_MEASURES:
        if p.field == field:
            return p.caption_in()
    return field


T = TypeVar("T")


class Live(Sequence[T]):
    """A tuple derived from the registry, built again when the registry changes.

    ``HEADLINE_METRICS`` and the like are these, so that a metric registered after their
    module was imported (a test's) is in them.
    """

    def __init__(self, build: Callable[[], Sequence[T]]) -> None:
        self._build = build
        self._at = -1
        self._items: tuple[T, ...] = ()

    def _now(self) -> tuple[T, ...]:
        if self._at != _version:
            self._items, self._at = tuple(self._build()), _version
        return self._items

    @overload
    def __getitem__(self, i: int) -> T: ...
    @overload
    def __getitem__(self, i: slice) -> tuple[T, ...]: ...
    def __getitem__(self, i: int | slice) -> T | tuple[T, ...]:
        return self._now()[i]

    def __len__(self) -> int:
        return len(self._now())

    def __iter__(self) -> Iterator[T]:
        return iter(self._now())

    def __contains__(self, item: object) -> bool:
        return item in self._now()

    def __eq__(self, other: object) -> bool:
        return tuple(self) == (tuple(other) if isinstance(other, Sequence) else other)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return repr(self._now())


class LiveMapping(Mapping[str, str]):
    """A mapping derived from the registry, as :class:`Live` a tuple."""

    def __init__(self, build: Callable[[], Mapping[str, str]]) -> None:
        self._build = build
        self._at = -1
        self._items: Mapping[str, str] = {}

    def _now(self) -> Mapping[str, str]:
        if self._at != _version:
            self._items, self._at = dict(self._build()), _version
        return self._items

    def __getitem__(self, key: str) -> str:
        return self._now()[key]

    def __len__(self) -> int:
        return len(self._now())

    def __iter__(self) -> Iterator[str]:
        return iter(self._now())

    def __repr__(self) -> str:
        return repr(self._now())


# The human's side of a reactive operator's run (:mod:`bimanual.operator.reactive`): metrics
# of its trace, not of the recording, so they are not registered (a scripted operator's run
# has no hand to measure); :func:`bimanual.sim.reactive.human_effort` evaluates them.


def _trace(name: str) -> slice:
    """A column of the reactive trace."""
    return trace_slices()[name]


def _handle_force(data: Array, rows: Rows) -> Array:
    """:math:`\\lVert F_j \\rVert` over the window's ticks that have a next row."""
    force = data[:-1, _trace("force_handle")]
    return np.asarray(np.linalg.norm(force[rows[:-1]], axis=1))


def handle_force_rms(data: Array, rows: Rows, dt: float) -> float:
    """RMS of the force on the hand at the handle [N]."""
    f = _handle_force(data, rows)
    return float(np.sqrt(np.mean(f**2))) if f.size else float("nan")


def handle_force_max(data: Array, rows: Rows, dt: float) -> float:
    """Largest force on the hand at the handle [N]."""
    f = _handle_force(data, rows)
    return float(np.max(f)) if f.size else float("nan")


def handle_work_positive(data: Array, rows: Rows, dt: float) -> float:
    """The hand's positive work on the device against the rendered force [J]."""
    force = data[:-1, _trace("force_handle")]
    dx = np.diff(data[:, _trace("handle")], axis=0)
    work = -(force * dx).sum(axis=1)
    return float(np.maximum(work[rows[:-1]], 0.0).sum())


def plan_deviation_rms(data: Array, rows: Rows, dt: float) -> float:
    """RMS of the hand's distance from its plan [m]."""
    dev = np.linalg.norm(data[rows][:, _trace("deviation")], axis=1)
    return float(np.sqrt(np.mean(dev**2))) if dev.size else float("nan")


def plan_deviation_max(data: Array, rows: Rows, dt: float) -> float:
    """Largest distance of the hand from its plan [m]."""
    dev = np.linalg.norm(data[rows][:, _trace("deviation")], axis=1)
    return float(np.max(dev)) if dev.size else float("nan")


def port_energy_min(data: Array, rows: Rows, dt: float) -> float:
    """The passivity observer's least energy [J]: negative, the port generated energy."""
    energy = data[rows][:, _trace("energy")]
    return float(np.min(energy)) if energy.size else float("nan")


#: The human's effort and the plan's deviation, and the force port's energy, of a reactive
#: operator's run (kernels of its trace, ``kernel(trace, rows, dt)``).
HUMAN_EFFORT = (
    Metric("handle_force_rms_n", "N", r"\sqrt{\frac1n \sum_j \lVert F_j \rVert^2}",
           "force on the hand at the handle, RMS", handle_force_rms, windows=("all",)),
    Metric("handle_force_max_n", "N", r"\max_j \lVert F_j \rVert",
           "force on the hand at the handle, largest", handle_force_max, windows=("all",)),
    Metric("handle_work_positive_j", "J", r"\sum_j \max(0, -F_j \cdot (x_{j+1} - x_j))",
           "the hand's work against the rendered force (effort)", handle_work_positive,
           windows=("all",)),
    Metric("plan_deviation_rms_m", "m", r"\sqrt{\frac1n \sum_j \lVert x_j - p_j \rVert^2}",
           "the hand's deviation from its plan, RMS", plan_deviation_rms, windows=("all",)),
    Metric("plan_deviation_max_m", "m", r"\max_j \lVert x_j - p_j \rVert",
           "the hand's deviation from its plan, largest", plan_deviation_max, windows=("all",)),
    Metric("port_energy_min_j", "J", r"\min_j E_j, E_{j+1} = E_j - F_j \cdot (x_{j+1} - x_j)",
           "passivity observer's least energy (< 0: energy generated)", port_energy_min,
           windows=("all",), lower_is_better=False),
)  # fmt: skip
