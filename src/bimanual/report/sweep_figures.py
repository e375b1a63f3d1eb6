"""Figures of sweeps and tuning studies: a metric over swept keys, error against effort.

Each function takes plain arrays (the experiment module aggregates its rows), draws one
figure with matplotlib's non-interactive backend, writes it as PNG with its data as CSV
beside it (:func:`bimanual.report.figures.save_data`) and returns the path.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bimanual.report.figures import save_data, save_figure


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _written(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    save_figure(fig, path)  # PNG and SVG, each renamed into place when whole
    _pyplot().close(fig)
    return path


def line(
    x: Sequence[float],
    mean: Sequence[float],
    per_operator: Mapping[str, Sequence[float]],
    labels: tuple[str, str],
    path: Path,
    log_x: bool = False,
) -> Path:
    """The mean of a metric over operators against one swept key, each operator faint."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, values in enumerate(per_operator.values()):
        ax.plot(x, values, color="0.75", lw=0.8, label="each operator" if k == 0 else None)
    ax.plot(x, mean, "o-", color="tab:blue", lw=1.6, label="mean over operators")
    ax.set(xlabel=labels[0], ylabel=labels[1], xscale="log" if log_x else "linear")
    ax.legend(fontsize=8)
    data = {"x": np.asarray(x, float), "mean": np.asarray(mean, float)}
    data |= {op: np.asarray(v, float) for op, v in per_operator.items()}
    save_data(path.with_suffix(".csv"), data)
    return _written(fig, path)


def heat_map(
    xs: Sequence[float],
    ys: Sequence[float],
    grid: np.ndarray,
    labels: tuple[str, str, str],
    path: Path,
) -> Path:
    """A metric (``grid[j, i]`` at ``ys[j]``, ``xs[i]``) over two swept keys, log colours."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    positive = grid[np.isfinite(grid) & (grid > 0)]
    norm = None
    if positive.size:
        from matplotlib.colors import LogNorm

        norm = LogNorm(vmin=positive.min(), vmax=positive.max())
    image = ax.imshow(grid, origin="lower", aspect="auto", norm=norm, cmap="viridis")
    ax.set_xticks(range(len(xs)), [f"{v:.3g}" for v in xs], rotation=45)
    ax.set_yticks(range(len(ys)), [f"{v:.3g}" for v in ys])
    ax.set(xlabel=labels[0], ylabel=labels[1])
    fig.colorbar(image, ax=ax, label=labels[2])
    gx, gy = np.meshgrid(xs, ys)
    save_data(path.with_suffix(".csv"), {"x": gx.ravel(), "y": gy.ravel(), "value": grid.ravel()})
    return _written(fig, path)


def scatter(
    x: Sequence[float],
    y: Sequence[float],
    value: Sequence[float],
    labels: tuple[str, str, str],
    path: Path,
) -> Path:
    """A metric at randomly drawn points of two swept keys (colour, log scale)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    v = np.asarray(value, float)
    points = ax.scatter(x, y, c=np.log10(np.where(v > 0, v, np.nan)), cmap="viridis", s=18)
    ax.set(xlabel=labels[0], ylabel=labels[1])
    fig.colorbar(points, ax=ax, label=f"log10 {labels[2]}")
    save_data(path.with_suffix(".csv"), {"x": np.asarray(x, float), "y": np.asarray(y, float),
                                         "value": v})  # fmt: skip
    return _written(fig, path)


def pareto(
    trials: Mapping[str, tuple[Sequence[float], Sequence[float]]],
    chosen: Mapping[str, tuple[float, float]],
    held_out: Mapping[str, tuple[float, float]],
    labels: tuple[str, str],
    path: Path,
) -> Path:
    """Error against effort of every trial of every controller, each one's front as a line.

    ``trials[c]`` are the (error, effort) of controller c's trials on the training operators;
    ``chosen[c]`` its evaluated trial there, ``held_out[c]`` the same on held-out operators.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 5))
    data: dict[str, np.ndarray] = {}
    for k, (name, (err, eff)) in enumerate(trials.items()):
        colour = f"C{k}"
        e, f = np.asarray(err, float), np.asarray(eff, float)
        ax.scatter(f, e, s=10, alpha=0.35, color=colour, label=f"{name}: trials (training)")
        front = front_indices(e, f)
        ax.plot(f[front], e[front], "-", color=colour, lw=1.4, label=f"{name}: Pareto front")
        if name in chosen:
            ax.plot(chosen[name][1], chosen[name][0], "s", color=colour, ms=8, mfc="none")
        if name in held_out:
            ax.plot(*held_out[name][::-1], "*", color=colour, ms=13,
                    label=f"{name}: best, held-out mean")  # fmt: skip
        data[f"{name}:error"], data[f"{name}:effort"] = e, f
    # A log axis needs a positive value: when no trial completed (every error NaN, e.g. a
    # plant where every run drops the ball) the figure is drawn empty and says so.
    errors = [v for k, v in data.items() if k.endswith(":error")]
    efforts = [v for k, v in data.items() if k.endswith(":effort")]
    if _any_positive(errors) and _any_positive(efforts):
        ax.set(xscale="log", yscale="log")
    else:
        ax.text(0.5, 0.5, "no completed trial to draw", ha="center", transform=ax.transAxes)
    ax.set(xlabel=labels[1], ylabel=labels[0])
    ax.legend(fontsize=7)
    longest = max((len(v) for v in data.values()), default=0)
    padded = {k: np.pad(v, (0, longest - len(v)), constant_values=np.nan) for k, v in data.items()}
    save_data(path.with_suffix(".csv"), padded)
    return _written(fig, path)


def _any_positive(arrays: Sequence[np.ndarray]) -> bool:
    """Whether some array holds a finite value > 0 (what a log axis can draw)."""
    return any(bool(np.any(np.isfinite(v) & (v > 0))) for v in arrays)


def front_indices(error: np.ndarray, effort: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated (error, effort) pairs (both lower is better), by effort."""
    finite = np.flatnonzero(np.isfinite(error) & np.isfinite(effort))
    order = finite[np.lexsort((error[finite], effort[finite]))]
    front, best = [], np.inf
    for i in order:
        if error[i] < best:
            front.append(i)
            best = error[i]
    return np.asarray(front, dtype=int)
