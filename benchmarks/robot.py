"""Microseconds per call of the arm kernels, from Python and from a compiled loop, vs Pinocchio.

Run ``.venv/bin/python benchmarks/robot.py`` (needs the test extra for Pinocchio). Prints a
table and writes ``benchmarks/results/robot.json``. Each number is the median over
``REPEATS`` repeats of a timed batch of calls on the right arm (hardware v1), cycling through
64 seeded random states within the joint limits.

Columns: ``wrapper`` is :class:`bimanual.robot.Arm` (input checks, from Python), ``kernel`` the
njit kernels called from Python with one :class:`~bimanual.robot.ArmData` (``prepare`` or
``link_trig``, then the algorithm), ``in loop`` the same kernels called from inside an njit
loop (what a compiled simulation tick pays), ``pinocchio`` the equivalent Pinocchio call from
Python on a 7-joint model built from the same tables.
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

from bimanual.robot import arm_data, icub_arm
from bimanual.robot import dynamics as dyn
from bimanual.robot import kinematics as kin

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "robot"))
from robot_reference import pinocchio_from_tables  # the tests' Pinocchio model of our tables

REPEATS = 7
PY_CALLS = 20_000
LOOP_CALLS = 200_000
N_STATES = 64
TARGETS_US = {"inverse_dynamics": 1.0, "forward_dynamics": 2.0}  # in loop, the targets
RESULTS = Path(__file__).resolve().parent / "results" / "robot.json"


@njit(cache=True)
def _loop_fk(model, Q, n):
    out = np.empty((4, 4))
    acc = 0.0
    for k in range(n):
        kin.fk(model, Q[k % Q.shape[0]], out)
        acc += out[0, 3]
    return acc


@njit(cache=True)
def _loop_jacobian(model, Q, n):
    T = np.empty((3, 4))
    out = np.empty((6, 7))
    acc = 0.0
    for k in range(n):
        kin.jacobian(model, Q[k % Q.shape[0]], T, out)
        acc += out[0, 0]
    return acc


@njit(cache=True)
def _loop_mass_matrix(model, data, Q, n):
    out = np.empty((7, 7))
    acc = 0.0
    for k in range(n):
        dyn.prepare(model, data, Q[k % Q.shape[0]])
        dyn.mass_matrix(model, data, out)
        acc += out[0, 0]
    return acc


@njit(cache=True)
def _loop_gravity(model, data, Q, n):
    out = np.empty(7)
    acc = 0.0
    for k in range(n):
        kin.link_trig(model, data, Q[k % Q.shape[0]])
        dyn.gravity(model, data, out)
        acc += out[0]
    return acc


@njit(cache=True)
def _loop_inverse_dynamics(model, data, Q, DQ, DDQ, F, n):
    out = np.empty(7)
    acc = 0.0
    for k in range(n):
        i = k % Q.shape[0]
        kin.link_trig(model, data, Q[i])
        dyn.rnea(model, data, DQ[i], DDQ[i], F[i], out)
        acc += out[0]
    return acc


@njit(cache=True)
def _loop_forward_dynamics(model, data, Q, DQ, TAU, F, n):
    out = np.empty(7)
    acc = 0.0
    for k in range(n):
        i = k % Q.shape[0]
        dyn.prepare(model, data, Q[i])
        dyn.forward_dynamics(model, data, DQ[i], TAU[i], F[i], out)
        acc += out[0]
    return acc


def _median_us(batch: Callable[[int], object], calls: int) -> tuple[float, float]:
    """Medians over REPEATS of the (CPU, wall) time per call [us] of ``batch(calls)``.

    CPU time (``time.process_time``) is the headline: the machine is shared, and wall time
    then counts the other processes' turns too. Both are recorded.
    """
    batch(min(calls, 1000))
    cpu, wall = [], []
    for _ in range(REPEATS):
        c0, w0 = time.process_time(), time.perf_counter()
        batch(calls)
        cpu.append((time.process_time() - c0) / calls * 1e6)
        wall.append((time.perf_counter() - w0) / calls * 1e6)
    return float(np.median(cpu)), float(np.median(wall))


def _python_batch(fn: Callable[[int], object]) -> Callable[[int], object]:
    def batch(n: int) -> None:
        for k in range(n):
            fn(k % N_STATES)

    return batch


def main() -> int:
    arm = icub_arm("right")
    m = arm.model
    rng = np.random.default_rng(0)
    Q = rng.uniform(arm.q_min, arm.q_max, size=(N_STATES, 7))
    DQ, DDQ, F = (
        rng.normal(size=(N_STATES, 7)),
        rng.normal(size=(N_STATES, 7)),
        rng.normal(size=(N_STATES, 3)),
    )
    TAU = np.array([arm.inverse_dynamics(*s) for s in zip(Q, DQ, DDQ, F, strict=True)])
    d = arm_data()
    pose, T34, J, M, v7 = (
        np.empty((4, 4)),
        np.empty((3, 4)),
        np.empty((6, 7)),
        np.empty((7, 7)),
        np.empty(7),
    )
    pm, hand = pinocchio_from_tables(m)
    pd = pm.createData()
    fext = [pin.Force.Zero() for _ in range(pm.njoints)]

    rows = {
        "fk": (
            lambda i: arm.fk(Q[i]),
            lambda i: kin.fk(m, Q[i], pose),
            lambda n: _loop_fk(m, Q, n),
            lambda i: pin.framesForwardKinematics(pm, pd, Q[i]),
        ),
        "jacobian": (
            lambda i: arm.jacobian(Q[i]),
            lambda i: kin.jacobian(m, Q[i], T34, J),
            lambda n: _loop_jacobian(m, Q, n),
            lambda i: pin.computeFrameJacobian(pm, pd, Q[i], hand, pin.LOCAL_WORLD_ALIGNED),
        ),
        "mass_matrix": (
            lambda i: arm.mass_matrix(Q[i]),
            lambda i: (dyn.prepare(m, d, Q[i]), dyn.mass_matrix(m, d, M)),
            lambda n: _loop_mass_matrix(m, d, Q, n),
            lambda i: pin.crba(pm, pd, Q[i]),
        ),
        "gravity": (
            lambda i: arm.gravity(Q[i]),
            lambda i: (kin.link_trig(m, d, Q[i]), dyn.gravity(m, d, v7)),
            lambda n: _loop_gravity(m, d, Q, n),
            lambda i: pin.computeGeneralizedGravity(pm, pd, Q[i]),
        ),
        "inverse_dynamics": (
            lambda i: arm.inverse_dynamics(Q[i], DQ[i], DDQ[i], F[i]),
            lambda i: (kin.link_trig(m, d, Q[i]), dyn.rnea(m, d, DQ[i], DDQ[i], F[i], v7)),
            lambda n: _loop_inverse_dynamics(m, d, Q, DQ, DDQ, F, n),
            lambda i: pin.rnea(pm, pd, Q[i], DQ[i], DDQ[i], fext),
        ),
        "forward_dynamics": (
            lambda i: arm.forward_dynamics(Q[i], DQ[i], TAU[i], F[i]),
            lambda i: (
                dyn.prepare(m, d, Q[i]),
                dyn.forward_dynamics(m, d, DQ[i], TAU[i], F[i], v7),
            ),
            lambda n: _loop_forward_dynamics(m, d, Q, DQ, TAU, F, n),
            lambda i: pin.aba(pm, pd, Q[i], DQ[i], TAU[i], fext),
        ),
    }
    results = []
    header = (
        f"{'call':<18}{'wrapper':>10}{'kernel':>10}{'in loop':>10}{'pinocchio':>11}  [CPU us/call]"
    )
    print(header)
    for name, (wrapper, kernel, loop, peer) in rows.items():
        timings = {
            "wrapper": _median_us(_python_batch(wrapper), PY_CALLS),
            "kernel": _median_us(_python_batch(kernel), PY_CALLS),
            "in_loop": _median_us(loop, LOOP_CALLS),
            "pinocchio": _median_us(_python_batch(peer), PY_CALLS),
        }
        row: dict[str, object] = {"call": name}
        for key, (cpu, wall) in timings.items():
            row[f"{key}_us"] = cpu
            row[f"{key}_wall_us"] = wall
        results.append(row)
        print(
            f"{name:<18}{row['wrapper_us']:>10.3f}{row['kernel_us']:>10.3f}"
            f"{row['in_loop_us']:>10.3f}{row['pinocchio_us']:>11.3f}"
        )
    verdicts = {
        name: {"target_us": target, "in_loop_us": r["in_loop_us"], "met": r["in_loop_us"] <= target}
        for name, target in TARGETS_US.items()
        for r in results
        if r["call"] == name
    }
    for name, v in verdicts.items():
        print(f"target {name} in loop <= {v['target_us']} us: {'met' if v['met'] else 'NOT met'}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "what": "us per call (CPU time; *_wall_us: wall time), median of repeats; "
                "right arm, hardware v1",
                "repeats": REPEATS,
                "python_calls": PY_CALLS,
                "loop_calls": LOOP_CALLS,
                "machine": {"platform": platform.platform(), "python": platform.python_version()},
                "versions": {
                    "numba": numba.__version__,
                    "numpy": np.__version__,
                    "pinocchio": pin.__version__,
                },
                "rows": results,
                "targets": verdicts,
            },
            indent=2,
        )
        + "\n"
    )
    print(f"wrote {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
