"""The two loss criteria on the same runs: MuJoCo's contact against the analytic rules.

Run ``.venv/bin/python scripts/loss_criteria.py`` (the ``[mujoco]`` extra; ~1 min). Writes
``docs/results/loss_criteria.json`` and prints docs/crosscheck.md's table.

The runs: fixed and fuzzy gains (``pd-ff``, ``fuzzy-pd-ff``) with an unmodelled 0.3 kg at the
follower's hand (``follower.plant.payload_kg``), the paper's operator and ``human-1`` ..
``human-10``, 20 s, each on MuJoCo and on the analytic model. Per run: when MuJoCo lost the
ball (by contact) and why; when the analytic run lost it (by ``ball.loss_criterion``, the
friction cone); and when the analytic rules would have lost it on MuJoCo's recorded state
(:func:`bimanual.experiments.loss_criteria.analytic_losses`: the friction cone, the 30 deg
palm-tilt rule, the hands 2r apart).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from bimanual.backends.mujoco import load_engine_config, simulate_engine
from bimanual.experiments.comparison import operator_labels, operator_source
from bimanual.experiments.loss_criteria import analytic_losses
from bimanual.scenario.loading import load_scenario
from bimanual.sim.results import Results
from bimanual.sim.run import simulate

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "results" / "loss_criteria.json"
DURATION_S = 20.0
PAYLOAD_KG = 0.3
CONTROLLERS = ("pd-ff", "fuzzy-pd-ff")
N_HUMANS = 10


def _end(r: Results) -> dict[str, Any]:
    event = r.events[0] if r.events else {}
    lost = r.outcome != "completed"
    return {
        "outcome": r.outcome,
        "t_s": event.get("t") if lost else None,
        "cause": event.get("cause"),
    }


def _cell(t: float | None, cause: str | None = None) -> str:
    if t is None:
        return "kept"
    return f"{t:.2f} s" + (f" ({cause})" if cause else "")


def main() -> int:
    """Run both plants on every operator; print the table; write the JSON."""
    base = load_scenario(ROOT / "configs" / "paper.toml").with_overrides(
        {
            "time.duration_s": DURATION_S,
            "operator.duration_s": DURATION_S,
            "follower.plant.payload_kg": PAYLOAD_KG,
        }
    )
    engine = load_engine_config(ROOT / "configs" / "engine" / "mujoco.toml")
    rows = []
    for controller in CONTROLLERS:
        scenario = base.with_controller(controller)
        for operator in operator_labels(N_HUMANS):
            source = operator_source(scenario, operator)
            mj = simulate_engine(scenario, engine, source)
            an = simulate(scenario, source)
            rows.append(
                {
                    "controller": controller,
                    "operator": operator,
                    "mujoco": _end(mj),
                    "analytic": _end(an),
                    "analytic_rules_on_mujoco": analytic_losses(mj),
                }
            )
            r = rows[-1]
            print(json.dumps(r), flush=True)
    OUT.write_text(
        json.dumps({"duration_s": DURATION_S, "payload_kg": PAYLOAD_KG, "rows": rows}, indent=2)
        + "\n"
    )
    print(
        "| controller | operator | MuJoCo (contact) | analytic run (friction cone) | "
        "friction cone on MuJoCo's state | palm tilt > 30 deg on it | hands 2r apart on it |"
    )
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        on = r["analytic_rules_on_mujoco"]
        print(
            f"| {r['controller']} | {r['operator']} | "
            f"{_cell(r['mujoco']['t_s'], r['mujoco']['cause'])} | "
            f"{_cell(r['analytic']['t_s'], r['analytic']['cause'])} | "
            f"{_cell(on['friction_cone_s'])} | {_cell(on['palm_tilt_s'])} | "
            f"{_cell(on['hands_apart_s'])} |"
        )
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
