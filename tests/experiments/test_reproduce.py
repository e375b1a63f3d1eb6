"""``bimanual reproduce --quick`` end to end: report, figures and summary, all finite."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from bimanual.cli import main

ROOT = Path(__file__).resolve().parents[2]


def _numbers(node: Any) -> list[float]:
    if isinstance(node, bool):
        return []
    if isinstance(node, int | float):
        return [float(node)]
    if isinstance(node, dict):
        return [x for v in node.values() for x in _numbers(v)]
    if isinstance(node, list):
        return [x for v in node for x in _numbers(v)]
    return []


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reproduce")
    scenario = ROOT / "configs" / "paper.toml"
    assert main(["reproduce", "--quick", "--scenario", str(scenario), "--out", str(out)]) == 0
    return out


def test_report_and_figures_exist(quick_run: Path) -> None:
    html = (quick_run / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 10  # every figure embedded: opens offline
    assert "http://" not in html and "https://" not in html
    md = (quick_run / "report.md").read_text()
    assert "| Fig. 7 mean |" in md and "Wall time of the whole reproduction" in md
    assert "## What the paper's own choices do" in md and "| step start (the paper's) |" in md
    assert "## The fuzzy inputs" in md and "calibrated: 90th percentile" in md
    assert "| max palm tilt [deg] |" in md  # the largest tilt of every run
    assert (quick_run / "figures" / "rule_activity.png").stat().st_size > 10_000
    for name in ("fig7_tracking", "fig7_error", "fig8_joint_errors", "fuzzy_gains", "contact"):
        assert (quick_run / "figures" / f"{name}.png").stat().st_size > 10_000
    for name in ("fig7_tracking", "fig7_error", "fig8_joint_errors", "fuzzy_gains", "contact"):
        assert (quick_run / "figures" / f"{name}.csv").read_text().count("\n") > 100
    for name in ("surface_dkp", "surface_dkd"):  # 61 x 61 grid, header first
        assert (quick_run / "figures" / f"{name}.csv").read_text().count("\n") == 61 * 61 + 1
    for mode in ("paper", "clik"):
        assert (quick_run / f"ik-{mode}" / "ik_precision.png").is_file()
        assert (quick_run / f"ik-{mode}" / "ik_precision.csv").read_text().count("\n") > 100


def test_summary_holds_finite_numbers(quick_run: Path) -> None:
    summary = json.loads((quick_run / "summary.json").read_text())
    # 3 controllers x (paper operator + 2 humans), every one holding the ball
    assert len(summary["rows"]) == 9
    assert {r["outcome"] for r in summary["rows"]} == {"completed"}
    numbers = _numbers({k: summary[k] for k in ("rows", "ik", "wall_time_s")})
    assert numbers and all(math.isfinite(x) for x in numbers)
    stats = summary["statistics"]["mean_abs_m"]
    assert stats["operators"] == ["human-1", "human-2"]
    assert math.isfinite(stats["versus"]["fixed (Kp0, Kd0)"]["difference"]["ci_low"])
    assert summary["ik"]["clik"]["max_error_m"] < summary["ik"]["paper"]["max_error_m"]
    robust = summary["robustness"]
    assert [r["controller"] for r in robust] == [
        "fuzzy",
        "fixed (Kp0, Kd0)",
        "fixed (top of fuzzy range)",
    ]
    assert all(r["payload_kg"] == 0.1 and math.isfinite(r["mean_abs_m"]) for r in robust)


def test_bad_arguments_exit_2_without_traceback(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reproduce", "--humans", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--humans: must be an integer >= 2" in err


def test_the_realistic_follower_is_compared_the_same_way(quick_run: Path) -> None:
    """The paired comparison with its fairness check also runs on configs/icub-realistic.toml."""
    summary = json.loads((quick_run / "summary.json").read_text())
    real = summary["realistic"]
    assert real["scenario"] == "icub-realistic.toml"
    stat = real["statistics"]["steady_mean_abs_distance_error_m"]
    assert set(stat["per_controller"]) == {
        "fuzzy",
        "fixed (Kp0, Kd0)",
        "fixed (top of fuzzy range)",
    }
    assert stat["versus"]["fixed (top of fuzzy range)"]["difference"]["n"] == 2
    assert len(real["rows"]) == 9  # 3 controllers x (the paper's + 2 human operators)
    assert "## On a realistic iCub follower" in (quick_run / "report.md").read_text()
