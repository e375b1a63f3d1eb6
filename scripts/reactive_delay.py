r"""Reactive operators over a delayed channel: force feedback off, plain, passivity-controlled.

For every operator (``reactive-human-N``), channel delay and feedback mode, one run of the
scenario; a table (Markdown) of the outcome, the passivity observer's least energy, the
human's effort and the transparency (the force the human feels against the force at the
follower's hand), and the smallest delay at which plain feedback goes unstable.

    python scripts/reactive_delay.py --out /tmp/reactive_delay [--seconds 5] [--humans 3]

Unstable, for a run: the ball lost or damaged, the hand at the workspace's stop, or the
port's energy beyond the squeeze's potential, :math:`-\sum_j (F_j - F_0) \cdot \Delta x_j`,
below ``--energy-floor-j``. The observer's own least energy is reported but not used: the
ball's steady squeeze rendered at the handle (:math:`F_0`, 3 N) is a potential field (0.1 J
over 3 cm) whose energy the hand's reaches exchange with the port whatever the delay.

The force at the follower's hand is the recording's ``force``; the human feels the trace's
``force_handle``; the transparency error is the RMS of their difference once the follower's
force is put in the device frame (``-g R^T f``, before the limit).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from bimanual.operator.reactive import ReactiveHuman, trace_slices
from bimanual.scenario import load_scenario
from bimanual.sim.reactive import human_effort
from bimanual.sim.run import ScenarioRuns

ROOT = Path(__file__).resolve().parent.parent
T = trace_slices()
MODES = {
    "off": {"device.force_feedback_gain": 0.0, "device.passivity.enabled": False},
    "plain": {"device.passivity.enabled": False},
    "passivity": {"device.passivity.enabled": True},
}


def one_run(base: Any, seed: int, delay_s: float, mode: str, floor: float) -> dict[str, Any]:
    """One run's row of the table."""
    scenario = base.with_overrides({"channel.delay_s": delay_s, **MODES[mode]})
    source = ReactiveHuman(seed=seed, duration=scenario.config.time.duration_s)
    results, trace = ScenarioRuns(scenario).simulate_traced(source)
    assert trace is not None
    effort = human_effort(trace, scenario.dt)
    felt = trace[:, T["force_handle"]][: len(results.data)]
    rotation = np.asarray(scenario.device.rotation)
    gain = scenario.config.device.force_feedback_gain
    at_hand = -gain * results["force"] @ rotation  # -g R^T f per row
    transparency = float(np.sqrt(np.mean(np.sum((felt - at_hand) ** 2, axis=1))))
    at_stop = bool(np.any(np.abs(trace[:, T["handle"]]) >= scenario.device.workspace_half_m))
    # the energy beyond the squeeze's potential: -sum (F_j - F_0) . dx_j
    f0 = trace[0, T["force_sent"]]
    dx = np.diff(trace[:, T["handle"]], axis=0)
    dynamic = np.concatenate([[0.0], np.cumsum(-((felt[:-1] - f0) * dx[: len(felt) - 1]).sum(1))])
    unstable = results.outcome != "completed" or at_stop or float(np.min(dynamic)) < floor
    return {
        "seed": seed,
        "delay_ms": round(delay_s * 1e3),
        "mode": mode,
        "outcome": results.outcome,
        "unstable": unstable,
        "at_stop": at_stop,
        "transparency_rms_n": transparency,
        "dynamic_energy_min_j": float(np.min(dynamic)),
        **effort,
        "energy": trace[:, T["energy"]][:, 0][:: max(1, len(trace) // 400)].tolist(),
        "force": np.linalg.norm(felt, axis=1)[:: max(1, len(trace) // 400)].tolist(),
    }


def table(rows: list[dict[str, Any]]) -> str:
    """The Markdown table of the runs, one line per run."""
    head = (
        "| human | delay ms | feedback | outcome | unstable | E_min J | E_dyn min J | "
        "force rms N | force max N | work+ J | dev rms mm | transparency rms N |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = [
        f"| {r['seed']} | {r['delay_ms']} | {r['mode']} | {r['outcome']} | {r['unstable']} | "
        f"{r['port_energy_min_j']:.3g} | {r['dynamic_energy_min_j']:.3g} | "
        f"{r['handle_force_rms_n']:.3g} | "
        f"{r['handle_force_max_n']:.3g} | "
        f"{r['handle_work_positive_j']:.3g} | {1e3 * r['plan_deviation_rms_m']:.3g} | "
        f"{r['transparency_rms_n']:.3g} |"
        for r in rows
    ]
    return head + "\n".join(lines) + "\n"


def smallest_unstable(rows: list[dict[str, Any]], mode: str) -> int | None:
    """The smallest delay [ms] at which any operator's run of ``mode`` is unstable."""
    delays = sorted({r["delay_ms"] for r in rows if r["mode"] == mode and r["unstable"]})
    return delays[0] if delays else None


def figure(rows: list[dict[str, Any]], path: Path, delay_ms: int, seconds: float) -> None:
    """Energy and felt force against time, at ``delay_ms``, plain against passivity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_e, ax_f) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for r in rows:
        if r["delay_ms"] != delay_ms or r["mode"] == "off":
            continue
        t = np.linspace(0.0, seconds, len(r["energy"]))
        style = "-" if r["mode"] == "plain" else "--"
        ax_e.plot(t, r["energy"], style, label=f"human {r['seed']}, {r['mode']}")
        ax_f.plot(t, r["force"], style)
    ax_e.set_ylabel("observer energy [J]")
    ax_f.set_ylabel("force on the hand [N]")
    ax_f.set_xlabel("t [s]")
    ax_e.legend(fontsize=7)
    ax_e.set_title(f"channel delay {delay_ms} ms each way")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--scenario", type=Path, default=ROOT / "configs" / "paper.toml")
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--humans", type=int, default=3)
    parser.add_argument("--delays-ms", default="0,5,10,20,30,50,75,100")
    parser.add_argument("--controller", default="fuzzy-pd-ff")
    parser.add_argument("--energy-floor-j", type=float, default=-0.05)
    parser.add_argument("--gain", type=float, default=None, help="device.force_feedback_gain")
    args = parser.parse_args()
    overrides: dict[str, Any] = {
        "time.duration_s": args.seconds,
        "controller.name": args.controller,
    }
    if args.gain is not None:
        overrides["device.force_feedback_gain"] = args.gain
    base = load_scenario(args.scenario).with_overrides(overrides)
    delays = [float(d) * 1e-3 for d in args.delays_ms.split(",")]
    rows = [
        one_run(base, seed, delay, mode, args.energy_floor_j)
        for seed in range(1, args.humans + 1)
        for delay in delays
        for mode in MODES
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runs.json").write_text(json.dumps(rows) + "\n")
    plain, passive = smallest_unstable(rows, "plain"), smallest_unstable(rows, "passivity")
    report = (
        f"# Reactive operators over a delayed channel ({args.controller}, {args.seconds:g} s)\n\n"
        f"Smallest delay at which plain force feedback is unstable: {plain} ms; with the "
        f"passivity controller: {passive} ms (unstable: ball lost or damaged, the hand at "
        f"the workspace's stop, or the energy beyond the squeeze's potential below "
        f"{args.energy_floor_j} J; force feedback gain "
        f"{base.config.device.force_feedback_gain:g}).\n\n" + table(rows)
    )
    (args.out / "report.md").write_text(report)
    if plain is not None:
        figure(rows, args.out / "energy_force.png", plain, args.seconds)
    print(report)


if __name__ == "__main__":
    main()
