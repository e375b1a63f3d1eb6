"""``reproduce``'s section "On contact physics": the paired comparison on MuJoCo.

The fuzzy controller against the paper's fixed gains (Kp0, Kd0) and the two controls of the
analytic section that bound its gain level (fixed at the fuzzy controller's time-mean gains
of the training operators, and at its maximum), with the analytic section's gains, on the
MuJoCo plant (:func:`bimanual.backends.mujoco.closed_loop.simulate_engine`, the compiled
loop; the engine file ``configs/engine/mujoco.toml``) over the same operators: the same
paired statistics over the runs that completed, and each run's outcome, where MuJoCo loses
the ball by contact (no palm contact for ``contact_loss_s``), not by the analytic rules.

Without the ``[mujoco]`` extra the section is one line saying so, and the reproduction
completes. A quick reproduction runs two 0.5 s runs (fuzzy and fixed gains, the paper's
operator): a smoke test of the wiring, not a result.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from bimanual.errors import InputError
from bimanual.experiments import comparison as cmp
from bimanual.experiments.comparison import RunSummary
from bimanual.report.document import Section, Table
from bimanual.report.stats import outcome_table, paired_over_completed
from bimanual.scenario.loading import Scenario

TITLE = "On contact physics"
#: The compared controllers on MuJoCo: the paired comparison and its two level controls.
CONTROLLERS = (cmp.FUZZY, cmp.FIXED, cmp.FIXED_MEAN, cmp.FIXED_MAX)
#: The quick reproduction's runs: two controllers, the paper's operator, this long [s].
QUICK_CONTROLLERS = (cmp.FUZZY, cmp.FIXED)
QUICK_DURATION_S = 0.5
#: The paired statistics shown (keys of the reproduction's STATISTICS).
METRICS = ("steady_mean_abs_distance_error_m", "steady_torque_rate_rms_nm_per_s")


@dataclass(frozen=True)
class ContactComparison:
    """The compared controllers' runs on MuJoCo and their paired analysis.

    Attributes
    ----------
    runs : sequence of RunSummary
        Every run (``variant``: the controller).
    controllers : tuple of str
        The controllers run, the fuzzy one first.
    analysis : dict
        ``outcomes`` (:func:`~bimanual.report.stats.outcome_table` over the human-like
        operators) and ``statistics`` (each of :data:`METRICS`, paired over completed runs).
    wall_s : float
        Wall time of the section's runs [s].
    quick : bool
        The quick reproduction's cut-down runs.
    """

    runs: Sequence[RunSummary]
    controllers: tuple[str, ...]
    analysis: dict[str, Any]
    wall_s: float
    quick: bool

    def summary(self) -> dict[str, Any]:
        """As JSON values (``summary.json``'s ``contact``)."""
        return {
            "run": True,
            "controllers": list(self.controllers),
            "rows": [r.row("controller") for r in self.runs],
            "wall_time_s": self.wall_s,
            "quick": self.quick,
            **self.analysis,
        }

    def section(self) -> Section:
        """The report's section: what ran, the verdict, outcomes, paired tables, the runs."""
        from bimanual.experiments import reproduction as rep

        stats = self.analysis["statistics"]
        text = [
            "The same operators and controllers on the MuJoCo plant (the official iCub URDF's "
            "arms under joint torque, palm plates, a 50 g ball with friction under gravity; "
            "configs/engine/mujoco.toml), run by the compiled MuJoCo loop: "
            + ", ".join(self.controllers)
            + ", the controls with the analytic section's gains. MuJoCo loses the ball by "
            "contact (no palm contact for contact_loss_s: hands apart or slipped), not by the "
            f"analytic model's rules. {len(self.runs)} runs in {self.wall_s:.1f} s.",
            _verdict(self.analysis),
        ]
        if self.quick:
            text.insert(0, f"Quick run: {len(self.runs)} runs of {QUICK_DURATION_S} s only.")
        paired = [
            rep.outcome_counts_table(self.analysis["outcomes"]),
            *(rep.stat_table(stats[m], rep.STATISTICS[m]) for m in METRICS if m in stats),
        ]
        humans = any(r.operator != cmp.PAPER_OPERATOR for r in self.runs)
        grid = _outcome_grid(self.runs, self.controllers)
        tables = [*(paired if humans else []), grid, rep.run_table(self.runs)]
        return Section(TITLE, text=text, tables=tables)


@dataclass(frozen=True)
class ContactSkipped:
    """The section when it did not run: why, in one line."""

    reason: str

    def summary(self) -> dict[str, Any]:
        """As JSON values (``summary.json``'s ``contact``)."""
        return {"run": False, "reason": self.reason}

    def section(self) -> Section:
        """The one-line section."""
        return Section(TITLE, text=[self.reason])


def mujoco_missing() -> str | None:
    """Why the MuJoCo plant cannot run here (its one-line error), or None if it can."""
    from bimanual.backends.mujoco.library import icub_models, mujoco

    try:
        mujoco()
        icub_models()
    except InputError as exc:
        return str(exc)
    return None


def planned_runs(n_humans: int, quick: bool) -> int:
    """How many runs the section makes (the progress bar's share)."""
    return len(QUICK_CONTROLLERS) if quick else len(CONTROLLERS) * (n_humans + 1)


def contact_comparison(
    base: Scenario,
    controls: cmp.FuzzyControls,
    n_humans: int,
    *,
    quick: bool = False,
    processes: int | None = None,
    progress: Callable[[RunSummary], None] | None = None,
) -> ContactComparison | ContactSkipped:
    """The compared controllers on MuJoCo over the paper's and ``n_humans`` operators.

    ``controls``: the analytic section's (the level controls' gains). ``quick``: two 0.5 s
    runs, fuzzy and fixed gains on the paper's operator. Without the MuJoCo extra:
    :class:`ContactSkipped`.
    """
    reason = mujoco_missing()
    if reason is not None:
        return ContactSkipped(f"Not run: {reason}.")
    from bimanual.backends.mujoco import load_engine_config

    engine = load_engine_config()
    controllers: tuple[str, ...] = CONTROLLERS
    operators = cmp.operator_labels(n_humans)
    if quick:
        d = QUICK_DURATION_S
        base = base.with_overrides({"time.duration_s": d, "operator.duration_s": d})
        controllers, operators = QUICK_CONTROLLERS, [cmp.PAPER_OPERATOR]
    variants = {c: cmp.controller_scenario(base, c, controls) for c in controllers}
    start = time.perf_counter()
    paired = cmp.run_paired(variants, operators, (), processes, progress, engine)
    wall = time.perf_counter() - start
    runs = _ordered(paired.summaries, operators, controllers)
    return ContactComparison(runs, controllers, _analysis(runs, controllers), wall, quick)


def _ordered(
    runs: Sequence[RunSummary], operators: Sequence[str], controllers: Sequence[str]
) -> list[RunSummary]:
    """The runs by operator, then controller (the workers finish them in any order)."""
    key = {(o, c): i for i, (o, c) in enumerate((o, c) for o in operators for c in controllers)}
    return sorted(runs, key=lambda r: key[(r.operator, r.variant)])


def _analysis(runs: Sequence[RunSummary], controllers: Sequence[str]) -> dict[str, Any]:
    """Outcomes and the paired statistics over the human-like operators (the paper's
    operator is shown but enters no statistic, as in the analytic section)."""
    humans = [r for r in runs if r.operator != cmp.PAPER_OPERATOR]
    outcomes, causes = cmp.outcome_values(humans, controllers)
    return {
        "outcomes": outcome_table(outcomes, causes),
        "statistics": {
            m: paired_over_completed(cmp.metric_values(humans, controllers, m), outcomes, m)
            for m in METRICS
        },
    }


def _outcome_grid(runs: Sequence[RunSummary], controllers: Sequence[str]) -> Table:
    """Every operator's outcome for every controller (a lost ball with its cause)."""
    cell = {(r.operator, r.variant): r.outcome + (f" ({r.cause})" if r.cause else "") for r in runs}
    operators = list(dict.fromkeys(r.operator for r in runs))
    return Table(
        ["operator", *controllers],
        [[o, *(cell.get((o, c), "-") for c in controllers)] for o in operators],
        "Every operator's outcome on MuJoCo, every controller",
    )


def _verdict(analysis: dict[str, Any]) -> str:
    """Kept balls, then the fuzzy controller against each other one on the steady mean |d|."""
    from bimanual.experiments import reproduction as rep

    per = analysis["outcomes"]["per_controller"]
    if not any(o["runs"] for o in per.values()):
        return "No human-like operator ran: no paired statistic."
    kept = ", ".join(f"{c} {o['completed']} of {o['runs']}" for c, o in per.items())
    track = analysis["statistics"]["steady_mean_abs_distance_error_m"]
    parts = []
    for label, vs in track["versus"].items():
        d = vs["difference"]
        if d is None:
            parts.append(f"against {label}: {rep.FEWER_THAN_TWO} both completed")
        else:
            parts.append(
                f"fuzzy minus {label} {rep.interval_text(d)} over {vs['pairs']} operators "
                f"(fuzzy lower on {vs['wins']})"
            )
    return (
        f"On MuJoCo, kept the ball on the human-like operators: {kept}. Steady mean |d|, "
        + "; ".join(parts)
        + "."
    )
