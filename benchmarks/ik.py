"""Microseconds per 1 kHz IK step: our kernels, from Python and in a compiled loop, vs peers.

Run ``.venv/bin/python benchmarks/ik.py`` (needs the test extra for Pinocchio). Prints a table
and writes ``benchmarks/results/ik.json``. Each number is the median over ``REPEATS`` repeats of
a timed batch of steps of the left arm (hardware v1) from 64 seeded poses near ``facing``.

Rows: ``pinv_velocity`` (DLS joint velocity for a given 3x7 ``J_v``), ``paper pinv_step``
(one RK4 step of Eq. 9: four Jacobians), ``clik_step`` (defaults: 5 RK4 substeps, 20 FK +
Jacobian evaluations). Each kernel takes its scratch record, allocated once per batch.
Columns: ``kernel`` the njit kernel called from Python, ``in loop``
called from inside an njit loop (what a compiled tick pays). Peers, from Python: NumPy's
``pinv`` of the same ``J_v`` times ``xdot``, and the paper's RK4 step written over Pinocchio
(``computeFrameJacobian`` + ``numpy.linalg.pinv``, four stages), which is what a user would
otherwise write (SPEC section 7).
"""

from __future__ import annotations

import json
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
import pinocchio as pin
from numba import njit

from bimanual.ik import (
    ClikParams,
    clik_scratch,
    clik_step,
    dls_scratch,
    pinv_scratch,
    pinv_start,
    pinv_step,
    pinv_velocity,
)
from bimanual.robot import NAMED_POSES, icub_arm

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "robot"))
from robot_reference import pinocchio_from_tables  # the tests' Pinocchio model of our tables

REPEATS = 7
PY_CALLS = 5_000
LOOP_CALLS = 50_000
N_STATES = 64
DT = 1e-3
RESULTS = Path(__file__).resolve().parent / "results" / "ik.json"


@njit(cache=True)
def _loop_pinv_velocity(J, X, n):
    scr = dls_scratch()
    out = np.empty(7)
    acc = 0.0
    for k in range(n):
        pinv_velocity(J[k % J.shape[0]], X[k % X.shape[0]], 0.01, 0.02, scr, out)
        acc += out[0]
    return acc


@njit(cache=True)
def _loop_pinv_step(model, Q, X, n):
    scr = pinv_scratch()
    out = np.empty(7)
    acc = 0.0
    for k in range(n):
        q = Q[k % Q.shape[0]]
        pinv_start(model, q, scr)
        pinv_step(model, q, X[k % X.shape[0]], 1e-3, scr, out)
        acc += out[0]
    return acc


@njit(cache=True)
def _loop_clik_step(model, Q, XD, X, prm, n):
    scr = clik_scratch()
    out = np.empty(7)
    acc = 0.0
    for k in range(n):
        i = k % Q.shape[0]
        clik_step(model, Q[i], XD[i], X[i], 1e-3, prm, scr, out)
        acc += out[0]
    return acc


def _median_us(batch: Callable[[int], object], calls: int) -> float:
    batch(10)  # compile / warm up
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        batch(calls)
        times.append((time.perf_counter() - start) / calls * 1e6)
    return float(np.median(times))


def _python_batch(fn: Callable[[int], object]) -> Callable[[int], None]:
    def batch(n: int) -> None:
        for k in range(n):
            fn(k % N_STATES)

    return batch


def _pinocchio_rk4(pm: pin.Model, pd: pin.Data, hand: int, q: np.ndarray, xdot: np.ndarray):
    def rate(qs: np.ndarray) -> np.ndarray:
        J = pin.computeFrameJacobian(pm, pd, qs, hand, pin.LOCAL_WORLD_ALIGNED)
        return np.linalg.pinv(J[:3]) @ xdot

    k1 = rate(q)
    k2 = rate(q + 0.5 * DT * k1)
    k3 = rate(q + 0.5 * DT * k2)
    k4 = rate(q + DT * k3)
    return q + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def main() -> int:
    arm = icub_arm("left", "1")
    model = arm.model
    rng = np.random.default_rng(0)
    Q = np.array(NAMED_POSES["facing"]) + rng.normal(0.0, 0.1, size=(N_STATES, 7))
    X = rng.normal(0.0, 0.05, size=(N_STATES, 3))
    XD = np.array([arm.fk(q)[:3, 3] for q in Q]) + rng.normal(0.0, 1e-4, size=(N_STATES, 3))
    J = np.ascontiguousarray(np.array([arm.jacobian(q)[:3] for q in Q]))
    prm = ClikParams.from_mapping({})
    pm, hand = pinocchio_from_tables(model)
    pd = pm.createData()
    out = np.empty(7)
    dls, pinv, clik = dls_scratch(), pinv_scratch(), clik_scratch()

    def paper_step(i: int) -> None:
        pinv_start(model, Q[i], pinv)
        pinv_step(model, Q[i], X[i], DT, pinv, out)

    rows = {
        "pinv_velocity": {
            "kernel_us": _median_us(
                _python_batch(lambda i: pinv_velocity(J[i], X[i], 0.01, 0.02, dls, out)), PY_CALLS
            ),
            "in_loop_us": _median_us(lambda n: _loop_pinv_velocity(J, X, n), LOOP_CALLS),
            "numpy_pinv_us": _median_us(
                _python_batch(lambda i: np.linalg.pinv(J[i]) @ X[i]), PY_CALLS
            ),
        },
        "paper pinv_step": {
            "kernel_us": _median_us(_python_batch(paper_step), PY_CALLS),
            "in_loop_us": _median_us(lambda n: _loop_pinv_step(model, Q, X, n), LOOP_CALLS),
            "pinocchio_rk4_us": _median_us(
                _python_batch(lambda i: _pinocchio_rk4(pm, pd, hand, Q[i], X[i])), PY_CALLS
            ),
        },
        "clik_step": {
            "kernel_us": _median_us(
                _python_batch(lambda i: clik_step(model, Q[i], XD[i], X[i], DT, prm, clik, out)),
                PY_CALLS,
            ),
            "in_loop_us": _median_us(
                lambda n: _loop_clik_step(model, Q, XD, X, prm, n), LOOP_CALLS // 5
            ),
        },
    }
    print(f"{'step':18s} {'kernel':>10s} {'in loop':>10s} {'peer (Python)':>22s}")
    for name, row in rows.items():
        peer = [(k, v) for k, v in row.items() if k not in ("kernel_us", "in_loop_us")]
        peer_text = f"{peer[0][1]:8.2f} us ({peer[0][0][:-3]})" if peer else "-"
        print(f"{name:18s} {row['kernel_us']:8.2f}us {row['in_loop_us']:8.2f}us {peer_text:>22s}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "unit": "microseconds per call, median of repeats",
                "repeats": REPEATS,
                "python": platform.python_version(),
                "numba": numba.__version__,
                "numpy": np.__version__,
                "pinocchio": pin.__version__,
                "machine": platform.machine(),
                "rows": rows,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
