"""The MuJoCo closed loop: deterministic, the same Results as the analytic backend, clear errors."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from bimanual.backends.mujoco import MujocoTable, simulate_engine
from bimanual.backends.mujoco.closed_loop import repeat_last_sensed
from bimanual.backends.mujoco.library import mujoco
from bimanual.cli import main
from bimanual.errors import InputError
from bimanual.operator import parse_operator_spec
from bimanual.scenario.loading import Scenario
from bimanual.sim.results import column_names
from bimanual.tick.step import signal_slices

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def brief(paper: Scenario) -> Scenario:
    """0.3 s of the paper's scenario with device noise, seeded (seed 7)."""
    return paper.with_overrides(
        {
            "time.duration_s": 0.3,
            "operator.duration_s": 0.3,
            "device.sampling.noise_std_m": 1e-4,
            "seed": 7,
        }
    )


def test_a_run_with_a_fixed_seed_is_bit_for_bit_repeatable(
    brief: Scenario, engine: MujocoTable
) -> None:
    source = parse_operator_spec("human:seed=3")
    a = simulate_engine(brief, engine, source)
    b = simulate_engine(brief, engine, source)
    assert a.outcome == b.outcome == "completed"
    assert np.array_equal(a.data, b.data)
    assert np.array_equal(a.extra, b.extra)
    # and the seed matters: another device-noise seed gives another run
    c = simulate_engine(brief.with_overrides({"seed": 8}), engine, source)
    assert not np.array_equal(a.data, c.data)


