"""A paired comparison of any scenario variants over seeded operators (``bimanual compare``).

A *variant* is a label and scenario overrides, ``"stiff ball: ball.stiffness_n_per_m=600"``,
or just a registered controller's name (``"pd-ff"``). Every variant runs on the same seeded
human-like operators (and, optionally, on its scenario's own operator, which a variant's
``operator.*`` overrides change; the seeded ones stay the same for all), so the comparison
is paired as in the paper's reproduction (:mod:`bimanual.experiments.comparison`): the
first variant is the reference, and each other one is compared with it operator by operator
(mean difference with a 95% t interval, wins and losses).

A run that does not complete (ball dropped or damaged, diverged) has error statistics over a
shorter time, which do not compare with a full run's: each variant is compared with the
reference over the operators on which both completed, and the outcomes come first: counted
per variant (a lost ball by its cause) with a 95% Wilson interval on the completions, and
each variant's completions against the reference's by the exact McNemar test.

Named controls of the scenario's fuzzy controller (:data:`CONTROLS`) are variants too: fixed
gains at its floor, at its maximum or at its time-mean on the calibration's training
operators, and the rule-free schedule over its range (:mod:`bimanual.experiments.comparison`).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bimanual.control import controller_names, get_controller
from bimanual.errors import InputError
from bimanual.experiments import comparison as cmp
from bimanual.experiments.calibration import DEFAULT_TRAINING_SEEDS
from bimanual.metrics import descriptors
from bimanual.report import figures
from bimanual.report.document import markdown_cell, toml_text
from bimanual.report.numbers import column_unit, number
from bimanual.report.stats import outcome_table, paired_over_completed
from bimanual.rundir import SUMMARY, RunDir
from bimanual.scenario.loading import Scenario
from bimanual.scenario.overrides import parse_overrides
from bimanual.sim.results import Results
from bimanual.versions import provenance, software_versions

if TYPE_CHECKING:
    from bimanual.backends.mujoco.settings import MujocoTable

#: The metrics of each run (columns of ``runs.csv``) that the statistics compare: the
#: whole run's distance error and joint error (the paper's Fig. 7 and 8 measures the
#: descriptors mark ``compared``), then the headline metrics of
#: :data:`bimanual.experiments.comparison.HEADLINE_FIELDS`; kept up to date with the
#: registry (:mod:`bimanual.metrics.descriptors`).
METRICS: Sequence[str] = descriptors.Live(
    lambda: [*(p.field for p in descriptors.PAPER_MEASURES if p.compared), *cmp.HEADLINE_FIELDS]
)
#: Signed metrics compared by magnitude: a drift of -1 mm is not better than one of +0.1 mm
#: (the headline metrics whose descriptor says ``magnitude``).
MAGNITUDE_METRICS: Sequence[str] = descriptors.Live(
    lambda: [h.field for h in descriptors.headline() if h.metric.magnitude]
)
#: The error and the effort of the report's error-against-effort figure (``runs.csv`` columns).
ERROR_EFFORT = ("steady_mean_abs_distance_error_m", "steady_torque_rate_rms_nm_per_s")
#: Label of a variant's own scenario operator in the tables.
SCENARIO_OPERATOR = cmp.PAPER_OPERATOR
#: What the report calls each plant (a result's ``backend``).
PLANTS = {
    "analytic": "the analytic model (`--backend analytic`)",
    "mujoco": "MuJoCo with the official iCub and a rigid ball in contact (`--backend mujoco`)",
}
#: Overrides a variant may not make: they would unpair the runs or change what is measured.
_SHARED_KEYS = ("time.duration_s", "time.control_rate_hz", "seed")


#: The named controls of the base scenario's fuzzy controller: variant name -> the compared
#: controller of :mod:`bimanual.experiments.comparison` it runs.
CONTROLS = {
    "fuzzy-floor": cmp.FIXED_FLOOR,
    "fuzzy-max": cmp.FIXED_MAX,
    "fuzzy-mean": cmp.FIXED_MEAN,
    "fuzzy-range-schedule": cmp.SCHEDULE,
}


@dataclass(frozen=True)
class Variant:
    """A compared variant: its label and its overrides of the base scenario.

    ``control``: one of :data:`CONTROLS` (its scenario is made from the base scenario's
    fuzzy controller), or None.
    """

    label: str
    overrides: dict[str, Any]
    control: str | None = None

    def shown(self) -> dict[str, Any]:
        """What the reports show of the variant: its overrides, or the control it runs."""
        if self.control is not None:
            return {"control": cmp.DESCRIPTIONS[CONTROLS[self.control]]}
        return self.overrides


def parse_variant(text: str) -> Variant:
    """``"LABEL: KEY=VALUE; KEY=VALUE"`` (values in TOML syntax), a controller's name or a
    named control of the fuzzy controller (:data:`CONTROLS`)."""
    label, sep, body = text.partition(":")
    label = label.strip()
    if not sep:
        if label in CONTROLS:
            return Variant(label, {}, control=label)
        if label not in controller_names():
            raise InputError(
                f"variant {text!r}: expected 'LABEL: KEY=VALUE; ...', a controller "
                f"({', '.join(controller_names())}) or a control ({', '.join(CONTROLS)})"
            )
        return Variant(label, {"controller.name": label})
    if not label:
        raise InputError(f"variant {text!r}: the label before ':' is empty")
    items = [item.strip() for item in body.split(";") if item.strip()]
    try:
        overrides = parse_overrides(items)
    except InputError as exc:
        raise InputError(f"variant {label!r}: {str(exc).removeprefix('--set ')}") from None
    for key in overrides:
        if key in _SHARED_KEYS:
            raise InputError(f"variant {label!r}: {key} must be the same for every variant")
    return Variant(label, overrides)


def variant_scenarios(
    base: Scenario,
    variants: Sequence[Variant],
    processes: int | None = None,
    engine: MujocoTable | None = None,
) -> dict[str, Scenario]:
    """Each variant's checked scenario, by label (refuses fewer than two or repeated labels).

    A control is made from ``base``'s ``[controller.fuzzy]`` table; ``fuzzy-mean`` first runs
    the fuzzy controller on the calibration's training operators
    (:data:`~bimanual.experiments.calibration.DEFAULT_TRAINING_SEEDS`), on the plant the
    comparison runs on (MuJoCo with ``engine``'s settings, or the analytic model if None).
    """
    if len(variants) < 2:
        raise InputError("compare needs at least two --variant (the first is the reference)")
    out: dict[str, Scenario] = {}
    controls = _controls(base, variants, processes, engine)
    for v in variants:
        if v.label in out:
            raise InputError(f"variant label {v.label!r} is used twice")
        try:
            scenario = base.with_overrides(v.overrides)
        except InputError as exc:
            raise InputError(f"variant {v.label!r}: {exc}") from None
        if v.control is not None:
            scenario = cmp.controller_scenario(base, CONTROLS[v.control], controls)
        out[v.label] = scenario
    return out


def _controls(
    base: Scenario,
    variants: Sequence[Variant],
    processes: int | None,
    engine: MujocoTable | None = None,
) -> cmp.FuzzyControls | None:
    """What the variants' controls need of ``base``'s fuzzy controller (None: no control)."""
    named = {v.control for v in variants if v.control is not None}
    if not named:
        return None
    if base.config.controller.table("fuzzy") is None:
        raise InputError(
            f"variant {sorted(named)[0]!r}: the scenario has no [controller.fuzzy] table"
        )
    if "fuzzy-mean" in named:
        return cmp.time_mean_gains(base, DEFAULT_TRAINING_SEEDS, processes, engine)
    return cmp.FuzzyControls(cmp.fuzzy_range(base))


@dataclass(frozen=True)
class CompareConfig:
    """What ``bimanual compare`` runs (on MuJoCo with ``engine``'s settings if given, else on
    the analytic model)."""

    base: Scenario
    variants: tuple[Variant, ...]
    n_humans: int = 10
    scenario_operator: bool = True
    processes: int | None = None
    keep: tuple[str, ...] = ()  # operators whose runs are kept whole (``--save-runs``)
    engine: MujocoTable | None = None
    reactive: bool = False  # the seeded humans as reactive-human-N (``--reactive``)

    @property
    def backend(self) -> str:
        """The plant's name: ``"analytic"`` or ``"mujoco"``."""
        return "analytic" if self.engine is None else "mujoco"

    @cached_property
    def scenarios(self) -> dict[str, Scenario]:
        """Each variant's checked scenario, by label (:func:`variant_scenarios`, once)."""
        scenarios = variant_scenarios(self.base, self.variants, self.processes, self.engine)
        if self.engine is not None:
            from bimanual.backends.mujoco.closed_loop import check_supported

            for label, scenario in scenarios.items():
                try:
                    check_supported(scenario)
                except InputError as exc:
                    raise InputError(f"variant {label!r} on mujoco: {exc}") from None
        return scenarios

    def check_keep(self) -> None:
        """Refuse a ``--save-runs`` operator that is not one of :meth:`operators`."""
        unknown = [o for o in self.keep if o not in self.operators()]
        if unknown:
            raise InputError(
                f"--save-runs {unknown[0]!r}: no such operator ({', '.join(self.operators())})"
            )

    def operators(self) -> list[str]:
        """The operator labels: the scenario's own (if asked), then ``human-1..n`` (with
        :attr:`reactive`, ``reactive-human-1..n``)."""
        humans = cmp.human_labels(self.n_humans, self.reactive)
        return [SCENARIO_OPERATOR, *humans] if self.scenario_operator else humans


def compare(
    config: CompareConfig,
    progress: Callable[[cmp.RunSummary], None] | None = None,
    kept: Callable[[str, str, Results], None] | None = None,
) -> dict[str, Any]:
    """Run every variant on every operator; return the rows, outcomes and paired statistics.

    ``kept(operator, variant, results)`` receives the whole run of every operator named in
    ``config.keep`` (refused if not one of :meth:`CompareConfig.operators`), once all have run.
    Every run is on ``config``'s plant (:attr:`CompareConfig.backend`), which the result
    names under ``backend`` (and, on MuJoCo, the engine's settings under ``engine``); the
    rows have the same fields on either plant.

    The result is what ``summary.json`` holds: one row per run (:meth:`RunSummary.row
    <bimanual.experiments.comparison.RunSummary.row>`, the variant's label under
    ``variant``), the outcome counts and, per metric, :func:`_statistics`.
    """
    config.check_keep()
    paired = cmp.run_paired(
        config.scenarios,
        config.operators(),
        keep=config.keep,
        processes=config.processes,
        progress=progress,
        engine=config.engine,
    )
    runs = paired.summaries
    if kept is not None:
        for (operator, variant), results in paired.recordings.items():
            kept(operator, variant, results)
    labels = list(config.scenarios)
    engine = {} if config.engine is None else {"engine": config.engine.model_dump(mode="json")}
    return {
        "backend": config.backend,
        **engine,
        "base_scenario": config.base.raw,  # with the command's --set applied
        "variants": {v.label: v.shown() for v in config.variants},
        "controllers": {label: controller_summary(sc) for label, sc in config.scenarios.items()},
        "operators": config.operators(),
        "rows": [r.row() for r in runs],
        "outcomes": _outcomes(runs, labels),
        "outcome_statistics": outcome_statistics(runs, labels),
        "statistics": {m: _statistics(runs, labels, m) for m in compared(config)},
        "software": software_versions(),
        **provenance(),
    }


def compared(config: CompareConfig) -> list[str]:
    """The metrics the statistics compare: :data:`METRICS`, and with reactive operators the
    human's effort (:data:`~bimanual.experiments.comparison.EFFORT_FIELDS`)."""
    return [*METRICS, *(cmp.EFFORT_FIELDS if config.reactive else ())]


def controller_summary(scenario: Scenario) -> dict[str, Any]:
    """A scenario's controller: its name, torque structure and every parameter it reads."""
    controller = scenario.config.controller
    spec = get_controller(controller.name)
    return {
        "name": spec.name,
        "structure": spec.structure,
        "parameters": spec.parameters(controller),
    }


def controllers_markdown(controllers: Mapping[str, Any]) -> list[str]:
    """One line per variant: its controller, structure and parameter values."""
    lines = ["## Controllers", ""]
    for label, c in controllers.items():
        values = "; ".join(f"`{k}` = {_value(v)}" for k, v in c["parameters"].items())
        lines.append(f"- **{label}**: `{c['name']}` ({c['structure']}): {values}")
    return lines


def _value(value: Any) -> str:
    """A parameter as the report shows it: lists in brackets, numbers to 4 significant digits."""
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    return number(value, 4, trim=True) if isinstance(value, float) else str(value)


def _outcomes(runs: Sequence[cmp.RunSummary], labels: Sequence[str]) -> dict[str, Any]:
    """How many runs of each variant ended in each outcome."""
    out: dict[str, dict[str, int]] = {label: {} for label in labels}
    for r in runs:
        counts = out[r.variant]
        counts[r.outcome] = counts.get(r.outcome, 0) + 1
    return out


def outcome_statistics(runs: Sequence[cmp.RunSummary], labels: Sequence[str]) -> dict[str, Any]:
    """:func:`~bimanual.report.stats.outcome_table` of the runs: per variant its outcomes (a
    lost ball by cause) with the Wilson interval of its completions, each against the
    reference by the exact McNemar test, and every operator's outcome."""
    return outcome_table(*cmp.outcome_values(runs, labels))


def _metric_values(
    runs: Sequence[cmp.RunSummary], labels: Sequence[str], metric: str
) -> dict[str, dict[str, float]]:
    """``values[variant][operator]`` of ``metric`` (its magnitude for
    :data:`MAGNITUDE_METRICS`); a run whose value is None (not finite) has no entry."""
    values = cmp.metric_values(runs, labels, metric)
    magnitude = metric in MAGNITUDE_METRICS
    return {
        label: {o: abs(v) if magnitude else v for o, v in by_op.items() if v is not None}
        for label, by_op in values.items()
    }


def _statistics(
    runs: Sequence[cmp.RunSummary], labels: Sequence[str], metric: str
) -> dict[str, Any]:
    """Per variant over its completed runs; each variant against the reference, paired over
    the operators both completed (:func:`~bimanual.report.stats.paired_over_completed`;
    fewer than two such operators: no interval).

    A run whose value of ``metric`` is not finite (None, e.g. the steady window of a run
    shorter than its start-up window) is left out of that metric's statistics; a metric of
    :data:`MAGNITUDE_METRICS` is compared by its absolute value (``"magnitude": true``).
    """
    outcomes, _ = cmp.outcome_values(runs, labels)
    table = paired_over_completed(_metric_values(runs, labels, metric), outcomes, metric)
    return {
        "metric": metric,
        "magnitude": metric in MAGNITUDE_METRICS,
        "per_variant": table["per_controller"],
        "versus": table["versus"],
    }


def write(result: Mapping[str, Any], out: Path | RunDir) -> None:
    """``runs.csv`` (one row per run), ``paired_mean_abs_m.png`` (with its CSV), the
    completed runs' errors operator by operator, ``error_effort.png`` (with its CSV), each
    variant's error against its effort, ``report.md``, and last ``summary.json``
    (everything, with the run's id).

    ``out``: a :class:`~bimanual.rundir.RunDir` opened before the comparison ran, or a path
    (its earlier run's files replaced). The tables and the summary are renamed into place
    when complete, so a ``summary.json`` means the folder is complete.
    """
    run = out if isinstance(out, RunDir) else RunDir.open(out, overwrite=True)
    rows = result["rows"]

    def runs_csv(path: Path) -> None:
        with open(path, "w", newline="") as f:
            fields = list(dict.fromkeys(k for r in rows for k in r))  # + a reactive run's
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            writer.writerows(rows)

    run.write("runs.csv", runs_csv)
    values: dict[str, dict[str, float]] = {label: {} for label in result["variants"]}
    for r in rows:
        if r["outcome"] == "completed":
            values[r["variant"]][r["operator"]] = r["mean_abs_m"]
    figures.paired(values, run.path / "paired_mean_abs_m.png", cmp.caption("mean_abs_m"))
    error, effort = ERROR_EFFORT
    completed = [r for r in rows if r["outcome"] == "completed"]
    figures.error_effort(
        {v: [r[error] for r in completed if r["variant"] == v] for v in result["variants"]},
        {v: [r[effort] for r in completed if r["variant"] == v] for v in result["variants"]},
        run.path / "error_effort.png",
        (cmp.caption(error), cmp.caption(effort)),
    )
    figure = "![mean |distance error| per operator](paired_mean_abs_m.png)\n"
    figure += "\n![error against effort](error_effort.png)\n"
    run.write_text("report.md", markdown(result) + "\n" + figure)
    summary = {"run_id": run.run_id, **result}
    run.write_text(SUMMARY, json.dumps(summary, indent=2, default=float) + "\n")


def markdown(result: Mapping[str, Any], metrics: Sequence[str] = METRICS) -> str:
    """The variants, their outcomes and one paired table per metric, as Markdown."""
    labels = list(result["variants"])
    lines = ["# Paired comparison", ""]
    if "backend" in result:
        lines += [f"Plant: {PLANTS.get(result['backend'], result['backend'])}.", ""]
    for label, overrides in result["variants"].items():
        shown = "; ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items()) or "(base)"
        lines.append(f"- **{label}**: {shown}")
    lines += ["", *outcomes_markdown(result, labels)]
    effort = [m for m in cmp.EFFORT_FIELDS if m in result["statistics"]]  # reactive humans
    for metric in [*metrics, *effort]:
        lines += ["", *_metric_table(metric, result["statistics"][metric], labels)]
    if "controllers" in result:
        lines += ["", *controllers_markdown(result["controllers"])]
    lines += ["", *provenance_markdown(result)]
    return "\n".join(lines) + "\n"


def provenance_markdown(result: Mapping[str, Any]) -> list[str]:
    """The commit and the command line, then the base scenario as TOML, folded."""
    lines = [f"- {k}: `{result[k]}`" for k in ("commit", "command") if k in result]
    if "base_scenario" in result:
        lines += [
            "",
            "<details><summary>Base scenario (TOML, with the command's --set)</summary>",
            "",
            "```toml",
            toml_text(result["base_scenario"]).rstrip("\n"),
            "```",
            "",
            "</details>",
        ]
    return lines


def outcomes_markdown(result: Mapping[str, Any], labels: Sequence[str]) -> list[str]:
    """The outcomes first: per variant completed (95% Wilson), the other outcomes (a lost
    ball by cause), the exact McNemar test against the reference; then every operator's."""
    ref = labels[0]
    lines = [
        f"| variant | completed | 95% Wilson | other outcomes | only {ref} / only this "
        "completed | exact McNemar p |",
        "|---|---|---|---|---|---|",
    ]
    stats = result["outcome_statistics"]
    for label in labels:
        counts = dict(result["outcomes"][label])
        counts.pop("completed", 0)
        o = stats["per_controller"][label]
        causes = o["dropped_by_cause"]
        other = ", ".join(
            f"{k} {n}" + (f" ({_causes(causes)})" if k == "ball_dropped" and causes else "")
            for k, n in sorted(counts.items())
        )
        w = o["completion"]
        vs = stats["versus"].get(label)
        test = (
            " - | - |"
            if vs is None
            else f" {vs['only_a']} / {vs['only_b']} | {number(vs['p_value'])} |"
        )
        lines.append(
            f"| {markdown_cell(label)} | {o['completed']} / {o['runs']} | "
            f"[{number(w['ci_low'], 2)}, {number(w['ci_high'], 2)}] | {other or '-'} |" + test
        )
    lines += ["", "| operator | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
    for operator, by in stats["by_operator"].items():
        cells = [operator, *(str(by[v]) for v in labels)]
        lines.append("| " + " | ".join(map(markdown_cell, cells)) + " |")
    return lines


def _causes(causes: Mapping[str, int]) -> str:
    """Lost balls by cause: ``hands_apart 1, palm_tilt 2``."""
    return ", ".join(f"{k} {n}" for k, n in causes.items())


def paired_overview(result: Mapping[str, Any], metrics: Sequence[str] = METRICS) -> str:
    """One Markdown row per (metric, variant): the reference minus the variant, paired.

    The short form of :func:`markdown`'s per-metric tables, for the terminal.
    """
    labels = list(result["variants"])
    ref = labels[0]
    lines = [
        f"**Every metric**: {ref} minus the variant, paired over the operators both "
        f"completed (negative favours {ref}; abs(x) compares magnitudes)",
        "",
        f"| metric | variant | pairs | {ref} - this | 95% CI | {ref} lower on |",
        "|---|---|---|---|---|---|",
    ]
    for metric in metrics:
        table = result["statistics"][metric]
        name = _shown(metric, table)
        unit, factor = _table_unit(metric, table)
        for label in labels[1:]:
            cells = _versus_cells(table["versus"][label], factor, unit)
            lines.append(f"| {name} | {markdown_cell(label)} |" + cells)
    return "\n".join(lines) + "\n"


def _shown(metric: str, table: Mapping[str, Any]) -> str:
    """The metric's name as the tables show it: ``abs(name)`` when compared by magnitude."""
    return f"abs({metric})" if table.get("magnitude") else metric


def _table_unit(metric: str, table: Mapping[str, Any]) -> tuple[str, float]:
    """The unit a metric's numbers are shown in (the prefix that fits its means), and its
    factor to the metric's own unit (:func:`~bimanual.report.numbers.column_unit`)."""
    caption = cmp.caption(metric)
    base = caption.rsplit("[", 1)[1].rstrip("] ") if caption.endswith("]") else "-"
    means = [pv.get("mean") for pv in table["per_variant"].values()]
    return column_unit(base, [m for m in means if m is not None])


def _versus_cells(vs: Mapping[str, Any], factor: float = 1.0, unit: str = "") -> str:
    """`` pairs | difference | 95% CI | wins |`` of one variant against the reference, in
    ``unit`` (the metric's unit divided by ``factor``)."""
    n = len(vs["operators"])
    if n < 2:
        na = "n/a (fewer than 2 pairs)"
        return f" {n} | {na} | {na} | - |"
    d = vs["difference"]
    same = math.isnan(d["ci_low"])  # every difference equal (identical runs): no interval
    low, high = (number(d[k] / factor, signed=True) for k in ("ci_low", "ci_high"))
    ci = "no spread" if same else f"[{low}, {high}]"
    u = f" {unit}" if unit and unit != "-" else ""
    mean = number(d["mean"] / factor, signed=True)
    return f" {n} | {mean}{u} | {ci}{u if not same else ''} | {vs['wins']} / {n} |"


def _metric_table(metric: str, table: Mapping[str, Any], labels: Sequence[str]) -> list[str]:
    ref = labels[0]
    lines = [
        f"**{_shown(metric, table)}** ({cmp.caption(metric)}): mean and sd over each "
        f"variant's completed runs; {ref} "
        f"minus the variant, paired over the operators both completed (negative favours {ref})",
        "",
    ]
    unit, factor = _table_unit(metric, table)
    u = f" [{unit}]" if unit != "-" else ""
    lines += [
        f"| variant | runs | mean{u} | sd{u} | pairs | {ref} - this{u} | 95% CI{u} "
        f"| {ref} lower on |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label in labels:
        pv = table["per_variant"][label]
        row = f"| {markdown_cell(label)} | {pv['n']} |"
        na = "n/a (no completed run)"
        row += (
            f" {number(pv['mean'] / factor)} | {number(pv['sd'] / factor)} |"
            if pv["n"]
            else f" {na} | {na} |"
        )
        if label == ref:
            lines.append(row + " - | - | - | - |")
            continue
        lines.append(row + _versus_cells(table["versus"][label], factor))
    return lines
