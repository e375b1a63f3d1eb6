"""Time per Mamdani evaluation of the paper's rule bases: ours vs scikit-fuzzy (and fuzzylite).

Run ``.venv/bin/python benchmarks/fuzzy.py``. Prints a table and writes
``benchmarks/results/fuzzy.json``. Every time is the median over ``REPEATS`` repeats.

Rows, for each defuzzification method of this engine:

- ``single (Python)``: ``FuzzySystem.evaluate`` on one (|e|, |de|) pair, per call;
- ``batch 10k (Python)``: one ``evaluate`` call on 10,000 pairs, per evaluation;
- ``14 in compiled loop``: ``fuzzy_gains`` (7 joints x dKp, dKd) called from an njit loop
  over 20,000 seeded ticks, per tick of 14 evaluations, and per evaluation. The loop is
  compiled like the kernels (no NRT reference counting): a caller compiled with NRT pays
  its own view and reference-count costs on top.

Peers, on the same paper dKp system and the same inputs: scikit-fuzzy's
``ControlSystemSimulation`` (universes of ``SKF_POINTS`` samples, centroid), and pyfuzzylite
(GPL; benchmark only, if installed) importing our ``.fis``. "max |diff|" is the largest
difference from this engine's continuous centroid over ``N_AGREE`` seeded inputs.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from bimanual._jit import kernel
from bimanual.fuzzy import FuzzySystem, read_fis, shipped_fis
from bimanual.fuzzy.scheduler import SchedulerConfig, build_scheduler, fuzzy_gains

REPEATS = 7
SINGLE_CALLS = 2_000
BATCH = 10_000
TICKS = 20_000
PEER_CALLS = 20
N_AGREE = 200
SKF_POINTS = 1001
METHODS = ("centroid", "centre-of-sets", "sampled-centroid")
RESULTS = Path(__file__).resolve().parent / "results" / "fuzzy.json"


def _median_time(run: Callable[[], object], per: int) -> float:
    """Median seconds per unit over REPEATS timed runs of ``run`` (``per`` units each)."""
    run()
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        run()
        times.append((time.perf_counter() - t0) / per)
    return float(np.median(times))


@kernel  # the loop itself without NRT reference counts, like the kernels it times
def _ticks(sched, E, DE, kp0, kd0, kp, kd):  # type: ignore[no-untyped-def]
    acc = 0.0
    for t in range(E.shape[0]):
        fuzzy_gains(sched, E[t], DE[t], kp0, kd0, kp, kd)
        acc += kp[0] + kd[6]
    return acc


def _ours(method: str, x: np.ndarray) -> dict[str, float]:
    system = read_fis(shipped_fis("paper_dkp")).with_defuzz(method)
    one = x[:1].copy()
    single = _median_time(lambda: [system.evaluate(one) for _ in range(SINGLE_CALLS)], SINGLE_CALLS)
    batch = _median_time(lambda: system.evaluate(x), BATCH)
    cfg = SchedulerConfig(
        "paper_dkp", "paper_dkd", method, (0.1,) * 7, (1.0,) * 7, (50.0,) * 7, (2.0,) * 7
    )
    sched = build_scheduler(cfg)
    rng = np.random.default_rng(2)
    E, DE = rng.uniform(0, 0.1, (TICKS, 7)), rng.uniform(0, 1.0, (TICKS, 7))
    kp0, kd0, kp, kd = np.full(7, 100.0), np.full(7, 5.0), np.empty(7), np.empty(7)
    tick = _median_time(lambda: _ticks(sched, E, DE, kp0, kd0, kp, kd), TICKS)
    return {"single_us": single * 1e6, "batch_us": batch * 1e6, "tick14_us": tick * 1e6}


def _skfuzzy_sim(system: FuzzySystem) -> Callable[[float, float], float]:
    """The system rebuilt with scikit-fuzzy's control API, as a user would write it."""

    def variable(cls: Any, var: Any) -> Any:
        v = cls(np.linspace(*var.range, SKF_POINTS), var.name)
        for mf in var.sets:
            v[mf.name] = fuzz.gaussmf(v.universe, mf.params[1], mf.params[0])
        return v

    e, de = (variable(ctrl.Antecedent, v) for v in system.inputs)
    out = variable(ctrl.Consequent, system.outputs[0])
    names = [[mf.name for mf in v.sets] for v in (*system.inputs, system.outputs[0])]
    rules = [
        ctrl.Rule(
            e[names[0][r.antecedent[0] - 1]] & de[names[1][r.antecedent[1] - 1]],
            out[names[2][r.consequent[0] - 1]],
        )
        for r in system.rules
    ]
    # cache=False: its default memoises repeated inputs, which a timing loop would hit.
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules), cache=False)

    def evaluate(a: float, b: float) -> float:
        sim.input[system.inputs[0].name] = a
        sim.input[system.inputs[1].name] = b
        sim.compute()
        return float(sim.output[system.outputs[0].name])

    return evaluate


