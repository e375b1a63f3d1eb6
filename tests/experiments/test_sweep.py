"""``bimanual sweep``: sweep files checked, points seeded, every run a row, datasets that do
not depend on the number of workers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from scipy import stats as sps

from bimanual.cli import main
from bimanual.experiments import sweep as sw

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "configs" / "paper.toml"

#: A short sweep: one invalid point (a ball too small to be held), one whose derivative gain
#: makes the digital servo diverge (a diverged row), over the paper's and two human operators.
SPEC = f"""
name = "test"
scenario = "{PAPER}"
seed = 7
mode = "grid"
operators = ["paper", "human-1..2"]
[set]
"controller.name" = "pd-ff"
"time.duration_s" = 1.2
[[param]]
key = "controller.kd0_nm_s_per_rad"
scale = true
values = [1.0, 16.0]
[[param]]
key = "ball.radius_m"
values = [0.065, 0.05]
[plot]
metric = "steady.mean_abs_distance_error_m"
"""


def _write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('key = "ball.radius_m"', 'key = "ball.radius"'), "unknown key ball.radius"),
        (("values = [0.065, 0.05]", "values = []"), "param.1.values: empty"),
        (("values = [0.065, 0.05]", "low = 0.07\nhigh = 0.07"), "empty range: must be > low"),
        (("values = [0.065, 0.05]", "low = 0.0\nhigh = 0.07\nlog = true"), "a log range needs"),
        (('mode = "grid"', 'mode = "latin"'), "mode: must be one of 'grid', 'random'"),
        (('mode = "grid"', 'mode = "random"'), 'draws: missing: mode = "random" needs draws'),
        (("seed = 7", "seed = 7\nsteps = 3"), "unknown key steps"),
        (('"human-1..2"', '"human-3..2"'), "'human-3..2': empty range"),
        (('"human-1..2"', '"robot-1"'), "expected 'paper', 'human-N' or 'human-A..B'"),
        (('"time.duration_s" = 1.2', '"time.duration_s" = -1.0'), "must be > 0"),
    ],
)
def test_a_bad_sweep_file_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], edit: tuple[str, str], message: str
) -> None:
    assert edit[0] in SPEC
    path = _write(tmp_path, SPEC.replace(*edit))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "sweep.toml" in err and message in err, err
    assert not (tmp_path / "out").exists()  # refused before any run


def test_random_points_depend_on_seed_and_index_only(tmp_path: Path) -> None:
    text = SPEC.replace('mode = "grid"', 'mode = "random"\ndraws = 5')
    text = text.replace("values = [1.0, 16.0]", "low = 0.5\nhigh = 2.0\nlog = true")
    five = sw.load_sweep(_write(tmp_path, text))
    three = sw.load_sweep(_write(tmp_path, text.replace("draws = 5", "draws = 3"), "b.toml"))
    assert three.points == five.points[:3]
    assert len({p["controller.kd0_nm_s_per_rad*"] for p in five.points}) == 5
    assert all(0.5 <= p["controller.kd0_nm_s_per_rad*"] <= 2.0 for p in five.points)
    seeds = {j.point: j.seed for j in five.jobs()}
    assert seeds == {i: sw.run_seed(7, i) for i in range(5)} and len(set(seeds.values())) == 5


def test_one_and_two_workers_give_the_same_dataset(tmp_path: Path) -> None:
    path = _write(tmp_path, SPEC)
    tables = []
    for n in (1, 2):
        out = tmp_path / f"w{n}"
        argv = ["sweep", str(path), "--out", str(out), "--workers", str(n), "--batch", "1"]
        assert main(argv) == 0
        tables.append(sw.read_dataset(out / "runs"))
        assert (out / "steady.mean_abs_distance_error_m.png").stat().st_size > 0
    one, two = tables
    assert one.num_rows == 12 and one.equals(two)
    rows = one.to_pylist()
    by_point = {p: {r["outcome"] for r in rows if r["point"] == p} for p in range(4)}
    assert by_point[0] == {"completed"}  # Kd0 as the file has it, the paper's ball
    assert by_point[1] == {"invalid"}  # a ball smaller than the hands' distance: refused
    assert by_point[2] == {"diverged"}  # 16 Kd0: the digital servo's wrist goes unstable
    invalid = next(r for r in rows if r["point"] == 1)
    assert "ball.radius_m" in invalid["error"] and invalid["steady.torque_rms_nm"] is None
    done = next(r for r in rows if r["point"] == 0 and r["operator"] == "paper")
    assert done["steady.mean_abs_distance_error_m"] > 0 and done["duration_s"] == pytest.approx(1.2)
    assert done["seed"] == sw.run_seed(7, 0)
    # sweep.json: the outcomes with the completions' Wilson interval
    counts = json.loads((tmp_path / "w1" / "sweep.json").read_text())["outcome_statistics"]
    completed = sum(r["outcome"] == "completed" for r in rows)
    assert (counts["completed"], counts["runs"]) == (completed, 12) and completed >= 3
    assert counts["diverged"] == sum(r["outcome"] == "diverged" for r in rows) >= 3
    assert counts["other"]["invalid"] == sum(r["outcome"] == "invalid" for r in rows)
    wilson = sps.binomtest(completed, 12).proportion_ci(method="wilson")
    assert counts["completion"]["ci_low"] == pytest.approx(wilson.low)


def test_a_batch_gives_each_run_the_row_it_gets_alone(tmp_path: Path) -> None:
    """run_batch shares a point's set-up and one recording buffer between its runs."""
    work = sw.load_sweep(_write(tmp_path, SPEC))
    jobs = work.jobs()
    alone = [sw.run_job(sw._point_scenario(work.base, j), j)[0] for j in jobs]
    batch = sw.run_batch(work.base, jobs).rows
    assert {r["outcome"] for r in batch} == {"completed", "invalid", "diverged"}
    assert [repr(r) for r in batch] == [repr(r) for r in alone]  # repr: NaN equals NaN
