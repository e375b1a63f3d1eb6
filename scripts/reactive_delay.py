r"""Reactive operators over a delayed channel: force feedback off, plain, passivity-controlled.

For every controller, operator (``reactive-human-N``), channel delay and feedback mode, one
run of the scenario; a report (Markdown) with the smallest delay at which plain feedback goes
unstable, per controller, whether the passivity-controlled loop stays stable there and what
it costs in transparency, and every run's row; figures of the port's energy and the felt
force against time at that delay.

    python scripts/reactive_delay.py --out /tmp/reactive_delay [--seconds 10] [--humans 3]
        [--controllers fuzzy-pd-ff,sliding-mode] [--delays-ms 0,20,50,100]
        [--set device.force_feedback_rendered="force-error" --set device.force_feedback_gain=10]

Unstable, for a run: the port's energy beyond the squeeze's potential,
:math:`-\sum_j (F_j - F_0) \cdot \Delta x_j`, below ``--energy-floor-j`` (the loop generated
that much energy), or the ball lost or damaged where the same operator's run without force
feedback kept it (lost for the feedback's sake). The observer's own least energy is reported
but not used: the ball's steady squeeze rendered at the handle (:math:`F_0`, 3 N) is a
potential field (0.1 J over 3 cm) whose energy the hand's reaches exchange with the port
whatever the delay. A hand held at the workspace's stop is reported (``at_stop``).

The force at the follower's hand is the recording's ``force``; the human feels the trace's
``force_handle``; the transparency error is the RMS of their difference once the follower's
force is rendered as the device renders it (``-g R^T (f - f_ref)``, before the limit).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from bimanual.operator.reactive import ReactiveHuman, trace_slices
from bimanual.scenario import load_scenario
from bimanual.sim.reactive import arm_of, human_effort
from bimanual.sim.run import ScenarioRuns

ROOT = Path(__file__).resolve().parent.parent
T = trace_slices()
MODES = {
    "off": {"device.force_feedback_gain": 0.0, "device.passivity.enabled": False},
    "plain": {"device.passivity.enabled": False},
    "passivity": {"device.passivity.enabled": True},
}
SAMPLES = 1000  # rows of each run's energy and force kept for the figures


def one_run(base: Any, seed: int, delay_s: float, mode: str, floor: float) -> dict[str, Any]:
    """One run's row of the table (``unstable`` before the off-mode check of :func:`mark`)."""
    scenario = base.with_overrides({"channel.delay_s": delay_s, **MODES[mode]})
    source = ReactiveHuman(seed=seed, duration=scenario.config.time.duration_s)
    results, trace = ScenarioRuns(scenario).simulate_traced(source)
    assert trace is not None
    effort = human_effort(trace, scenario.dt)
    felt = trace[:, T["force_handle"]][: len(results.data)]
    rotation = np.asarray(scenario.device.rotation)
    gain = scenario.config.device.force_feedback_gain
    force = results["force"]
    if scenario.config.device.force_feedback_rendered == "force-error":
        force = force - force[0]
    at_hand = -gain * force @ rotation  # -g R^T (f - f_ref) per row
    transparency = float(np.sqrt(np.mean(np.sum((felt - at_hand) ** 2, axis=1))))
    # what the passivity controller takes from the force the channel delivered: alpha v
    damper = trace[:, T["pc_damping"]] * trace[:, T["handle_v"]]
    damper_rms = float(np.sqrt(np.mean(np.sum(damper**2, axis=1))))
    half = scenario.device.workspace_half_m
    at_stop = bool(np.any(np.abs(trace[:, T["handle"]]) >= np.asarray(half) - 1e-12))
    # the energy beyond the squeeze's potential: -sum (F_j - F_0) . dx_j
    f0 = trace[0, T["force_sent"]]
    dx = np.diff(trace[:, T["handle"]], axis=0)
    dynamic = np.concatenate([[0.0], np.cumsum(-((felt[:-1] - f0) * dx[: len(felt) - 1]).sum(1))])
    step = max(1, len(trace) // SAMPLES)
    arm = arm_of(scenario, seed)
    return {
        "controller": scenario.config.controller.name,
        "seed": seed,
        "arm": {"k_n_per_m": arm.stiffness, "b_n_s_per_m": arm.damping, "m_kg": arm.mass},
        "delay_ms": round(delay_s * 1e3),
        "mode": mode,
        "outcome": results.outcome,
        "generated": float(np.min(dynamic)) < floor,
        "at_stop": at_stop,
        "transparency_rms_n": transparency,
        "damper_rms_n": damper_rms,
        "dynamic_energy_min_j": float(np.min(dynamic)),
        **effort,
        "t": (np.arange(len(trace))[::step] * scenario.dt).tolist(),
        "energy": trace[:, T["energy"]][:, 0][::step].tolist(),
        "dynamic_energy": dynamic[::step].tolist(),
        "force": np.linalg.norm(felt, axis=1)[::step].tolist(),
        "force_follower": np.linalg.norm(at_hand, axis=1)[::step].tolist(),
    }


def mark(rows: list[dict[str, Any]]) -> None:
    """Each run's ``unstable``: energy generated, or the ball lost where the same
    controller, operator and delay without feedback kept it."""
    kept = {
        (r["controller"], r["seed"], r["delay_ms"])
        for r in rows
        if r["mode"] == "off" and r["outcome"] == "completed"
    }
    for r in rows:
        lost = r["outcome"] != "completed" and (r["controller"], r["seed"], r["delay_ms"]) in kept
        r["unstable"] = bool(r["generated"] or (r["mode"] != "off" and lost))


def table(rows: list[dict[str, Any]]) -> str:
    """The Markdown table of the runs, one line per run."""
    head = (
        "| controller | human | k, b, m | delay ms | feedback | outcome | unstable | E_min J "
        "| E_dyn min J | force rms N | force max N | work+ J | dev rms mm | transparency rms N "
        "| damper rms N |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = [
        f"| {r['controller']} | {r['seed']} | {r['arm']['k_n_per_m']:.0f}, "
        f"{r['arm']['b_n_s_per_m']:.1f}, {r['arm']['m_kg']:.2f} | {r['delay_ms']} | "
        f"{r['mode']} | {r['outcome']} | {r['unstable']} | "
        f"{r['port_energy_min_j']:.3g} | {r['dynamic_energy_min_j']:.3g} | "
        f"{r['handle_force_rms_n']:.3g} | {r['handle_force_max_n']:.3g} | "
        f"{r['handle_work_positive_j']:.3g} | {1e3 * r['plan_deviation_rms_m']:.3g} | "
        f"{r['transparency_rms_n']:.3g} | {r['damper_rms_n']:.3g} |"
        for r in rows
    ]
    return head + "\n".join(lines) + "\n"


def smallest_unstable(rows: list[dict[str, Any]], controller: str, mode: str) -> int | None:
    """The smallest delay [ms] at which any operator's run of ``mode`` is unstable."""
    delays = sorted(
        {
            r["delay_ms"]
            for r in rows
            if r["controller"] == controller and r["mode"] == mode and r["unstable"]
        }
    )
    return delays[0] if delays else None


def at_delay(rows: list[dict[str, Any]], controller: str, delay: int) -> str:
    """The runs at ``delay``: which humans went unstable plain, how the passivity-controlled
    runs of the same humans ended, and the transparency of both."""
    here = [r for r in rows if r["controller"] == controller and r["delay_ms"] == delay]
    unstable = sorted({r["seed"] for r in here if r["mode"] == "plain" and r["unstable"]})
    lines = []
    for seed in unstable:
        by = {r["mode"]: r for r in here if r["seed"] == seed}
        p, q = by["plain"], by["passivity"]
        lines.append(
            f"  - human {seed}: plain {p['outcome']}, E_dyn min {p['dynamic_energy_min_j']:.3g}"
            f" J, force max {p['handle_force_max_n']:.3g} N; passivity {q['outcome']}, "
            f"unstable {q['unstable']}, E_min {q['port_energy_min_j']:.3g} J, force max "
            f"{q['handle_force_max_n']:.3g} N; transparency rms {p['transparency_rms_n']:.3g} "
            f"N plain, {q['transparency_rms_n']:.3g} N passivity"
        )
    return "\n".join(lines)


def figure(rows: list[dict[str, Any]], path: Path, controller: str, delay_ms: int) -> None:
    """Energy and felt force against time at ``delay_ms``, plain against passivity, for the
    humans that went unstable plain there."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    here = [r for r in rows if r["controller"] == controller and r["delay_ms"] == delay_ms]
    seeds = sorted({r["seed"] for r in here if r["mode"] == "plain" and r["unstable"]})[:3]
    fig, (ax_e, ax_f) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for r in here:
        if r["seed"] not in seeds or r["mode"] == "off":
            continue
        style = "-" if r["mode"] == "plain" else "--"
        label = f"human {r['seed']}, {r['mode']}"
        ax_e.plot(r["t"], r["energy"], style, label=label, lw=1)
        ax_f.plot(r["t"], r["force"], style, label=label, lw=1)
    ax_e.axhline(0.0, color="k", lw=0.5)
    ax_e.set_ylabel("passivity observer's energy E [J]")
    ax_f.set_ylabel("force on the hand |F| [N]")
    ax_f.set_xlabel("t [s]")
    ax_e.legend(fontsize=7)
    ax_e.set_title(f"{controller}, channel delay {delay_ms} ms each way")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: The periods [s] of the environment's frequency response (:func:`environment_response`).
PERIODS = (4.0, 2.0, 1.0, 0.6, 0.4, 0.3, 0.2, 0.15, 0.1, 0.07, 0.05)


def environment_response(base: Any, controller: str, amplitude: float = 1e-3) -> np.ndarray:
    r"""The rendered force's response to the handle, per unit gain: :math:`K_e(j\omega) =
    \hat F_y / \hat x_y` [N/m] at each of :data:`PERIODS` (rows ``(omega, Re, Im)``).

    The scripted back-and-forth along Y (the hands' line), ``amplitude`` [m], drives the
    leader; :math:`F = -R^T (f - f_0)` is fitted by least squares with the target, each as
    :math:`a \sin \omega t + b \cos \omega t + c + d t`, over the run's last four periods
    (after 1 s). The delay-free loop the hand closes through the device is
    :math:`g K_e(j\omega) / Z(j\omega)`, :math:`Z = k - m \omega^2 + j b \omega` the arm's
    impedance; a pure delay changes its phase only, so the loop is stable at every delay
    when :math:`g |K_e| < |Z|` at every frequency (the small-gain theorem), and the
    critical gain is :math:`g^* = \min_\omega |Z| / |K_e|` (:func:`critical_gain`).
    """
    from bimanual.sim.run import simulate

    out = []
    for period in PERIODS:
        duration = max(3.0, 1.5 + 6.0 * period)
        scenario = base.with_overrides(
            {"time.duration_s": duration, "operator.duration_s": duration,
             "operator.amplitude_m": amplitude, "operator.period_s": period,
             "controller.name": controller}
        )  # fmt: skip
        results = simulate(scenario)
        t = np.arange(len(results.data)) * scenario.dt
        rotation = np.asarray(scenario.device.rotation)
        force = -(results["force"] - results["force"][0]) @ rotation
        x = (results["x_cmd"] - results["x_cmd"][0]) @ rotation / scenario.device.scale
        w = 2.0 * np.pi / period
        keep = t >= max(1.0, duration - 4.0 * period)
        basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t), t])[keep]
        cf = np.linalg.lstsq(basis, force[keep, 1], rcond=None)[0]
        cx = np.linalg.lstsq(basis, x[keep, 1], rcond=None)[0]
        k = complex(cf[0], cf[1]) / complex(cx[0], cx[1])
        out.append((w, k.real, k.imag))
    return np.asarray(out)


def critical_gain(response: np.ndarray, k: float, b: float, m: float) -> tuple[float, float]:
    r""":math:`g^*` and the frequency [rad/s] of its minimum, :math:`|K_e|` interpolated
    (linearly in :math:`\omega`) between the measured frequencies."""
    w = np.linspace(response[0, 0], response[-1, 0], 4000)
    ke = np.interp(w, response[:, 0], np.hypot(response[:, 1], response[:, 2]))
    ratio = np.abs(k - m * w**2 + 1j * b * w) / ke
    i = int(np.argmin(ratio))
    return float(ratio[i]), float(w[i])


def response_report(base: Any, controllers: list[str], humans: int) -> str:
    """The environment's response per controller and each human's critical gain (Markdown)."""
    lines = ["## The force's response to the handle, and each human's critical gain", ""]
    responses = {c: environment_response(base, c) for c in controllers}
    lines.append(
        "| omega rad/s | " + " | ".join(f"{c} abs(K_e) N/m, phase deg" for c in controllers) + " |"
    )
    lines.append("|---" * (len(controllers) + 1) + "|")
    for i, period in enumerate(PERIODS):
        cells = [
            f"{np.hypot(r[i, 1], r[i, 2]):.3g}, {np.degrees(np.arctan2(r[i, 2], r[i, 1])):.0f}"
            for r in responses.values()
        ]
        lines.append(f"| {2 * np.pi / period:.3g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| human | k N/m | b N s/m | m kg | " + " | ".join(f"g* {c}" for c in controllers) + " |",
    ]
    lines.append("|---" * (len(controllers) + 4) + "|")
    for seed in range(1, humans + 1):
        arm = arm_of(base, seed)
        gains = [critical_gain(r, arm.stiffness, arm.damping, arm.mass) for r in responses.values()]
        cells = [f"{g:.3g} (at {w:.3g} rad/s)" for g, w in gains]
        lines.append(
            f"| {seed} | {arm.stiffness:.0f} | {arm.damping:.1f} | {arm.mass:.2f} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines) + "\n"


_BASE: Any = None
_FLOOR = 0.0


def _job(job: tuple[str, int, float, str]) -> dict[str, Any]:
    controller, seed, delay, mode = job
    return one_run(_BASE.with_overrides({"controller.name": controller}), seed, delay, mode, _FLOOR)


def _value(text: str) -> Any:
    """A ``--set`` value in TOML syntax."""
    return tomllib.loads(f"v = {text}")["v"]


def main() -> None:
    global _BASE, _FLOOR
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--scenario", type=Path, default=ROOT / "configs" / "paper.toml")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--humans", type=int, default=3)
    parser.add_argument("--delays-ms", default="0,20,40,60,80,100,150,200,300")
    parser.add_argument("--controllers", default="fuzzy-pd-ff,sliding-mode")
    parser.add_argument("--energy-floor-j", type=float, default=-0.05)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--processes", type=int, default=1)
    parser.add_argument(
        "--response",
        action="store_true",
        help="only the force's frequency response to the handle and each human's critical "
        "gain (response.md)",
    )
    args = parser.parse_args()
    overrides: dict[str, Any] = {"time.duration_s": args.seconds}
    for item in args.set:
        key, _, value = item.partition("=")
        overrides[key.strip()] = _value(value.strip())
    _BASE = load_scenario(args.scenario).with_overrides(overrides)
    _FLOOR = args.energy_floor_j
    delays = [float(d) * 1e-3 for d in args.delays_ms.split(",")]
    controllers = args.controllers.split(",")
    if args.response:
        args.out.mkdir(parents=True, exist_ok=True)
        text = response_report(load_scenario(args.scenario), controllers, args.humans)
        (args.out / "response.md").write_text(text)
        print(text)
        return
    jobs = [
        (c, seed, delay, mode)
        for c in controllers
        for seed in range(1, args.humans + 1)
        for delay in delays
        for mode in MODES
    ]
    if args.processes > 1:
        _job(jobs[0])  # compile before the fork
        with mp.get_context("fork").Pool(args.processes) as pool:
            rows = pool.map(_job, jobs)
    else:
        rows = [_job(j) for j in jobs]
    mark(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    series = ("t", "energy", "dynamic_energy", "force", "force_follower")
    kept = [{k: v for k, v in r.items() if k not in series} for r in rows]
    (args.out / "runs.json").write_text(json.dumps(kept) + "\n")
    device = _BASE.config.device
    lines = [
        f"# Reactive operators over a delayed channel ({args.seconds:g} s runs)\n",
        f"Force feedback: gain {device.force_feedback_gain:g}, rendered "
        f"`{device.force_feedback_rendered}`; overrides {json.dumps(overrides)}. Unstable: the "
        f"energy beyond the squeeze's potential below {args.energy_floor_j} J, or the ball lost "
        "where the run without feedback kept it.\n",
    ]
    for c in controllers:
        plain = smallest_unstable(rows, c, "plain")
        passive = smallest_unstable(rows, c, "passivity")
        lines.append(
            f"- **{c}**: smallest delay at which plain force feedback is unstable: {plain} ms; "
            f"with the passivity controller: {passive} ms."
        )
        if plain is not None:
            lines.append(at_delay(rows, c, plain))
            name = f"energy_force_{c}_{plain}ms.png"
            figure(rows, args.out / name, c, plain)
            lines.append(f"\n  ![energy and force, {c}, {plain} ms]({name})\n")
    report = "\n".join(lines) + "\n\n" + table(rows)
    (args.out / "report.md").write_text(report)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
