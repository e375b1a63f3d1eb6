"""``fuzzy calibrate``: the stated percentile, disjoint seeds, the written scenario, activity."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomlkit

from bimanual.cli import main
from bimanual.commands import fuzzy as fuzzy_command
from bimanual.errors import InputError
from bimanual.experiments.calibration import (
    Calibration,
    calibrate,
    calibrated_toml,
    format_seeds,
    parse_seeds,
    training_inputs,
)
from bimanual.operator import HumanOperator
from bimanual.scenario.loading import Scenario, load_scenario
from bimanual.sim.fuzzy_activity import fuzzy_activity
from bimanual.sim.run import simulate

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"
SEEDS = (1000, 1001)


@pytest.fixture(scope="module")
def short() -> Scenario:
    return load_scenario(PAPER).with_overrides({"time.duration_s": 2.0})


@pytest.fixture(scope="module")
def calibrated(short: Scenario) -> Calibration:
    return calibrate(short, SEEDS, 90.0)


def test_scales_are_the_stated_percentile(short: Scenario, calibrated: Calibration) -> None:
    abs_e, abs_de, _ = training_inputs(short, SEEDS)
    # The same runs by hand: the law's inputs, e_k and dq_d[k+1] - dq_f[k], pooled.
    e_hand, de_hand = [], []
    for seed in SEEDS:
        # the training operators start as the scenario's own operator does
        table = short.config.operator
        human = HumanOperator(seed=seed, duration=2.0, start=table.start, ramp_s=table.ramp_s)
        run = simulate(short.with_controller("pd-ff"), human)
        e_hand.append(np.abs(run["e"][:-1]))
        de_hand.append(np.abs(run["dq_d"][1:] - run["dq_f"][:-1]))
    assert np.array_equal(abs_e, np.concatenate(e_hand))
    assert np.array_equal(abs_de, np.concatenate(de_hand))
    assert np.array_equal(calibrated.e_scale_rad, np.percentile(abs_e, 90.0, axis=0))
    assert np.array_equal(calibrated.de_scale_rad_s, np.percentile(abs_de, 90.0, axis=0))
    assert calibrated.n_ticks == 2 * 2000 and not calibrated.e_floored.any()


def test_floor_keeps_a_scale_positive(short: Scenario) -> None:
    cal = calibrate(short, (1000,), 90.0, e_floor_rad=1.0, de_floor_rad_s=10.0)
    assert np.all(cal.e_scale_rad == 1.0) and np.all(cal.de_scale_rad_s == 10.0)
    assert cal.e_floored.all() and cal.de_floored.all()


@pytest.mark.parametrize(
    ("seeds", "percentile", "message"),
    [
        ((3, 1000), 90.0, "training seeds 3 are evaluation operators' seeds"),
        ((), 90.0, "at least one training seed"),
        ((1000,), 0.0, r"percentile must be in \(0, 100\]"),
        ((1000,), 100.5, r"percentile must be in \(0, 100\]"),
    ],
)
def test_bad_calibrations_are_refused(
    short: Scenario, seeds: tuple[int, ...], percentile: float, message: str
) -> None:
    with pytest.raises(InputError, match=message):
        calibrate(short, seeds, percentile)


def test_overlap_with_given_evaluation_seeds_is_refused(short: Scenario) -> None:
    with pytest.raises(InputError, match="1000-1001 are evaluation"):
        calibrate(short, SEEDS, evaluation_seeds=range(990, 1002))


def test_seed_ranges_round_trip() -> None:
    assert parse_seeds("1000-1002,1005") == (1000, 1001, 1002, 1005)
    assert format_seeds((1005, 1000, 1001, 1002)) == "1000-1002,1005"
    with pytest.raises(InputError):
        parse_seeds("10-a")


def test_calibrated_inputs_leave_zo_and_the_papers_do_not(
    short: Scenario, calibrated: Calibration
) -> None:
    # Training shares under the calibrated scales: well out of ZO.
    assert np.all(calibrated.e_leaves_zero > 0.5) and np.all(calibrated.de_leaves_zero > 0.5)
    # A held-out operator, the fuzzy controller itself, with the paper's and calibrated scales.
    human = HumanOperator(seed=1, duration=2.0)
    papers = fuzzy_activity(simulate(short, human))
    ours = fuzzy_activity(simulate(short.with_overrides(calibrated.overrides()), human))
    assert papers.e_leaves_zero.max() == 0.0 and papers.de_leaves_zero.max() < 0.05
    assert np.mean(ours.e_leaves_zero) > 0.3 and np.mean(ours.de_leaves_zero) > 0.3


def test_cli_writes_a_scenario_with_its_comments(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cal.toml"
    argv = ["fuzzy", "calibrate", "--scenario", str(PAPER), "--training-seeds", "1000-1001",
            "--duration", "2", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "r_shoulder_pitch" in printed and f"wrote {out}" in printed
    scenario = load_scenario(out)
    fuzzy = scenario.config.controller.table("fuzzy")
    cal = calibrate(
        load_scenario(PAPER).with_overrides({"time.duration_s": 2.0}), (1000, 1001), 90.0
    )
    assert (
        list(fuzzy.e_scale_rad) == cal.rounded()[0]
        and list(fuzzy.de_scale_rad_per_s) == cal.rounded()[1]
    )
    assert list(scenario.config.controller.table("gain_schedule").e_scale_rad) == cal.rounded()[0]
    assert (
        list(scenario.config.controller.table("gain_schedule").de_scale_rad_per_s)
        == cal.rounded()[1]
    )
    text = out.read_text()
    assert "--training-seeds 1000-1001 --percentile 90 --duration 2" in text.splitlines()[1]
    assert "e_scale_rad = [" in text  # the unit in the key, not the comment
    assert "# calibrated: 90th percentile of |e| per joint, pd-ff" in text
    assert scenario.config.time.duration_s == 20.0  # the file's own, not the training's
    assert scenario.config.name == "paper-calibrated"
    # Only the differences: extends, name, description and the two tables' scales.
    own = tomllib.loads(text)
    assert sorted(own) == ["controller", "description", "extends", "name"]
    assert {k: sorted(v) for k, v in own["controller"].items()} == {
        "fuzzy": ["de_scale_rad_per_s", "e_scale_rad"],
        "gain_schedule": ["de_scale_rad_per_s", "e_scale_rad"],
    }
    assert (out.parent / own["extends"]).resolve() == PAPER.resolve()
    # Everything else is paper.toml's, as resolved.
    paper = load_scenario(PAPER).with_overrides({"name": "paper-calibrated", **cal.overrides()})
    assert {**scenario.raw, "description": ""} == {**paper.raw, "description": ""}


def test_a_gain_schedule_the_base_lacks_is_written_whole(
    tmp_path: Path, calibrated: Calibration
) -> None:
    raw = tomllib.loads(PAPER.read_text())
    del raw["controller"]["gain_schedule"]
    base = tmp_path / "base.toml"
    base.write_text(tomlkit.dumps(raw))
    out = tmp_path / "out" / "cal.toml"
    out.parent.mkdir()
    out.write_text(calibrated_toml(base, out, calibrated, load_scenario(base)))
    assert tomllib.loads(out.read_text())["extends"] == "../base.toml"
    schedule = load_scenario(out).with_controller("gain-schedule").config.controller
    fuzzy = schedule.table("fuzzy")
    table = schedule.table("gain_schedule")
    assert (
        table.dkp_max_nm_per_rad == fuzzy.dkp_max_nm_per_rad
        and table.dkd_max_nm_s_per_rad == fuzzy.dkd_max_nm_s_per_rad
    )
    assert list(table.e_scale_rad) == calibrated.rounded()[0] == list(fuzzy.e_scale_rad)


def test_overrides_set_every_table_that_judges_the_same_errors(
    short: Scenario, calibrated: Calibration
) -> None:
    variant = short.with_overrides(calibrated.overrides())
    e, de = calibrated.rounded()
    for key in ("fuzzy", "gain_schedule"):
        table = variant.config.controller.table(key)
        assert list(table.e_scale_rad) == e and list(table.de_scale_rad_per_s) == de


@pytest.mark.parametrize(
    "extra",
    [
        ["--training-seeds", "1-3"],
        ["--percentile", "0"],
        ["--percentile", "101"],
        ["--scenario", "no-such.toml"],
        ["--duration", "-1"],
    ],
)
def test_cli_bad_input_exits_2(
    tmp_path: Path, extra: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["fuzzy", "calibrate", "--scenario", str(PAPER), "--out", str(tmp_path / "x.toml")]
    assert main(argv + extra) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error:" in err
    assert not (tmp_path / "x.toml").exists()


def test_committed_calibrated_scenario_loads() -> None:
    scenario = load_scenario(ROOT / "configs" / "paper-calibrated.toml")
    assert max(scenario.config.controller.table("fuzzy").e_scale_rad) < 1e-3


#: fuzzy-grasp's scale keys in the order of its recorded ``estimate`` (the law's docstring).
GRASP_KEYS = (
    "position_e_scale_m",
    "orientation_e_scale_rad",
    "position_de_scale_m_per_s",
    "orientation_de_scale_rad_per_s",
)


def test_cli_task_space_writes_the_percentiles_of_the_recorded_estimate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "grasp.toml"
    argv = ["fuzzy", "calibrate", "--scenario", str(PAPER), "--controller", "fuzzy-grasp",
            "--training-seeds", "1000-1001", "--duration", "0.3", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert "orientation_de_scale_rad_per_s" in capsys.readouterr().out
    # The same runs by hand: fuzzy-grasp with its scale box at 1 (the fixed-gain law), the
    # inputs each tick's law saw being the estimate's rows after the first.
    box = {f"controller.fuzzy_grasp.{k}_scale_{m}": 1.0
           for k in ("stiffness", "damping") for m in ("min", "max")}  # fmt: skip
    fixed = load_scenario(PAPER).with_overrides(
        {"time.duration_s": 0.3, "controller.name": "fuzzy-grasp", **box}
    )
    table = fixed.config.operator
    runs = [
        simulate(fixed, HumanOperator(seed=s, duration=0.3, start=table.start, ramp_s=table.ramp_s))
        for s in SEEDS
    ]
    x = np.concatenate([r["estimate"][1:] for r in runs])
    assert x.shape == (2 * 300, 4) and np.all(x[-1] > 0.0)
    want = [float(f"{v:.3g}") for v in np.percentile(x, 90.0, axis=0)]
    own = tomllib.loads(out.read_text())
    assert {k: sorted(v) for k, v in own["controller"].items()} == {
        "fuzzy_grasp": sorted(GRASP_KEYS)
    }
    assert [own["controller"]["fuzzy_grasp"][k] for k in GRASP_KEYS] == want
    loaded = load_scenario(out).config.controller.table("fuzzy_grasp")
    assert [getattr(loaded, k) for k in GRASP_KEYS] == want
    assert "--controller fuzzy-grasp" in out.read_text().splitlines()[1]


@pytest.mark.parametrize(
    ("option", "scenario_controller", "chosen"),
    [
        (None, "fuzzy-pd-ff", "fuzzy-pd-ff"),
        (None, "pd-ff", "fuzzy-pd-ff"),
        (None, "fuzzy-grasp", "fuzzy-grasp"),
        ("fuzzy-grasp", "pd-ff", "fuzzy-grasp"),
        ("fuzzy-pd-ff", "fuzzy-grasp", "fuzzy-pd-ff"),
    ],
)
def test_the_scheduler_calibrated_follows_the_option_then_the_scenario(
    option: str | None, scenario_controller: str, chosen: str
) -> None:
    args = argparse.Namespace(controller=option)
    assert fuzzy_command._calibrated(args, scenario_controller) == chosen