def test_simulate_backend_mujoco_writes_the_analytic_run_directory(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["simulate", "--backend", "mujoco", "--set", "time.duration_s=0.2", "--out", str(out)]
    args += ["--set", "operator.duration_s=0.2", "--scenario", str(ROOT / "configs" / "paper.toml")]
    assert main([*args, "--engine", str(ROOT / "configs" / "engine" / "mujoco.toml")]) == 0
    table = pq.read_table(out / "timeseries.parquet")
    assert table.column_names == column_names()  # the analytic backend's columns
    assert table.num_rows == 201
    summary = json.loads((out / "summary.json").read_text())
    assert summary["backend"] == "mujoco" and summary["outcome"] == "completed"
    assert 2.0 < summary["contact_force"]["max_n"] < 6.0  # the ball is squeezed, a few N
    assert pq.read_table(out / "engine.parquet").num_rows == 201


def test_bad_backend_input_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "bad.toml"
    bad.write_text("[mujoco]\ntimestep_s = 0.0003\n")  # does not divide the 1 ms tick
    args = ["simulate", "--backend", "mujoco", "--engine", str(bad), "--out", str(tmp_path)]
    assert main([*args, "--scenario", str(ROOT / "configs" / "paper.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "mujoco.timestep_s" in err
    for key, value in (("friction", "-1.0"), ("friction", "0.0"), ("mass_kg", "0.0")):
        bad.write_text(f"[mujoco.ball]\n{key} = {value}\n")
        assert main([*args, "--scenario", str(ROOT / "configs" / "paper.toml")]) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and f"mujoco.ball.{key}" in err
    scenario = ["--scenario", str(ROOT / "configs" / "paper.toml"), "--out", str(tmp_path)]
    # a MuJoCo-only option on the analytic backend, and the reverse
    assert main(["simulate", "--engine", str(bad), *scenario]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--engine" in err
    assert main(["simulate", "--backend", "mujoco", "--record-every", "2", *scenario]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--record-every" in err
    # an analytic-only model of the follower on MuJoCo (scenario key follower.servo)
    assert main(["simulate", "--backend", "mujoco", "--set", 'follower.servo="implicit"',
                 *scenario]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "follower.servo" in err
    assert main(["simulate", "--backend", "bullet", *scenario]) == 2  # argparse's choices
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--backend" in err and "bullet" in err


def test_a_missing_extra_names_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "mujoco", None)  # what an absent package looks like
    with pytest.raises(InputError, match=r"pip install -e '\.\[mujoco\]'"):
        mujoco()


def test_crosscheck_writes_its_report(tmp_path: Path) -> None:
    out = tmp_path / "cc"
    args = ["crosscheck", "--duration", "0.2", "--poses", "2", "--processes", "1"]
    args += ["--scenario", str(ROOT / "configs" / "paper.toml"), "--out", str(out)]
    assert main([*args, "--engine", str(ROOT / "configs" / "engine" / "mujoco.toml")]) == 0
    html = (out / "report.html").read_text()
    assert html.count("<img") == 4  # dynamics, ball force, overlay, ball slip
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ball"]["contact_law_relative_error_max"] < 1e-3
    assert len(summary["conclusion"]) == 5
    assert (out / "report.md").read_text().count("## ") == 5  # four sections, provenance


def test_the_shipped_engine_file_holds_the_models_defaults(engine: MujocoTable) -> None:
    """configs/engine/mujoco.toml and the model's defaults are the same settings (one source
    read two ways: a missing key means "as shipped")."""
    from bimanual.backends.mujoco.settings import engine_from_mapping

    assert engine == engine_from_mapping({})


def test_the_mujoco_backend_runs_a_model_based_structure(
    brief: Scenario, engine: MujocoTable
) -> None:
    """The engine runs the analytic tick's controller code, so every torque structure: here
    inverse dynamics (computed torque) holds the ball, its feed-forward recorded apart."""
    run = simulate_engine(brief.with_controller("computed-torque"), engine)
    assert run.outcome == "completed"
    cols = signal_slices()
    assert np.max(np.abs(run.data[:, cols["distance_error"]])) < 1e-2  # [m]: 5.4 mm measured
    tau_cmd, tau_fb = run.data[1:, cols["tau_cmd"]], run.data[1:, cols["tau_fb"]]
    feedforward = np.linalg.norm(tau_cmd - tau_fb, axis=1)  # M qdd_d + C + G + J^T F [N m]
    assert np.min(feedforward) > 0.5  # 1.0 N m at the least, measured


def test_a_run_in_chunks_is_the_run_in_one_call_and_a_stop_keeps_its_ticks(
    brief: Scenario, engine: MujocoTable, monkeypatch: pytest.MonkeyPatch
) -> None:
    from bimanual.sim import run as run_module

    whole = simulate_engine(brief, engine)
    monkeypatch.setattr(run_module, "CHUNK_S", 0.07)  # chunks of 70 ticks, the last short
    chunked = simulate_engine(brief, engine)
    assert np.array_equal(whole.data, chunked.data) and np.array_equal(whole.extra, chunked.extra)
    polls = iter(range(100))
    stopped = simulate_engine(brief, engine, stop=lambda: next(polls) == 2)  # after 2 chunks
    assert stopped.outcome == "interrupted" and stopped.data.shape[0] == 141
    assert stopped.events[0] == {"t": pytest.approx(0.14), "event": "interrupted",
                                 "planned_ticks": 300}  # fmt: skip
    # the stopped run's last row is read by no tick's sensors: it repeats the row before's
    # sensed columns (closed_loop.SENSED), where the whole run has the next tick's reading
    expected = repeat_last_sensed(whole.data[:141].copy())
    assert np.array_equal(stopped.data, expected)
    assert stopped.summary()["ticks"] == 140


def test_sigint_ends_a_mujoco_simulate_interrupted_with_its_data(tmp_path: Path) -> None:
    import signal
    import subprocess
    import time

    out = tmp_path / "run"
    argv = [sys.executable, "-m", "bimanual.cli", "simulate", "--backend", "mujoco", "--out",
            str(out), "--set", "time.duration_s=600",
            "--set", "operator.duration_s=600"]  # fmt: skip
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + 120
    while not out.is_dir():  # --out is created once the signal handlers are set
        assert proc.poll() is None and time.monotonic() < end, proc.communicate()
        time.sleep(0.05)
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGINT, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "interrupted" and 0 <= summary["duration_s"] < 600
    assert pq.read_table(out / "timeseries.parquet").num_rows == summary["ticks"] + 1
