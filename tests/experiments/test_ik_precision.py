"""``bimanual ik-check`` end to end, and the experiment against hand-worked expectations."""

import json
from pathlib import Path

import numpy as np
import pytest

from bimanual.cli import main
from bimanual.experiments.ik_precision import IkPrecisionConfig, draw_trials, run_trial


@pytest.mark.parametrize("mode", ["paper", "clik"])
def test_ik_check_end_to_end(tmp_path: Path, mode: str, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / mode
    argv = ["ik-check", "--trials", "2", "--mode", mode, "--seed", "5", "--duration", "2"]
    assert main([*argv, "--out", str(out)]) == 0
    assert f"ik-check {mode}: 2 trials" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    trials = summary["trials"]
    assert len(trials) == 2 and summary["mode"] == mode
    assert summary["max_error_m"] == max(t["max_error_m"] for t in trials)
    assert summary["mean_error_m"] == pytest.approx(np.mean([t["mean_error_m"] for t in trials]))
    assert summary["all_joints_within_limits"] and summary["n_clipped"] == 0
    assert (out / "ik_precision.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    if mode == "clik":
        assert summary["max_error_m"] <= 1e-6
    else:  # the open loop keeps the velocity estimate's lag: far above CLIK's error
        assert summary["max_error_m"] > 1e-5
    # same seed, same result
    assert main([*argv, "--out", str(tmp_path / "again")]) == 0
    again = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert again["trials"] == trials


def test_ik_check_refuses_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ik-check", "--trials", "0"]) == 2
    assert "argument --trials: must be an integer >= 1" in capsys.readouterr().err


def test_trials_are_seeded_and_inside_the_workspace() -> None:
    cfg = IkPrecisionConfig(trials=20, seed=1)
    draws = draw_trials(cfg)
    assert draws == draw_trials(IkPrecisionConfig(trials=20, seed=1))
    assert draws != draw_trials(IkPrecisionConfig(trials=20, seed=2))
    for amplitude, period, _ in draws:
        assert 0.01 <= amplitude <= 0.04 < 0.05 and 2.0 <= period <= 6.0


def test_open_loop_with_the_raw_difference_is_exact() -> None:
    # sum_k (x_k - x_{k-1}) telescopes and J_v J_v^+ = I: only RK4's O(dt^5) remains
    cfg = IkPrecisionConfig(mode="paper", duration_s=2.0, velocity_cutoff_hz=0.0)
    tr = run_trial(cfg, 0.04, 2.0, noise_seed=3)
    assert np.max(tr.error) < 1e-12


def test_open_loop_error_is_the_low_pass_lag() -> None:
    # the hand integrates the low-passed velocity, so it is the low-passed command and the
    # error is the high-passed command: A w tau / sqrt(1 + (w tau)^2) for a sinusoid
    cutoff, amplitude, period = 20.0, 0.03, 3.0
    cfg = IkPrecisionConfig(
        mode="paper", duration_s=6.0, velocity_cutoff_hz=cutoff, noise_std_m=0.0, quantum_m=0.0
    )
    tr = run_trial(cfg, amplitude, period, noise_seed=0)
    w, tau = 2 * np.pi / period, 1 / (2 * np.pi * cutoff)
    expected = amplitude * w * tau / np.sqrt(1 + (w * tau) ** 2)
    steady = tr.t > 1.0
    assert np.max(tr.error[steady]) == pytest.approx(expected, rel=0.05)


def test_the_lag_formulas() -> None:
    from bimanual.experiments.ik_precision import (
        lowpass_group_delay_s,
        lowpass_time_constant_s,
        measured_lag_s,
    )

    dt, cutoff = 1e-3, 20.0
    tau = lowpass_time_constant_s(cutoff)
    assert tau == pytest.approx(1 / (2 * np.pi * 20.0), rel=1e-15)
    assert lowpass_group_delay_s(cutoff, dt, 0.0) == pytest.approx(tau, rel=1e-12)
    w = 2 * np.pi * 2.0  # 2 Hz: near the continuous filter's tau / (1 + (w tau)^2) (0.2 % off)
    assert lowpass_group_delay_s(cutoff, dt, w) == pytest.approx(tau / (1 + (w * tau) ** 2), 5e-3)
    assert lowpass_time_constant_s(0.0) == lowpass_group_delay_s(0.0, dt, w) == 0.0
    # a sinusoid delayed by 7.3 ticks: the cross-correlation finds the lag to a fraction of one
    t = np.arange(5000) * dt
    ref, late = np.sin(w * t), np.sin(w * (t - 7.3 * dt))
    assert measured_lag_s(ref, late, dt, 0.03) == pytest.approx(7.3 * dt, abs=0.02 * dt)
    assert measured_lag_s(ref, ref, dt, 0.03) == pytest.approx(0.0, abs=1e-9)


def test_fig5_decomposed_open_loop() -> None:
    """Paper form, device noise and counts on: the hand is the filtered command to rounding,
    and the error against the raw command is the filter's lag times the peak speed, within
    one encoder count (a sample's quantisation error, up to half a count, adds to it)."""
    from bimanual.experiments.ik_precision import run

    cfg = IkPrecisionConfig(trials=4, mode="paper", seed=3, duration_s=4.0)
    summary, _ = run(cfg)
    d = summary["decomposition"]
    assert d["max_error_vs_filtered_m"] < 1e-6  # RK4's integration error (about 1e-14 here)
    tau = 1 / (2 * np.pi * cfg.velocity_cutoff_hz)
    assert d["lag_time_constant_s"] == pytest.approx(tau)
    for trial in summary["trials"]:
        assert trial["max_error_vs_filtered_m"] < 1e-6
        assert abs(trial["max_error_m"] - trial["lag_predicted_max_error_m"]) <= cfg.quantum_m
        assert trial["lag_filter_measured_s"] == pytest.approx(tau, rel=0.02)
        assert trial["lag_hand_measured_s"] == pytest.approx(trial["lag_filter_measured_s"])
    assert d["max_abs_error_minus_prediction_m"] <= cfg.quantum_m
    assert summary["max_error_m"] == pytest.approx(d["predicted_max_error_m"], rel=0.1)


def test_fig5_decomposed_without_noise_matches_the_prediction_closely() -> None:
    """No noise, no counts: the raw-command error is A w tau_g within 1 %."""
    cfg = IkPrecisionConfig(mode="paper", duration_s=4.0, noise_std_m=0.0, quantum_m=0.0)
    tr = run_trial(cfg, 0.04, 2.0, noise_seed=0)
    assert np.max(tr.error) == pytest.approx(tr.lag.predicted_max_error_m, rel=0.01)
    assert np.max(tr.error_filtered) < 1e-9


def test_fig5_decomposed_clik_follows_the_raw_command() -> None:
    """CLIK feeds the raw command back: no lag in the hand, the filter's lag in the other error."""
    cfg = IkPrecisionConfig(mode="clik", duration_s=4.0, noise_std_m=0.0, quantum_m=0.0)
    tr = run_trial(cfg, 0.04, 2.0, noise_seed=0)
    assert abs(tr.lag.hand_measured_s) < 1e-5 and np.max(tr.error) < 1e-6
    assert np.max(tr.error_filtered) == pytest.approx(tr.lag.predicted_max_error_m, rel=0.01)
