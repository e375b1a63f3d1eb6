"""Prototype: the follower's mass matrix frozen over the RK4 stages, its error and its speed.

Run ``.venv/bin/python scripts/frozen_mass_study.py`` (~5 min on a loaded 2-core machine, most
of it compiling the prototype's tick). Prints a table; writes nothing in the repository.

The digital servo's RK4 step (:func:`bimanual.tick.plant.rk4_hold_step`) evaluates the
forward dynamics :math:`\\ddot q = M(q_s)^{-1}(\\tau - h(q_s, \\dot q_s))` at each of its four
stages :math:`s`, each with a mass matrix and its Cholesky factor (~0.35 + ~0.15 us of the
~0.78 us a stage costs). The prototype keeps the first stage's factor for the three others
(:math:`M(q_n)` for all four, the bias :math:`h` still at each stage), which removes three
mass matrices and three factorisations a tick but makes the step first order: its error in
:math:`\\ddot q` at a stage is :math:`O(h \\lVert \\partial M / \\partial q \\rVert \\lVert \\dot q
\\rVert)`, so the state's global error is :math:`O(h)`, not :math:`O(h^4)`.

The prototype is a copy of this checkout's ``src`` in a temporary folder with that one change
made by text edits (:func:`_frozen_copy`; the script stops if the code it edits has changed):
nothing in ``src`` is touched. Each variant runs the paper scenario (``configs/paper.toml``,
``pd-ff``, 20 s) in its own process, at plant steps of 1, 1/2 and 1/4 ms
(``time.plant_substeps`` 1, 2, 4), and is compared with the current code at 1/4 ms (the
reference: RK4's own error there is ~1e-12 m in the distance error d). Times: the CPU time
per tick of the 1 ms run, medians of ``ROUNDS`` runs, the variants' processes alternated.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROUNDS = 3
SUBSTEPS = (1, 2, 4)

#: The child: one run of the paper scenario with pd-ff; its d and q_f traces into an .npz,
#: the median CPU time per tick of ``rounds`` further runs on stdout.
_CHILD = """
import sys, time, json
import numpy as np
from bimanual.scenario.loading import load_scenario
from bimanual.sim.run import operator_targets, tick_inputs
from bimanual.tick.loop import make_loop
from bimanual.tick.step import N_COLUMNS, record_start, run_ticks, signal_slices
path, substeps, out, rounds = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
sc = load_scenario(path).with_controller("pd-ff")
sc = sc.with_overrides({"time.plant_substeps": substeps})
targets, _ = operator_targets(sc, sc.operator, sc.n_ticks)
rec = np.zeros((sc.n_ticks + 1, N_COLUMNS))
cpus = []
for r in range(rounds + 1):
    prep = tick_inputs(sc)
    loop = make_loop(prep.params, prep.law, prep.state)
    record_start(loop, targets[0], rec)
    run_ticks(loop, targets, rec, 0)
    c0 = time.process_time()
    run_ticks(loop, targets, rec, sc.n_ticks)
    cpus.append(time.process_time() - c0)
