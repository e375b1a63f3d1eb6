"""``bimanual reproduce --quick`` end to end: report, figures and summary, all finite.

The one quick reproduction of the suite is first started in a subprocess and SIGKILLed
mid-run: no worker may outlive it (``die_with_parent``), and the folder may hold nothing that
reads as complete; the fixture's run is then the rerun with ``--overwrite``, which completes.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, NamedTuple

import pytest

from bimanual.cli import main
from bimanual.experiments import comparison as cmp
from bimanual.experiments.reproduction import IK_PHASE
from bimanual.versions import command_line, git_commit
from markdown_tables import check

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


def _children(pid: int) -> set[int]:
    """The live (not zombie) processes whose parent is ``pid`` (Linux /proc)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        state, ppid = stat.rsplit(")", 1)[1].split()[:2]
        if int(ppid) == pid and state != "Z":
            found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie has ended)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


class Killed(NamedTuple):
    """What a SIGKILL of ``reproduce`` mid-run left: workers still alive, files in --out."""

    workers: set[int]
    survivors: list[int]
    names: set[str]
    sub_summaries: list[dict[str, Any]]


def _kill_mid_run(args: list[str], out: Path) -> Killed:
    """Start ``bimanual ARGS`` in a subprocess, SIGKILL it once its pool's workers run."""
    argv = [sys.executable, "-m", "bimanual.cli", *args]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    workers: set[int] = set()
    deadline = time.monotonic() + 300
    while len(workers) < 2:  # the pool's workers are running (after the --out check)
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no worker started"
        workers |= _children(proc.pid)
        time.sleep(0.02)
    time.sleep(1.0)  # mid-run: the workers compile or simulate
    workers |= _children(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    end = time.monotonic() + 10
    while any(_alive(w) for w in workers) and time.monotonic() < end:
        time.sleep(0.05)
    survivors = [w for w in workers if _alive(w)]
    for w in survivors:  # do not leave them running whatever the outcome
        os.kill(w, signal.SIGKILL)
    subs = [json.loads(p.read_text()) for p in out.glob("*/summary.json")]
    return Killed(workers, survivors, {p.name for p in out.iterdir()}, subs)


#: The SIGKILLed first attempt of each quick run, by its folder.
_KILLED: dict[Path, Killed] = {}


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("reproduce")
    # an earlier reproduction: --overwrite clears it before any work
    (out / "summary.json").write_text(json.dumps({"run_id": "earlier"}))
    (out / "report.html").write_text("<html>earlier</html>")
    # the default scenarios (the packaged paper and icub-realistic), from a folder that is
    # not the repository's
    args = ["reproduce", "--quick", "--out", str(out), "--overwrite"]
    _KILLED[out] = _kill_mid_run(args, out)
    here = Path.cwd()
    os.chdir(out.parent)
    try:
        assert main(args) == 0  # the rerun, with --overwrite, completes
    finally:
        os.chdir(here)
    return out


def test_a_sigkilled_reproduce_leaves_no_worker_and_no_false_complete_run(
    quick_run: Path,
) -> None:
    killed = _KILLED[quick_run]
    assert len(killed.workers) >= 2
    assert not killed.survivors, f"workers outlived the SIGKILL: {killed.survivors}"
    # nothing that reads as a complete reproduction: no summary, no report (the earlier
    # one was cleared first, the new one comes last); partial data only, or hidden files
    assert not killed.names & {"summary.json", "report.html", "report.md"}, killed.names
    assert all(sub["run_id"] for sub in killed.sub_summaries)  # a sub-run's names its files
    summary = json.loads((quick_run / "summary.json").read_text())
    assert summary["run_id"] != "earlier" and (quick_run / "report.html").stat().st_size > 10_000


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


def test_the_report_is_fit_to_print_and_says_it_is_quick(quick_run: Path) -> None:
    md = (quick_run / "report.md").read_text()
    html = (quick_run / "report.html").read_text()
    assert check(md) >= 18  # every table renders on a code host, |d| in a header too
    for text in (md, html):
        assert "None" not in text
        assert "Quick run (--quick)" in text.split("Against the paper", 1)[0]
        assert "<details><summary>Parameters and software (TOML)</summary>" in text
    body = md.split("<details>", 1)[0]  # the report, without its folded parameters
    assert not re.search(r"\d\.\d+e[+-]\d\d", body), "a %.3e number in the report"
    summary = json.loads((quick_run / "summary.json").read_text())
    # run in this process (cli.main): the command line is this process's
    assert summary["quick"] is True and summary["command"] == command_line()
    assert summary["commit"] == git_commit() and summary["commit"] in md
    assert (quick_run / "figures" / "fig7_tracking.svg").is_file()


def test_summary_holds_finite_numbers(quick_run: Path) -> None:
    summary = json.loads((quick_run / "summary.json").read_text())
    # 6 controllers x (paper operator + 2 humans), every one holding the ball
    assert len(summary["rows"]) == 18
    assert {r["outcome"] for r in summary["rows"]} == {"completed"}
    numbers = _numbers({k: summary[k] for k in ("rows", "ik", "wall_time_s")})
    assert numbers and all(math.isfinite(x) for x in numbers)
    stats = summary["statistics"]["mean_abs_m"]
    assert stats["operators"] == ["human-1", "human-2"]
    assert math.isfinite(stats["versus"]["fixed (Kp0, Kd0)"]["difference"]["ci_low"])
    assert summary["ik"]["clik"]["max_error_m"] < summary["ik"]["paper"]["max_error_m"]
    robust = summary["robustness"]
    assert [r["controller"] for r in robust] == list(cmp.CONTROLLERS)
    assert all(r["payload_kg"] == 0.1 and math.isfinite(r["mean_abs_m"]) for r in robust)


def test_the_phases_account_for_the_wall_time(quick_run: Path) -> None:
    summary = json.loads((quick_run / "summary.json").read_text())
    phases = dict(summary["phase_wall_times_s"])
    beside = phases.pop(IK_PHASE)  # on its own process, overlapping the others
    assert list(phases) == [
        "loading and calibration",
        "the fuzzy controls (range, training time-mean)",
        "comparison",
        "realistic follower",
        "contact physics",
        "paper's choices and robustness",
        "figures",
        "waiting for the IK experiment",
    ]
    assert all(t >= 0.0 for t in phases.values()) and beside > 0.0
    # Only the statistics after the last phase are outside the phases.
    assert 0.0 < summary["wall_time_s"] - sum(phases.values()) < 0.1 * summary["wall_time_s"]
    md = (quick_run / "report.md").read_text()
    assert f"{IK_PHASE} {beside:.1f} s" in md


#: A fresh process: reproduce's compile stage, then what its runs and figures call after it.
_AFTER_THE_STAGE = """
from pathlib import Path
from bimanual.experiments import comparison as cmp, reproduction as r
from bimanual.fuzzy import read_fis, shipped_fis
from bimanual.fuzzy.inference import evaluate_batch
from bimanual.fuzzy.surface import control_surface
from bimanual.tick import loop
from bimanual.sim.run import simulate
from bimanual.scenario.loading import load_scenario

base = load_scenario(Path("configs/paper.toml")).with_overrides({"time.duration_s": 0.01})
r._compile_loop(base)
r._compile_law_ik_and_analysis()
staged = {f: set(f.signatures) for f in (loop._assemble, evaluate_batch)}
controls = cmp.time_mean_gains(base, (1000,), processes=1)  # the range, a training run
for label in cmp.CONTROLLERS:  # a worker's runs: several loops of each law
    for _ in range(2):
        simulate(cmp.controller_scenario(base, label, controls))
control_surface(read_fis(shipped_fis("paper_dkd")))  # as the report's figures draw it
print([bool(s) and set(f.signatures) == s for f, s in staged.items()])
"""


def test_the_compile_stage_compiles_what_the_runs_call_after_it() -> None:
    # Each kernel a run or a figure compiles after the stage is compiled by every worker
    # that calls it first, at once: the stage must leave none to them.
    done = subprocess.run(
        [sys.executable, "-c", _AFTER_THE_STAGE], cwd=ROOT, capture_output=True, text=True,
        timeout=600, check=True,
    )  # fmt: skip
    assert done.stdout.strip().splitlines()[-1] == "[True, True]"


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
    assert set(stat["per_controller"]) == set(cmp.CONTROLLERS)
    assert len(real["rows"]) == 18  # 6 controllers x (the paper's + 2 human operators)
    assert "## On a realistic iCub follower" in (quick_run / "report.md").read_text()


@pytest.mark.parametrize("section", ["main", "realistic"])
def test_outcomes_come_first_and_no_statistic_pairs_an_incomplete_run(
    quick_run: Path, section: str
) -> None:
    summary = json.loads((quick_run / "summary.json").read_text())
    part = summary if section == "main" else summary["realistic"]
    humans = [r for r in part["rows"] if r["operator"] != cmp.PAPER_OPERATOR]
    done = {(r["operator"], r["controller"]) for r in humans if r["outcome"] == "completed"}
    for c, o in part["outcomes"]["per_controller"].items():
        assert o["completed"] == sum(1 for _, v in done if v == c) and o["runs"] == 2
        w = o["completion"]
        assert 0.0 <= w["ci_low"] <= o["completed"] / 2 <= w["ci_high"] <= 1.0
    for table in part["statistics"].values():
        for c, vs in table["versus"].items():
            both = sorted(o for o, v in done if v == c and (o, cmp.FUZZY) in done)
            assert vs["operators"] == both and vs["pairs"] == len(both)
    split = part["level_vs_rules"]["steady_mean_abs_distance_error_m"]
    every = {
        o for o, _ in done if all((o, c) in done for c in (cmp.FIXED, cmp.FIXED_MEAN, cmp.FUZZY))
    }
    assert split["operators"] == sorted(every) and split["pairs"] == len(every)
    # the floor and maximum, computed from the rule bases: strictly inside (1, 2) x Kp0
    r = part["fuzzy_range"]
    assert 1.0 < min(r["kp_floor_over_kp0"]) < max(r["kp_max_over_kp0"]) < 2.0
    assert r["training_operators"] == [f"human-{s}" for s in (1000, 1001)]


def test_the_report_shows_every_operators_outcome_and_the_controls(quick_run: Path) -> None:
    md = (quick_run / "report.md").read_text()
    assert md.count("**Every operator's outcome, every controller**") == 2  # main, realistic
    assert md.count("| human-2 | ") >= 2 and "95% Wilson" in md and "exact McNemar" in md
    assert "the fuzzy gains never go below Kp = 1.2" in md and "level's share" in md
    assert "top of fuzzy range" not in md


def test_the_contact_section_runs_two_short_runs_on_mujoco_or_says_why_not(
    quick_run: Path,
) -> None:
    """--quick's section "On contact physics": fuzzy and fixed gains, 0.5 s, the paper's
    operator, on MuJoCo; without the [mujoco] extra one line saying so."""
    from bimanual.experiments.contact_section import QUICK_DURATION_S, mujoco_missing

    contact = json.loads((quick_run / "summary.json").read_text())["contact"]
    report = (quick_run / "report.md").read_text()
    section = report.split("## On contact physics", 1)[1].split("\n## ", 1)[0]
    if mujoco_missing() is not None:
        assert contact["run"] is False and contact["reason"] in section
        return
    assert contact["run"] is True
    rows = contact["rows"]
    assert [(r["operator"], r["controller"]) for r in rows] == [
        (cmp.PAPER_OPERATOR, cmp.FUZZY),
        (cmp.PAPER_OPERATOR, cmp.FIXED),
    ]
    assert all(r["outcome"] == "completed" and r["mean_abs_m"] > 0.0 for r in rows)
    assert f"{len(rows)} runs of {QUICK_DURATION_S} s" in section
