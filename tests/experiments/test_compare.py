"""``bimanual compare``: variants parsed and checked, runs paired, statistics recomputed by hand."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from bimanual.cli import main
from bimanual.errors import InputError
from bimanual.experiments.variants import CompareConfig, Variant, compare, parse_variant
from bimanual.metrics.grasp import SLIP
from bimanual.scenario.loading import load_scenario
from bimanual.scenario.overrides import DEFAULT_SCENARIO

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"
SHORT = ["--set", "time.duration_s=0.5", "--set", "operator.duration_s=0.5"]


def test_a_variant_is_a_controller_or_a_label_with_overrides() -> None:
    assert parse_variant("pd-ff") == Variant("pd-ff", {"controller.name": "pd-ff"})
    v = parse_variant('cos: controller.fuzzy.defuzz="centre-of-sets"; ball.radius_m=0.07')
    assert v == Variant("cos", {"controller.fuzzy.defuzz": "centre-of-sets", "ball.radius_m": 0.07})
    assert parse_variant("same: ").overrides == {}  # the base scenario itself


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("no-such-controller", "expected 'LABEL: KEY=VALUE; ...', a controller .* or a control"),
        (": ball.radius_m=0.07", "the label before ':' is empty"),
        ("x: ball.radius_m", "expected KEY=VALUE"),
        ("x: controller.name=pd-ff", "is not a TOML value"),
        ("x: time.duration_s=5.0", "time.duration_s must be the same for every variant"),
        ("x: seed=2", "seed must be the same for every variant"),
    ],
)
def test_malformed_variants_are_refused_by_name(text: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        parse_variant(text)


def test_identical_variants_give_identical_runs_and_zero_differences() -> None:
    base = load_scenario(PAPER).with_overrides({"time.duration_s": 0.5, "operator.duration_s": 0.5})
    same = (
        parse_variant("a: controller.name='pd-ff'"),
        parse_variant("b: controller.name='pd-ff'"),
    )
    result = compare(CompareConfig(base, same, n_humans=2, processes=1))
    by = {(r["operator"], r["variant"]): r for r in result["rows"]}
    for op in result["operators"]:
        a, b = by[(op, "a")], by[(op, "b")]
        assert {k: v for k, v in a.items() if k not in ("variant", "wall_time_s")} == {
            k: v for k, v in b.items() if k not in ("variant", "wall_time_s")
        }
    versus = result["statistics"]["mean_abs_m"]["versus"]["b"]
    assert versus["difference"]["mean"] == 0.0
    assert versus["wins"] == versus["losses"] == 0


def test_compare_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    heavy = 'heavy: controller.name="pd-ff"; follower.plant.payload_kg=0.3'  # drops at 0.21 s
    args = ["compare", "--variant", "fuzzy-pd-ff", "--variant", "pd-ff", "--variant", heavy]
    assert main([*args, *SHORT, "--humans", "3", "--processes", "2", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "| pd-ff | 4 |" in printed and "| heavy | 0 |" in printed
    with open(tmp_path / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 * 4  # variants x (scenario's operator + 3 humans)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcomes"]["heavy"] == {"ball_dropped": 4}
    assert summary["outcomes"]["pd-ff"] == {"completed": 4}
    assert summary["statistics"]["mean_abs_m"]["versus"]["heavy"]["difference"] is None
    outcomes = summary["outcome_statistics"]
    heavy_out = outcomes["per_controller"]["heavy"]
    assert heavy_out["completed"] == 0 and sum(heavy_out["dropped_by_cause"].values()) == 4
    assert heavy_out["completion"]["ci_high"] == pytest.approx(
        sps.binomtest(0, 4).proportion_ci(method="wilson").high
    )
    # only the reference completed on all four operators: p = 2 / 2^4
    assert outcomes["versus"]["heavy"]["only_a"] == 4
    assert outcomes["versus"]["heavy"]["p_value"] == pytest.approx(0.125)
    assert "exact McNemar p" in printed and "| human-3 | completed | completed |" in printed
    assert (tmp_path / "report.md").read_text().startswith("# Paired comparison")
    assert (tmp_path / "paired_mean_abs_m.png").stat().st_size > 10_000
    with open(tmp_path / "paired_mean_abs_m.csv") as f:
        table = list(csv.DictReader(f))
    figure_data = {k: [float(r[k]) for r in table] for k in ("pd-ff", "heavy")}
    assert len(table) == 4 and np.all(np.isnan(figure_data["heavy"]))  # dropped: not plotted
    # The paired statistics, recomputed here from the CSV: fuzzy minus pd-ff per operator.
    value = {(r["operator"], r["variant"]): float(r["mean_abs_m"]) for r in rows}
    ops = sorted({r["operator"] for r in rows})
    d = np.array([value[(o, "fuzzy-pd-ff")] - value[(o, "pd-ff")] for o in ops])
    half = sps.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size)
    got = summary["statistics"]["mean_abs_m"]["versus"]["pd-ff"]
    assert got["operators"] == ops
    np.testing.assert_allclose(got["difference"]["mean"], d.mean(), rtol=1e-12)
    np.testing.assert_allclose(
        [got["difference"]["ci_low"], got["difference"]["ci_high"]],
        [d.mean() - half, d.mean() + half],
        rtol=1e-9,
    )
    assert got["wins"] == int(np.sum(d < 0)) and got["losses"] == int(np.sum(d > 0))
    # The figure's table holds the runs' values (written with 9 significant digits).
    np.testing.assert_allclose(figure_data["pd-ff"], [value[(o, "pd-ff")] for o in ops], rtol=1e-8)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--variant", "pd-ff"], "at least two --variant"),
        (["--variant", "pd-ff", "--variant", "pd-ff"], "variant label 'pd-ff' is used twice"),
        (["--variant", "pd-ff", "--variant", "x: ball.no_such_key=1"], "variant 'x': "),
        (
            ["--variant", "pd-ff", "--variant", "fuzzy-pd-ff", "--humans", "1"],
            "--humans: must be an integer >= 2",
        ),
        (["--variant", "pd-ff", "--variant", "x: seed.value=1"], "seed is a value, not a table"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["compare", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_run_summary_carries_the_headline_metrics_of_the_run() -> None:
    from bimanual.experiments import comparison as cmp
    from bimanual.sim.run import simulate

    names = list(cmp.RunSummary.columns())
    first = names.index(cmp.HEADLINE_FIELDS[0])
    assert names[first : first + len(cmp.HEADLINE_FIELDS)] == list(cmp.HEADLINE_FIELDS)
    base = load_scenario(PAPER).with_overrides({"time.duration_s": 1.5, "operator.duration_s": 1.5})
    results = simulate(base)
    summary = cmp.RunSummary.of("paper", "fuzzy", results)
    flat = results.metrics()["metrics"]
    for metric, name in zip(cmp.HEADLINE_METRICS, cmp.HEADLINE_FIELDS, strict=True):
        if metric.endswith(SLIP):  # the ball's slip: a MuJoCo ball's, none on this plant
            assert getattr(summary, name) is None and flat[metric] is None
            continue
        assert getattr(summary, name) == flat[metric] and flat[metric] is not None
    # the original fields keep their values
    d = results.metrics()["distance_error"]
    assert (summary.mean_abs_m, summary.var_m2, summary.max_abs_m) == (
        d["mean_abs_m"],
        d["var_m2"],
        d["max_abs_m"],
    )


def test_compare_pairs_every_headline_metric(tmp_path: Path) -> None:
    from bimanual.experiments import comparison as cmp
    from bimanual.experiments.variants import METRICS, write

    base = load_scenario(PAPER).with_overrides({"time.duration_s": 1.5, "operator.duration_s": 1.5})
    variants = (parse_variant("fuzzy-pd-ff"), parse_variant("pd-ff"))
    result = compare(CompareConfig(base, variants, n_humans=3, processes=1))
    assert set(cmp.HEADLINE_FIELDS) < set(METRICS) <= set(result["statistics"])
    write(result, tmp_path)
    with open(tmp_path / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert set(cmp.HEADLINE_FIELDS) <= set(rows[0])
    report = (tmp_path / "report.md").read_text()
    for metric in cmp.HEADLINE_FIELDS:
        if metric.endswith(SLIP):  # a MuJoCo ball's: empty on this plant, and not paired
            assert {r[metric] for r in rows} == {""}
            assert result["statistics"][metric]["versus"]["pd-ff"]["difference"] is None
            continue
        value = {(r["operator"], r["variant"]): float(r[metric]) for r in rows}
        if metric == "steady_distance_error_drift_m":  # signed: compared by magnitude
            value = {k: abs(v) for k, v in value.items()}
            assert result["statistics"][metric]["magnitude"] and f"**abs({metric})**" in report
        else:
            assert f"**{metric}**" in report
        ops = sorted({r["operator"] for r in rows})
        d = np.array([value[(o, "fuzzy-pd-ff")] - value[(o, "pd-ff")] for o in ops])
        got = result["statistics"][metric]["versus"]["pd-ff"]
        np.testing.assert_allclose(got["difference"]["mean"], d.mean(), rtol=1e-12)
        assert got["wins"] == int(np.sum(d < 0)) and got["losses"] == int(np.sum(d > 0))


def test_a_metric_with_no_finite_values_has_no_statistics() -> None:
    """Runs of 0.5 s end inside the 1 s start-up window: the steady metrics are None."""
    base = load_scenario(PAPER).with_overrides({"time.duration_s": 0.5, "operator.duration_s": 0.5})
    variants = (parse_variant("fuzzy-pd-ff"), parse_variant("pd-ff"))
    result = compare(CompareConfig(base, variants, n_humans=2, processes=1))
    assert all(r["steady_torque_rms_nm"] is None for r in result["rows"])
    table = result["statistics"]["steady_torque_rms_nm"]
    assert table["per_variant"]["pd-ff"] == {"n": 0}
    assert table["versus"]["pd-ff"]["difference"] is None
    startup = result["statistics"]["startup_max_abs_distance_error_m"]["versus"]["pd-ff"]
    assert len(startup["operators"]) == 3 and startup["difference"] is not None


def test_a_comparison_where_every_run_drops_the_ball_still_writes_its_report(
    tmp_path: Path,
) -> None:
    """No completed run: the counts, an empty figure that says so, and exit 0."""
    heavy = "--set", "follower.plant.payload_kg=0.3"  # every controller drops the ball
    args = ["compare", "--variant", "fuzzy-pd-ff", "--variant", "pd-ff", *heavy]
    assert main([*args, *SHORT, "--humans", "2", "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcomes"] == {v: {"ball_dropped": 3} for v in ("fuzzy-pd-ff", "pd-ff")}
    assert (tmp_path / "paired_mean_abs_m.png").stat().st_size > 5_000
    assert (tmp_path / "paired_mean_abs_m.csv").read_text().count("\n") == 1  # the header


def test_saved_runs_are_run_directories_the_viewer_reads(tmp_path: Path) -> None:
    from bimanual.teleop.recording import find_runs, read_recording

    args = ["compare", "--variant", "fuzzy-pd-ff", "--variant", "pd-ff", *SHORT, "--humans", "2"]
    save = ["--save-runs", "human-2", "--processes", "1", "--out", str(tmp_path)]
    assert main([*args, *save]) == 0
    runs = find_runs([tmp_path / "runs"])
    assert [(p.parent.name, p.name) for p in runs] == [
        ("human-2", "fuzzy-pd-ff"),
        ("human-2", "pd-ff"),
    ]
    with open(tmp_path / "runs.csv") as f:
        rows = {(r["operator"], r["variant"]): r for r in csv.DictReader(f)}
    for path in runs:
        recording = read_recording(path)
        summary = json.loads((path / "summary.json").read_text())
        row = rows[("human-2", path.name)]  # the saved run is the compared run
        assert summary["distance_error"]["mean_abs_m"] == pytest.approx(float(row["mean_abs_m"]))
        assert recording.n_ticks == 501  # 0.5 s at 1 kHz and the initial row


def test_save_runs_names_a_known_operator(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["compare", "--variant", "fuzzy-pd-ff", "--variant", "pd-ff", *SHORT, "--humans", "2"]
    assert main([*args, "--save-runs", "human-9", "--out", str(tmp_path)]) == 2
    assert "--save-runs 'human-9': no such operator" in capsys.readouterr().err


def test_the_report_lists_each_variant_s_controller_and_its_parameters(tmp_path: Path) -> None:
    args = ["compare", "--variant", "pd-ff", "--variant", "impedance", *SHORT]
    assert main([*args, "--humans", "2", "--processes", "1", "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    impedance = summary["controllers"]["impedance"]
    assert impedance["structure"] == "cartesian"
    table = load_scenario(DEFAULT_SCENARIO).config.controller.table("impedance")
    assert impedance["parameters"]["impedance.squeeze_force_n"] == table.squeeze_force_n
    assert "kp0_nm_per_rad" not in impedance["parameters"]  # impedance does not read Kp0
    assert summary["controllers"]["pd-ff"]["parameters"]["kp0_nm_per_rad"][0] == 18.4
    report = (tmp_path / "report.md").read_text()
    assert "- **impedance**: `impedance` (cartesian): " in report
    assert "`impedance.stiffness_n_per_m` = [300, 146, 120]" in report
    with open(tmp_path / "error_effort.csv") as f:
        assert next(csv.reader(f)) == ["pd-ff", "impedance"]


def test_the_fuzzy_controls_are_named_variants() -> None:
    """fuzzy-floor / fuzzy-max: fixed gains at the rule bases' computed output range;
    fuzzy-range-schedule: the gain schedule over that range with the fuzzy input scales;
    fuzzy-mean: fixed at the fuzzy gains' time mean on the training operators."""
    from bimanual.experiments import comparison as cmp

    base = load_scenario(PAPER).with_overrides({"time.duration_s": 0.5, "operator.duration_s": 0.5})
    base = base.with_overrides({"controller.fuzzy.e_scale_rad": [0.001] * 7})  # a calibrated scale
    names = ("fuzzy-pd-ff", "fuzzy-floor", "fuzzy-max", "fuzzy-mean", "fuzzy-range-schedule")
    config = CompareConfig(base, tuple(parse_variant(n) for n in names), n_humans=2, processes=2)
    sc = config.scenarios
    r = cmp.fuzzy_range(base)
    kp0 = np.asarray(base.config.controller.kp0_nm_per_rad)
    dkp = np.asarray(base.config.controller.table("fuzzy").dkp_max_nm_per_rad)
    floor, top = sc["fuzzy-floor"].config.controller, sc["fuzzy-max"].config.controller
    assert floor.name == top.name == "pd-ff"
    assert np.allclose(floor.kp0_nm_per_rad, kp0 + r.dkp.y_min * dkp)
    assert np.allclose(top.kp0_nm_per_rad, kp0 + r.dkp.y_max * dkp)
    # the paper's rule bases with centroid: never Kp0 (y = 0), never Kp0 + dKp_max (y = 1)
    assert 0.2 < r.dkp.y_min < r.dkp.y_max < 0.9
    schedule = sc["fuzzy-range-schedule"].config.controller
    table = schedule.table("gain_schedule")
    assert schedule.name == "gain-schedule" and list(table.e_scale_rad) == [0.001] * 7
    assert np.allclose(schedule.kp0_nm_per_rad, floor.kp0_nm_per_rad)
    assert np.allclose(table.dkp_max_nm_per_rad, (r.dkp.y_max - r.dkp.y_min) * dkp)
    mean = sc["fuzzy-mean"].config.controller
    assert mean.name == "pd-ff"
    assert np.all(np.asarray(mean.kp0_nm_per_rad) >= np.asarray(floor.kp0_nm_per_rad) - 1e-12)
    assert np.all(np.asarray(mean.kp0_nm_per_rad) <= np.asarray(top.kp0_nm_per_rad) + 1e-12)
    result = compare(config)
    assert result["variants"]["fuzzy-mean"] == {"control": cmp.DESCRIPTIONS[cmp.FIXED_MEAN]}
    assert set(result["outcome_statistics"]["per_controller"]) == set(names)