sl = signal_slices()
np.savez(out, d=rec[:, sl["distance_error"]].ravel(), q=rec[:, sl["q_f"]])
print(json.dumps({"us_per_tick_cpu": float(np.median(cpus[1:])) / sc.n_ticks * 1e6}))
"""

_FACTORED = '''@inline_kernel
def forward_dynamics_factored(model, data, dq, tau, f_ext, ddq):
    """forward_dynamics on the Cholesky factor an earlier call left in data.mass."""
    zero = data.zero
    zero[:] = 0.0
    fx, fy, fz = _forward_pass(model, data, dq, zero, f_ext)
    _backward_pass(model, data, fx, fy, fz, ddq)
    for i in range(7):
        ddq[i] = tau[i] - ddq[i]
    _substitute(data.mass, ddq, 7)
    return True


@inline_kernel
def cholesky_solve(A, b):'''

#: (file, old text, new text): the prototype's edits of ``src``.
_EDITS = (
    ("bimanual/robot/dynamics.py", "@inline_kernel\ndef cholesky_solve(A, b):", _FACTORED),
    (
        "bimanual/tick/plant.py",
        "from bimanual.robot.dynamics import cholesky_solve, forward_dynamics,",
        "from bimanual.robot.dynamics import cholesky_solve, forward_dynamics, "
        "forward_dynamics_factored,",
    ),
    (
        "bimanual/tick/plant.py",
        "    if prepared:\n        contact_from_prepared(",
        "    if prepared == 1:\n        contact_from_prepared(",
    ),
    (
        "bimanual/tick/plant.py",
        "    return forward_dynamics(model, buf.data, v, buf.tau_net, buf.force, out_k[1])\n",
        "    if prepared == 2:  # the three later stages: the first stage's factor\n"
        "        return forward_dynamics_factored(model, buf.data, v, buf.tau_net, buf.force, "
        "out_k[1])\n"
        "    return forward_dynamics(model, buf.data, v, buf.tau_net, buf.force, out_k[1])\n",
    ),
    (
        "bimanual/tick/plant.py",
        "t0 + a, tau, fr, buf, k[stage], False)",
        "t0 + a, tau, fr, buf, k[stage], 2)",
    ),
)


def _frozen_copy(folder: Path) -> Path:
    """This checkout's ``src`` (its committed state) in ``folder``, with :data:`_EDITS`."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", "HEAD", "src"], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    src = folder / "src"
    for name, old, new in _EDITS:
        path = src / name
        text = path.read_text()
        if text.count(old) != 1:
            sys.exit(f"{name}: the text this prototype edits has changed: {old!r}")
        path.write_text(text.replace(old, new))
    return src


def _run(src: Path, substeps: int, out: Path, rounds: int) -> float:
    """One child on ``src``; its CPU time per tick [us]."""
    result = subprocess.run(
        [sys.executable, "-c", _CHILD, str(ROOT / "configs" / "paper.toml"), str(substeps),
         str(out), str(rounds)],
        capture_output=True, text=True, check=True, env=os.environ | {"PYTHONPATH": str(src)},
    )  # fmt: skip
    value: float = json.loads(result.stdout.strip().splitlines()[-1])["us_per_tick_cpu"]
    return value


def main() -> None:
    """Run both variants at each plant step; print errors against the reference and times."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        variants = {"current": ROOT / "src", "frozen M": _frozen_copy(folder)}
        times: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(ROUNDS):  # alternated: the machine's drift hits both
            for name, src in variants.items():
                times[name].append(_run(src, 1, folder / f"{name}-1.npz", 3))
        for name, src in variants.items():
            for n in SUBSTEPS[1:]:
                _run(src, n, folder / f"{name}-{n}.npz", 0)
        ref = np.load(folder / f"current-{SUBSTEPS[-1]}.npz")
        print(f"paper scenario, pd-ff, 20 s; errors against the current RK4 at 1/{SUBSTEPS[-1]} ms")
        print(
            f"{'variant':10s} {'step':>8s} {'max |d - d_ref| m':>18s} {'max |q - q_ref| rad':>20s}"
        )
        for name in variants:
            for n in SUBSTEPS:
                run = np.load(folder / f"{name}-{n}.npz")
                dd, dq = np.abs(run["d"] - ref["d"]).max(), np.abs(run["q"] - ref["q"]).max()
                print(f"{name:10s} {f'1/{n} ms':>8s} {dd:18.2e} {dq:20.2e}")
        print(f"max |d_ref| over the run: {np.abs(ref['d']).max():.2e} m")
        for name, values in times.items():
            print(f"{name:10s} us per tick (CPU, 1 ms): median {np.median(values):.2f} of {values}")
        ratio = [b / a for a, b in zip(times["frozen M"], times["current"], strict=True)]
        print(f"speed-up (current / frozen, per round): median {np.median(ratio):.2f}x")


if __name__ == "__main__":
    main()
