"""Plots of one run (see :mod:`bimanual.report.figures` for the report's figures)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from bimanual.report.figures import overview

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from bimanual.sim.results import Results


def plot_overview(results: Results) -> Figure:
    """Hands along Y, the Fig. 7 distance error, compression and joint errors of one run."""
    fig: Figure = overview(results)
    return fig
