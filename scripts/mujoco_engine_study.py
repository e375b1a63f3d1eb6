"""The MuJoCo engine's step and settings against the shipped ones, on closed-loop runs.

Run ``.venv/bin/python scripts/mujoco_engine_study.py`` (the ``[mujoco]`` extra; ~2 min on
one core). Writes ``docs/results/mujoco_engine_study.json`` and prints a table.

Each case runs the paper scenario (``configs/paper.toml``, 20 s) with fuzzy and fixed gains
(``fuzzy-pd-ff``, ``pd-ff``) on the paper's operator and ``human-1``, ``human-2``, plus the
fixed gains with an unmodelled 0.3 kg at the follower's hand (held to the end here), and
compares every run with the shipped settings' run on the same operator:

- the largest difference of the distance error d over the run, ``max |d - d_shipped|`` [m];
- the steady mean |d|'s relative change, and whether the outcome (and its time) is the same;
- whether the recording is the same to the bit.

Cases: the shipped file (``configs/engine/mujoco.toml``); the step halved with the same
friction damping (the step's own effect); the step halved with the friction damping doubled
(the settings before the step was doubled: 0.25 ms, 4000 /s); the step quartered (the
convergence of the halved step); the passive-force stage left on (it computes zeros).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import bimanual.backends.mujoco.compiled_loop as compiled_loop
from bimanual.backends.mujoco import load_engine_config
from bimanual.backends.mujoco.closed_loop import simulate_engine
from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.experiments.comparison import PAPER_OPERATOR, operator_source
from bimanual.scenario.loading import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "mujoco_engine_study.json"
DURATION_S = 20.0
OPERATORS = (PAPER_OPERATOR, "human-1", "human-2")
CONTROLLERS = ("fuzzy-pd-ff", "pd-ff")
PAYLOAD_KG = 0.3  # the payload of docs/controllers.md's MuJoCo runs, where pd-ff loses the ball
BUILD = compiled_loop.build_world


def _engine(base: MujocoTable, timestep_s: float, damping_per_s: float) -> MujocoTable:
    ball = base.ball.model_copy(update={"friction_damping_per_s": damping_per_s})
    return base.model_copy(update={"timestep_s": timestep_s, "ball": ball})


def _passive_on(scenario: Scenario, config: MujocoTable, **kw: Any) -> Any:
    """The world with the passive-force stage enabled again."""
    import mujoco

    world = BUILD(scenario, config, **kw)
    bits = int(mujoco.mjtDisableBit.mjDSBL_SPRING) | int(mujoco.mjtDisableBit.mjDSBL_DAMPER)
    world.model.opt.disableflags &= ~bits
    return world


def _cases(shipped: MujocoTable) -> dict[str, tuple[MujocoTable, Callable[..., Any]]]:
    dt, b = shipped.timestep_s, shipped.ball.friction_damping_per_s
    return {
        "shipped": (shipped, BUILD),
        "step / 2": (_engine(shipped, dt / 2, b), BUILD),
        "step / 2, friction damping x 2": (_engine(shipped, dt / 2, 2 * b), BUILD),
        "step / 4": (_engine(shipped, dt / 4, b), BUILD),
        "passive stage on": (shipped, _passive_on),
    }


def _runs(base: Scenario) -> dict[str, tuple[Scenario, str]]:
    runs = {f"{c}, {o}": (base.with_controller(c), o) for c in CONTROLLERS for o in OPERATORS}
    heavy = base.with_overrides({"follower.plant.payload_kg": PAYLOAD_KG}).with_controller("pd-ff")
    runs[f"pd-ff, {PAYLOAD_KG} kg payload, {PAPER_OPERATOR}"] = (heavy, PAPER_OPERATOR)
    return runs


def main() -> int:
    """Run every case on every run; print and write the comparison."""
    base = load_scenario(ROOT / "configs" / "paper.toml").with_overrides(
        {"time.duration_s": DURATION_S, "operator.duration_s": DURATION_S}
    )
    shipped = load_engine_config(ROOT / "configs" / "engine" / "mujoco.toml")
    out: dict[str, Any] = {"duration_s": DURATION_S, "cases": {}}
    reference: dict[str, Any] = {}
    for case, (engine, build) in _cases(shipped).items():
        compiled_loop.build_world = build
        rows = {}
        for label, (scenario, operator) in _runs(base).items():
            c0 = time.process_time()
            r = simulate_engine(scenario, engine, operator_source(scenario, operator))
            cpu = time.process_time() - c0
            d = r["distance_error"].ravel()
            mean = r.flat_metrics().get("steady.mean_abs_distance_error_m")
            ref = reference.setdefault(label, (d, mean, r.outcome, r.events[0]["t"]))
            n = min(len(d), len(ref[0]))
            rows[label] = {
                "outcome": r.outcome,
                "t_end_s": r.events[0]["t"],
                "cause": r.events[0].get("cause"),
                "steady_mean_abs_distance_error_m": mean,
                "relative_change": (mean / ref[1] - 1.0) if mean and ref[1] else None,
                "max_abs_d_difference_m": float(np.max(np.abs(d[:n] - ref[0][:n]))),
                "same_outcome": r.outcome == ref[2] and r.events[0]["t"] == ref[3],
                "bit_equal": bool(len(d) == len(ref[0]) and np.array_equal(d, ref[0])),
                "cpu_s": cpu,
            }
        compiled_loop.build_world = BUILD
        changes = [abs(v["relative_change"]) for v in rows.values() if v["relative_change"]]
        out["cases"][case] = {
            "timestep_s": engine.timestep_s,
            "friction_damping_per_s": engine.ball.friction_damping_per_s,
            "max_abs_d_difference_m": max(v["max_abs_d_difference_m"] for v in rows.values()),
            "max_relative_change_steady_mean_abs_d": max(changes, default=0.0),
            "same_outcomes": all(v["same_outcome"] for v in rows.values()),
            "bit_equal": all(v["bit_equal"] for v in rows.values()),
            "runs": rows,
        }
        c = out["cases"][case]
        print(
            f"{case:32s} max|dd| {c['max_abs_d_difference_m']:.2e} m  mean|d| "
            f"{100 * c['max_relative_change_steady_mean_abs_d']:.3f}%  outcomes same "
            f"{c['same_outcomes']}  bit-equal {c['bit_equal']}",
            flush=True,
        )
    OUT.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
