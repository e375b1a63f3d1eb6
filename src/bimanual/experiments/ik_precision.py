"""The paper's IK precision experiment (Sec. II-B, Fig. 5), and the same with CLIK.

Each trial commands a back-and-forth Y motion (amplitude and period drawn from seeded ranges
that keep the hand inside the Falcon's workspace), sampled as the device would (1 kHz, noise,
quantisation, :class:`~bimanual.operator.DeviceSampler`), mapped to the root frame with the
translation that satisfies :math:`X_d(0) = fkine(q(0))` (Eq. 8), and differentiated causally
into :math:`\\dot X_d` (:func:`~bimanual.operator.estimate_velocity`). The IK (the paper's
open-loop Eq. 9 or CLIK) runs at the device rate; the error of tick ``k`` is
:math:`\\lVert x_k - fk(q_k) \\rVert` between the command and the achieved hand position.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bimanual.errors import InputError
from bimanual.ik import ClikParams, hand_positions, track_clik, track_paper
from bimanual.operator import (
    FALCON_QUANTUM_M,
    FALCON_RATE_HZ,
    BackAndForth,
    DeviceMap,
    DeviceSampler,
    estimate_velocity,
)
from bimanual.robot import NAMED_POSES, icub_arm

MODES = ("paper", "clik")


@dataclass(frozen=True)
class IkPrecisionConfig:
    """What one ``ik-check`` run does; every value with its unit.

    Attributes
    ----------
    trials : int
        Number of trials (the paper: 50).
    mode : {"paper", "clik"}
        IK form.
    seed : int
        Seed of the trial draws and of the device noise.
    duration_s : float
        Length of one trial [s].
    amplitude_range_m : (float, float)
        Range of the Y amplitude [m], device frame; inside the Falcon's +-0.05 m with margin
        for noise.
    period_range_s : (float, float)
        Range of the back-and-forth period [s]: a relaxed to brisk human hand motion.
    rate_hz : float
        Device and control rate [Hz]; both 1 kHz on the real system (SPEC section 6).
    noise_std_m, quantum_m : float
        Device noise and encoder count [m] (see :class:`DeviceSampler`).
    velocity_cutoff_hz : float
        Cut-off of the first-order low-pass on the backward-difference velocity [Hz]; 0 uses
        the raw difference. 20 Hz passes the voluntary motion (< 2 Hz) and tremor (<= 12 Hz)
        while attenuating the count-sized jumps a raw difference turns into 63 mm/s spikes.
    scale : float
        Device-to-root scale [-] (the device map's; the paper's "proper scaling").
    pose : str
        Named start pose of the left arm (``bimanual.robot.NAMED_POSES``).
    version : str
        iCub hardware version of the left arm.
    clik : dict
        :class:`ClikParams` table (missing keys take their defaults).
    """

    trials: int = 50
    mode: str = "paper"
    seed: int = 0
    duration_s: float = 10.0
    amplitude_range_m: tuple[float, float] = (0.01, 0.04)
    period_range_s: tuple[float, float] = (2.0, 6.0)
    rate_hz: float = FALCON_RATE_HZ
    noise_std_m: float = 5e-6
    quantum_m: float = FALCON_QUANTUM_M
    velocity_cutoff_hz: float = 20.0
    scale: float = 1.0
    pose: str = "facing"
    version: str = "1"
    clik: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise InputError(f"ik-check: mode must be one of {', '.join(MODES)}, got {self.mode!r}")
        if self.trials < 1:
            raise InputError(f"ik-check: trials must be >= 1, got {self.trials}")
        if self.pose not in NAMED_POSES:
            raise InputError(
                f"ik-check: unknown pose {self.pose!r}; known: {', '.join(NAMED_POSES)}"
            )
        lo, hi = self.amplitude_range_m
        if not 0.0 <= lo <= hi:
            raise InputError(f"ik-check: need 0 <= amplitude range, got {self.amplitude_range_m}")
        lo, hi = self.period_range_s
        if not 0.0 < lo <= hi:
            raise InputError(f"ik-check: need 0 < period range, got {self.period_range_s}")
        if self.duration_s <= 0.0 or self.rate_hz <= 0.0:
            raise InputError("ik-check: duration_s and rate_hz must be > 0")


@dataclass
class Trial:
    """One trial's command, result and errors (arrays per tick)."""

    amplitude_m: float
    period_s: float
    t: np.ndarray
    commanded: np.ndarray
    achieved: np.ndarray
    q: np.ndarray
    error: np.ndarray
    n_clipped: int

    def summary(self, q_min: np.ndarray, q_max: np.ndarray, rate_hz: float) -> dict[str, Any]:
        """Per-trial numbers for ``summary.json``."""
        qd = np.abs(np.diff(self.q, axis=0)) * rate_hz
        finite = bool(np.all(np.isfinite(self.q)))
        return {
            "amplitude_m": self.amplitude_m,
            "period_s": self.period_s,
            "max_error_m": float(np.max(self.error)),
            "mean_error_m": float(np.mean(self.error)),
            "n_clipped": self.n_clipped,
            "finite": finite,
            "joints_within_limits": finite and bool(np.all((self.q >= q_min) & (self.q <= q_max))),
            "max_joint_speed_rad_s": float(np.max(qd)) if finite else float("nan"),
        }