def _fuzzylite_engine(system: FuzzySystem) -> Callable[[float, float], float] | None:
    """The system rebuilt with pyfuzzylite's API, if it is installed (GPL: benchmark only)."""
    try:
        import fuzzylite as fl
    except ImportError:
        return None

    def terms(var: Any) -> list[Any]:
        return [fl.Gaussian(mf.name, mf.params[1], mf.params[0]) for mf in var.sets]

    inputs = [
        fl.InputVariable(v.name, minimum=v.range[0], maximum=v.range[1], terms=terms(v))
        for v in system.inputs
    ]
    out_var = system.outputs[0]
    output = fl.OutputVariable(
        out_var.name,
        minimum=out_var.range[0],
        maximum=out_var.range[1],
        terms=terms(out_var),
        defuzzifier=fl.Centroid(10_000),
        aggregation=fl.Maximum(),
    )
    names = [[mf.name for mf in v.sets] for v in (*system.inputs, out_var)]
    texts = [
        f"if {system.inputs[0].name} is {names[0][r.antecedent[0] - 1]} and "
        f"{system.inputs[1].name} is {names[1][r.antecedent[1] - 1]} "
        f"then {out_var.name} is {names[2][r.consequent[0] - 1]}"
        for r in system.rules
    ]
    engine = fl.Engine(input_variables=inputs, output_variables=[output])
    block = fl.RuleBlock(
        conjunction=fl.Minimum(), implication=fl.Minimum(), activation=fl.General()
    )
    block.rules = [fl.Rule.create(t, engine) for t in texts]
    engine.rule_blocks = [block]
    a, b = inputs

    def evaluate(x0: float, x1: float) -> float:
        a.value, b.value = x0, x1
        engine.process()
        return float(np.asarray(output.value).ravel()[0])

    return evaluate


def _peer(
    evaluate: Callable[[float, float], float], x: np.ndarray, ref: np.ndarray
) -> dict[str, float]:
    t = _median_time(lambda: [evaluate(*x[k]) for k in range(PEER_CALLS)], PEER_CALLS)
    diff = max(abs(evaluate(*x[k]) - ref[k]) for k in range(N_AGREE))
    return {"single_us": t * 1e6, "max_abs_diff": float(diff)}


def main() -> None:
    x = np.random.default_rng(1).random((BATCH, 2))
    ours = {m: _ours(m, x) for m in METHODS}
    system = read_fis(shipped_fis("paper_dkp"))
    ref = system.evaluate(x[:N_AGREE])[:, 0]
    peers = {
        f"scikit-fuzzy ControlSystemSimulation ({SKF_POINTS} pts)": _peer(
            _skfuzzy_sim(system), x, ref
        )
    }
    fl_eval = _fuzzylite_engine(system)
    if fl_eval is not None:
        peers["pyfuzzylite (Centroid, 10000 pts)"] = _peer(fl_eval, x, ref)
    skf = next(iter(peers.values()))["single_us"]
    head = f"{'engine / method':<48}{'single':>11}{'batch 10k':>11}{'14 in loop':>12}"
    print(f"{head}{'per eval':>10}{'vs skf':>10}")
    for m, r in ours.items():
        per = r["tick14_us"] / 14
        r["tick_per_eval_us"] = per
        r["speedup_vs_skfuzzy_per_eval"] = skf / per
        print(
            f"{'bimanual ' + m:<48}{r['single_us']:>9.2f}us{r['batch_us']:>9.3f}us"
            f"{r['tick14_us']:>10.2f}us{per:>8.3f}us{skf / per:>9.0f}x"
        )
    for name, r in peers.items():
        pad = " " * 33
        print(f"{name:<48}{r['single_us']:>9.0f}us{pad}max|diff| {r['max_abs_diff']:.1e}")
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "what": "time per evaluation of the paper dKp rule base (2 inputs, 4x4 rules)",
                "repeats": REPEATS,
                "statistic": "median",
                "ours": ours,
                "peers": peers,
                "machine": {
                    "python": platform.python_version(),
                    "numpy": np.__version__,
                    "numba": numba.__version__,
                    "processor": platform.processor() or platform.machine(),
                },
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