def run_trial(config: IkPrecisionConfig, amplitude: float, period: float, noise_seed: int) -> Trial:
    """Run one trial of the experiment (module docstring)."""
    arm = icub_arm("left", config.version)
    q0 = np.array(NAMED_POSES[config.pose])
    x0 = arm.fk(q0)[:3, 3]
    source = BackAndForth(amplitude=amplitude, period=period, duration=config.duration_s)
    sampler = DeviceSampler(config.rate_hz, config.noise_std_m, config.quantum_m, noise_seed)
    t, p_dev = sampler.sample(source)
    device_map = DeviceMap(scale=config.scale, translation=x0 - config.scale * p_dev[0])
    x, n_clipped = device_map.to_root(p_dev)
    xdot = estimate_velocity(x, config.rate_hz, config.velocity_cutoff_hz)
    dt = 1.0 / config.rate_hz
    if config.mode == "paper":
        q = track_paper(arm.model, q0, xdot, dt)
    else:
        q = track_clik(arm.model, q0, x, xdot, dt, ClikParams.from_mapping(config.clik))
    achieved = hand_positions(arm.model, q)
    error = np.linalg.norm(achieved - x, axis=1)
    return Trial(amplitude, period, t, x, achieved, q, error, n_clipped)


def draw_trials(config: IkPrecisionConfig) -> list[tuple[float, float, int]]:
    """Seeded (amplitude [m], period [s], noise seed) of every trial."""
    rng = np.random.default_rng(config.seed)
    amplitudes = rng.uniform(*config.amplitude_range_m, size=config.trials)
    periods = rng.uniform(*config.period_range_s, size=config.trials)
    seeds = rng.integers(0, 2**31 - 1, size=config.trials)
    return [
        (float(a), float(p), int(s)) for a, p, s in zip(amplitudes, periods, seeds, strict=True)
    ]


def run(config: IkPrecisionConfig) -> tuple[dict[str, Any], list[Trial]]:
    """Run every trial; return the summary (as written to ``summary.json``) and the trials."""
    arm = icub_arm("left", config.version)
    trials = [run_trial(config, a, p, s) for a, p, s in draw_trials(config)]
    per_trial = [tr.summary(arm.q_min, arm.q_max, config.rate_hz) for tr in trials]
    summary = {
        "experiment": "ik-precision (paper Fig. 5)",
        "mode": config.mode,
        "max_error_m": max(s["max_error_m"] for s in per_trial),
        "mean_error_m": float(np.mean([s["mean_error_m"] for s in per_trial])),
        "all_joints_within_limits": all(s["joints_within_limits"] for s in per_trial),
        "n_clipped": sum(s["n_clipped"] for s in per_trial),
        "paper_reported": {"max_error": 1.02e-3, "mean_error_at_most": 1.1e-3, "runs": 50},
        "config": asdict(config),
        "trials": per_trial,
    }
    return summary, trials


def write_results(summary: dict[str, Any], trials: list[Trial], out_dir: Path) -> list[Path]:
    """Write ``summary.json`` and the Fig. 5-like ``ik_precision.png`` into ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    summary_path = out_dir / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    figure_path = out_dir / "ik_precision.png"
    plot_trials(summary, trials, figure_path)
    return [summary_path, figure_path]


def plot_trials(summary: dict[str, Any], trials: list[Trial], path: Path) -> None:
    """Fig. 5 of the paper for the worst trial (commanded vs achieved Y, error), plus all trials."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    worst = int(np.argmax([np.max(tr.error) for tr in trials]))
    tr = trials[worst]
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), constrained_layout=True)
    axes[0].plot(tr.t, tr.commanded[:, 1], label="commanded (device samples)", lw=1.5)
    axes[0].plot(tr.t, tr.achieved[:, 1], "--", label="achieved (IK then FK)", lw=1.0)
    axes[0].set(ylabel="hand Y [m]", title=f"{summary['mode']} IK, worst trial {worst}")
    axes[0].legend(loc="upper right")
    axes[1].plot(tr.t, tr.error, lw=0.8)
    axes[1].set(xlabel="t [s]", ylabel="|x_d - fk(q)| [m]")
    index = np.arange(len(trials))
    axes[2].semilogy(index, [np.max(t.error) for t in trials], "o", label="max")
    axes[2].semilogy(index, [np.mean(t.error) for t in trials], ".", label="mean")
    axes[2].set(xlabel="trial", ylabel="error [m]")
    axes[2].legend(loc="upper right")
    fig.savefig(path, dpi=120)
    plt.close(fig)
