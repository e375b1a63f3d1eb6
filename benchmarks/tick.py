"""Cost of one closed-loop tick and real-time factor of the paper scenario, vs Pinocchio.

Run ``.venv/bin/python benchmarks/tick.py`` (needs the test extra for Pinocchio). Prints a
table and writes ``benchmarks/results/tick.json``.

Rows ("ours"): the compiled loop (:func:`bimanual.tick.step.run_ticks`) over the whole paper
scenario (``configs/paper.toml``, 20 s, 20,000 ticks at 1 kHz) with each registered
controller and each follower servo, each run from a fresh loop after a warm-up run (JIT
compilation or cache load excluded); wall time (``time.perf_counter``) and CPU time of this
process (``time.process_time``) are both kept. The machine is shared and noisy (2 cores, other
jobs; the same tick's time wanders by 10-20% from one minute to the next), so the runs are
interleaved: ``REPEATS`` rounds, each timing the peer once and then every case once, and a
case's ratio to the peer is the median over the rounds of the round's peer time over the
round's case time (its time per tick the median of its rounds).

Peer: the same tick written in plain Python over Pinocchio calls, the way a user would
write it with the field's standard library: leader IK by RK4 of ``pinv(J_v) Xd_d`` (4
``computeFrameJacobian`` + ``numpy.linalg.pinv``), leader hand by ``framesForwardKinematics``,
follower reference ``q_d += dt pinv(J_v^f) Xd^l`` with the low-passed acceleration, PD + FF
with ``rnea`` at the reference and ``J^T F``, the ball's force, and one RK4 step of
``aba`` under the held torque with the contact force recomputed at each stage (the same
integrator as the digital servo), then the measured hand, Jacobian and force. It runs the
fixed-gain ``pd-ff`` controller (a Python user would not call a Mamdani engine 14 times a
tick), over the first ``PEER_TICKS`` ticks of the same scenario, per tick. Its distance-error
trace is checked against ours on those ticks ("max |diff|"). Ratio columns: peer time per
tick over ours, per round as above.

Compiled peer: MuJoCo's ``mj_step`` on the project's own scene
(:func:`bimanual.backends.mujoco.world.build_world` of the paper scenario: the two arms, their
palms and the ball), with the integrator set to RK4 at the tick's period (one 1 ms step a
tick), contacts off (``mjDSBL_CONTACT``: the arms alone, the ball falling freely beside them)
and the passive stage off as the builder leaves it (nothing in it). Each arm holds its initial
pose under its gravity torque at that pose (``qfrc_bias`` into ``ctrl``), so no joint limit or
other constraint becomes active (checked: ``nefc`` is 0 after the run). It is stepped
``MJ_STEPS`` times a round from numba
(:func:`~bimanual.backends.mujoco.compiled_loop.replay_steps`: no Python call per step), once a
round beside the Pinocchio peer; the same steps from a Python loop over the bindings'
``mujoco.mj_step`` are timed too, for the bindings' call overhead. The ratio "vs mj_step" of a
case is the median over the rounds of the round's ``mj_step`` time per step over the round's
time per tick of the case. MuJoCo is an optional extra: without it the peer is reported
missing (its columns ``null``) and the rest runs.

Memory: a child process runs a 60 s paper scenario with full recording (every signal every
tick, :class:`~bimanual.sim.results.Results`, saved as a run directory) and reports its peak
resident set (``VmHWM``, the whole process: Python, numba, LLVM, the data) and
the peak of Python-side allocations during the run (``tracemalloc``: the recording and its
table).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numba
import numpy as np
import pinocchio as pin

from bimanual.scenario.loading import Scenario, load_scenario
from bimanual.sim.run import operator_targets, tick_inputs
from bimanual.tick.loop import make_loop
from bimanual.tick.step import N_COLUMNS, record_start, run_ticks, signal_slices

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "robot"))
from robot_reference import pinocchio_from_tables  # the tests' Pinocchio model of our tables

ROOT = Path(__file__).resolve().parents[1]
REPEATS = 7  # interleaved rounds: the peer once, then every case once
PEER_TICKS = 1_000
MEMORY_DURATION_S = 60.0
SCENARIO = ROOT / "configs" / "paper.toml"
RESULTS = Path(__file__).resolve().parent / "results" / "tick.json"

#: (label, controller, scenario overrides).
CASES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("pd-ff, digital", "pd-ff", {}),
    ("fuzzy-pd-ff (centroid), digital", "fuzzy-pd-ff", {}),
    (
        "fuzzy-pd-ff (centre-of-sets), digital",
        "fuzzy-pd-ff",
        {"controller.fuzzy.defuzz": "centre-of-sets"},
    ),
    ("pd-ff, implicit", "pd-ff", {"follower.servo": "implicit"}),
    ("fuzzy-pd-ff (centroid), implicit", "fuzzy-pd-ff", {"follower.servo": "implicit"}),
    # The reference as the paper prints it (Euler, J at the measured joints): the peer's form,
    # and the cost of the default's closed-loop reference (one Jacobian a tick) against it.
    ("pd-ff, digital, reference as printed", "pd-ff", {"follower.reference": "paper-euler"}),
)
#: The realistic follower (configs/icub-realistic.toml: drives, friction, torque loop, sensors,
#: the controller at 200 Hz on 5 ms old state), beside the ideal one: (label, controller).
REALISTIC = ROOT / "configs" / "icub-realistic.toml"
REALISTIC_CASES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("pd-ff, realistic follower", "pd-ff", {}),
    ("fuzzy-pd-ff (centroid), realistic", "fuzzy-pd-ff", {}),
)
#: The case whose trace the peer's must match (the peer integrates the reference as printed).
PEER_CASE = "pd-ff, digital, reference as printed"

#: The baselines (issue 14), each on the paper scenario beside pd-ff's digital tick: every one
#: should cost at most ``BASELINE_TARGET`` times pd-ff's.
BASELINES = (
    "gain-schedule",
    "computed-torque",
    "slotine-li",
    "sliding-mode",
    "impedance",
    "grasp-impedance",
    "fuzzy-grasp",
)
BASELINE_TARGET = 2.0

#: The issue's targets for the fuzzy controller over 20 s of the paper scenario.
TARGETS = {"fuzzy_20s_wall_s": 0.2, "real_time_factor": 100.0, "vs_peer": 20.0, "memory_mb": 300.0}
#: Issue 36's targets against MuJoCo's RK4 step (CPU time; ratio of the case's speed over the
#: step's): target key -> (the case, the least ratio).
MJ_TARGETS = {
    "pd_ff_vs_mj_step": ("pd-ff, digital", 5.0),
    "fuzzy_vs_mj_step": ("fuzzy-pd-ff (centroid), digital", 3.5),
    "realistic_vs_mj_step": ("pd-ff, realistic follower", 2.5),
}
#: ``mj_step`` calls a round (as many as a case's ticks: 20 s at 1 ms).
MJ_STEPS = 20_000
ENGINE = ROOT / "configs" / "engine" / "mujoco.toml"


class OurCase:
    """One case's compiled loop over the whole scenario, timed one run per :meth:`time` call."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.targets, _ = operator_targets(scenario, scenario.operator, scenario.n_ticks)
        self.rec = np.zeros((scenario.n_ticks + 1, N_COLUMNS))
        self.walls: list[float] = []
        self.cpus: list[float] = []
        self.done = 0
        self._run()  # the first run warms caches up, untimed

    def _run(self) -> tuple[float, float]:
        prep = tick_inputs(self.scenario)
        loop = make_loop(prep.params, prep.law, prep.state)
        record_start(loop, self.targets[0], self.rec)
        run_ticks(loop, self.targets, self.rec, 0)  # compile or load outside the timing
        c0, w0 = time.process_time(), time.perf_counter()
        self.done = int(run_ticks(loop, self.targets, self.rec, self.scenario.n_ticks))
        return time.perf_counter() - w0, time.process_time() - c0

    def time(self) -> None:
        """Time one run from a fresh loop."""
        wall, cpu = self._run()
        self.walls.append(wall)
        self.cpus.append(cpu)

    def row(self, label: str, peer: dict[str, Any]) -> dict[str, Any]:
        """Medians over the rounds, and the per-round ratios' medians against ``peer``."""
        wall, cpu, done = float(np.median(self.walls)), float(np.median(self.cpus)), self.done
        return {
            "case": label,
            "ticks": done,
            "completed": done == self.scenario.n_ticks,
            "run_wall_s": wall,
            "run_cpu_s": cpu,
            "us_per_tick_wall": wall / done * 1e6,
            "us_per_tick_cpu": cpu / done * 1e6,
            "real_time_factor": done * self.scenario.dt / wall,
            "vs_peer_wall": _ratio(peer["walls_s"], self.walls, PEER_TICKS, done),
            "vs_peer_cpu": _ratio(peer["cpus_s"], self.cpus, PEER_TICKS, done),
        }

    def mj_ratios(self, mj: dict[str, Any] | None) -> dict[str, Any]:
        """The per-round ratios of ``mj_step``'s time per step over this case's per tick, and
        their medians (``None`` without MuJoCo)."""
        out: dict[str, Any] = {}
        for kind in ("wall", "cpu"):
            rounds = (
                None
                if mj is None
                else _rounds(mj[f"{kind}s_s"], self._times(kind), MJ_STEPS, self.done)
            )
            out[f"vs_mj_step_{kind}"] = None if rounds is None else float(np.median(rounds))
            out[f"vs_mj_step_{kind}_rounds"] = rounds
        return out

    def _times(self, kind: str) -> list[float]:
        return self.walls if kind == "wall" else self.cpus

    def distance_error(self) -> np.ndarray:
        """The last run's distance error over the peer's ticks."""
        return self.rec[: PEER_TICKS + 1, signal_slices()["distance_error"]].ravel().copy()


def _rounds(peer: list[float], ours: list[float], peer_ticks: int, our_ticks: int) -> list[float]:
    """The peer's time per tick over ours, round by round."""
    return [(p / peer_ticks) / (o / our_ticks) for p, o in zip(peer, ours, strict=True)]


def _ratio(peer: list[float], ours: list[float], peer_ticks: int, our_ticks: int) -> float:
    """Median over the rounds of the peer's time per tick over ours, round by round."""
    return float(np.median(_rounds(peer, ours, peer_ticks, our_ticks)))


class PinocchioTick:
    """The paper scenario's tick in Python over Pinocchio (pd-ff, digital servo, RK4)."""

    def __init__(self, scenario: Scenario) -> None:
        prep = tick_inputs(scenario)
        p, st = prep.params, prep.state
        self.dt, self.alpha, self.distance0 = p.dt, p.accel_alpha, p.distance0
        self.ball, self.tau_max = p.ball, np.array(p.torque_limit)
        self.kp = np.array(scenario.config.controller.kp0_nm_per_rad)
        self.kd = np.array(scenario.config.controller.kd0_nm_s_per_rad)
        self.lm, self.lhand = pinocchio_from_tables(p.leader)
        self.fm, self.fhand = pinocchio_from_tables(p.follower)
        self.ld, self.fd = self.lm.createData(), self.fm.createData()
        self.q_l, self.q_f, self.dq_f = st.q_l.copy(), st.q_f.copy(), st.dq_f.copy()
        self.q_d, self.dq_d, self.ddq_d = st.q_d.copy(), st.dq_d.copy(), st.ddq_d.copy()
        self.hand_l, self.v_l = st.hand_l.copy(), np.zeros(3)
        self.hand_f, self.J_f = self._hand(self.fm, self.fd, self.fhand, self.q_f)
        self.f = self._force(self.hand_l, self.hand_f, self.J_f, self.dq_f, self.v_l)

    @staticmethod
    def _hand(model: Any, data: Any, frame: int, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Hand origin and linear Jacobian (root frame) at ``q``."""
        J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(model, data, frame)
        return data.oMf[frame].translation.copy(), J[:3]

    def _force(
        self, hand_l: np.ndarray, hand_f: np.ndarray, J: np.ndarray, v: np.ndarray, v_l: np.ndarray
    ) -> np.ndarray:
        """The ball's force on the follower's hand (paper Eqs. 10-12, corrected)."""
        d = hand_f - hand_l
        dist = float(np.linalg.norm(d))
        delta = 2.0 * self.ball.radius - dist
        rate = -float(d @ (J @ v - v_l)) / dist
        magnitude = self.ball.stiffness * delta + self.ball.damping * rate
        if delta <= 0.0 or magnitude <= 0.0:
            return np.zeros(3)
        return magnitude * d / dist

    def tick(self, x_prev: np.ndarray, x_next: np.ndarray) -> float:
        """One tick; returns the distance error after it [m]."""
        dt = self.dt
        xdot = (x_next - x_prev) / dt

        def ik_rate(q: np.ndarray) -> np.ndarray:
            J = pin.computeFrameJacobian(self.lm, self.ld, q, self.lhand, pin.LOCAL_WORLD_ALIGNED)
            return np.linalg.pinv(J[:3]) @ xdot

        q = self.q_l
        k1 = ik_rate(q)
        k2 = ik_rate(q + 0.5 * dt * k1)
        k3 = ik_rate(q + 0.5 * dt * k2)
        k4 = ik_rate(q + dt * k3)
        self.q_l = q + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        pin.framesForwardKinematics(self.lm, self.ld, self.q_l)
        hand_l0 = self.hand_l
        self.hand_l = self.ld.oMf[self.lhand].translation.copy()
        self.v_l = v_l = (self.hand_l - hand_l0) / dt

        dq_new = np.linalg.pinv(self.J_f) @ v_l  # Eqs. (16)-(17), Jacobian at measured q^f
        self.ddq_d += self.alpha * ((dq_new - self.dq_d) / dt - self.ddq_d)
        q_ref = self.q_d
        self.dq_d = dq_new
        self.q_d = q_ref + dt * dq_new

        e, de = q_ref - self.q_f, self.dq_d - self.dq_f  # Eq. (15)
        tau_ff = pin.rnea(self.fm, self.fd, q_ref, self.dq_d, self.ddq_d) - self.J_f.T @ self.f
        tau = np.clip(tau_ff + self.kp * e + self.kd * de, -self.tau_max, self.tau_max)

        def plant(q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
            hand_f, J = self._hand(self.fm, self.fd, self.fhand, q)
            f = self._force(hand_l0 + t * v_l, hand_f, J, v, v_l)
            return v, pin.aba(self.fm, self.fd, q, v, tau + J.T @ f)

        q, v = self.q_f, self.dq_f
        a1, b1 = plant(q, v, 0.0)
        a2, b2 = plant(q + 0.5 * dt * a1, v + 0.5 * dt * b1, 0.5 * dt)
        a3, b3 = plant(q + 0.5 * dt * a2, v + 0.5 * dt * b2, 0.5 * dt)
        a4, b4 = plant(q + dt * a3, v + dt * b3, dt)
        self.q_f = q + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self.dq_f = v + dt / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)

        self.hand_f, self.J_f = self._hand(self.fm, self.fd, self.fhand, self.q_f)
        self.f = self._force(self.hand_l, self.hand_f, self.J_f, self.dq_f, v_l)
        return float(np.linalg.norm(self.hand_f - self.hand_l)) - self.distance0


class PeerRuns:
    """:class:`PinocchioTick` over the scenario's first ``PEER_TICKS`` ticks, a run per call."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.targets, _ = operator_targets(scenario, scenario.operator, PEER_TICKS)
        self.trace = np.empty(PEER_TICKS)
        self.walls: list[float] = []
        self.cpus: list[float] = []

    def time(self) -> None:
        """Time one run of the peer from the scenario's start."""
        peer = PinocchioTick(self.scenario)
        c0, w0 = time.process_time(), time.perf_counter()
        for j in range(PEER_TICKS):
            self.trace[j] = peer.tick(self.targets[j], self.targets[j + 1])
        self.walls.append(time.perf_counter() - w0)
        self.cpus.append(time.process_time() - c0)

    def summary(self) -> dict[str, Any]:
        """Medians over the rounds, and every round's times."""
        wall, cpu = float(np.median(self.walls)), float(np.median(self.cpus))
        return {
            "ticks": PEER_TICKS,
            "us_per_tick_wall": wall / PEER_TICKS * 1e6,
            "us_per_tick_cpu": cpu / PEER_TICKS * 1e6,
            "real_time_factor": self.scenario.dt / (wall / PEER_TICKS),
            "walls_s": self.walls,
            "cpus_s": self.cpus,
        }


class MujocoSteps:
    """MuJoCo's RK4 ``mj_step`` on the scene's two arms, contacts off (module doc), timed
    ``MJ_STEPS`` steps per :meth:`time` call from numba and from Python."""

    def __init__(self, scenario: Scenario) -> None:
        from bimanual.backends.mujoco import load_engine_config
        from bimanual.backends.mujoco.compiled_loop import engine_args, replay_steps
        from bimanual.backends.mujoco.world import build_world

        engine = load_engine_config(ENGINE)
        engine = engine.model_copy(update={"timestep_s": scenario.dt, "integrator": "RK4"})
        world = build_world(scenario, engine)
        self.mj, self.model, self.data = world.mj, world.model, world.data
        self.model.opt.disableflags |= int(self.mj.mjtDisableBit.mjDSBL_CONTACT)
        self.mj.mj_forward(self.model, self.data)
        self.ctrl = np.zeros(self.model.nu)
        for side in ("left", "right"):  # each arm's gravity torque at its initial pose
            self.ctrl[world.actuator[side]] = self.data.qfrc_bias[world.dof[side]]
        self.rows = np.tile(self.ctrl, (MJ_STEPS, 1))
        self.eng, self._replay = engine_args(world, scenario, engine), replay_steps
        self._world = world  # the engine's views are valid while it lives
        self._replay(self.eng, self.rows[:10])  # compile or load outside the timing
        self.walls: list[float] = []
        self.cpus: list[float] = []
        self.python_walls: list[float] = []
        self.python_cpus: list[float] = []

    def time(self) -> None:
        """Time ``MJ_STEPS`` steps from numba, then the same from a Python loop."""
        c0, w0 = time.process_time(), time.perf_counter()
        self._replay(self.eng, self.rows)
        self.walls.append(time.perf_counter() - w0)
        self.cpus.append(time.process_time() - c0)
        model, data, ctrl, step = self.model, self.data, self.ctrl, self.mj.mj_step
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(MJ_STEPS):
            data.ctrl[:] = ctrl
            step(model, data)
        self.python_walls.append(time.perf_counter() - w0)
        self.python_cpus.append(time.process_time() - c0)

    def summary(self) -> dict[str, Any]:
        """Medians over the rounds, every round's times, and the scene's facts."""
        us = 1e6 / MJ_STEPS
        m = self.model
        return {
            "what": "mj_step, RK4 at the tick's period, contacts off, the paper scene's two arms",
            "mujoco": self.mj.__version__,
            "steps": MJ_STEPS,
            "timestep_s": float(m.opt.timestep),
            "nv": int(m.nv),
            "constraints_after_run": int(self.data.nefc),
            "us_per_step_wall": float(np.median(self.walls)) * us,
            "us_per_step_cpu": float(np.median(self.cpus)) * us,
            "python_us_per_step_wall": float(np.median(self.python_walls)) * us,
            "python_us_per_step_cpu": float(np.median(self.python_cpus)) * us,
            "python_call_overhead_us_cpu": float(
                np.median(np.subtract(self.python_cpus, self.cpus))
            )
            * us,
            "walls_s": self.walls,
            "cpus_s": self.cpus,
            "python_walls_s": self.python_walls,
            "python_cpus_s": self.python_cpus,
        }


def _mujoco_steps(scenario: Scenario) -> MujocoSteps | str:
    """The MuJoCo peer, or why it is missing (the optional extra not installed)."""
    from bimanual.errors import InputError

    try:
        return MujocoSteps(scenario)
    except (ImportError, InputError) as exc:
        return f"missing: {exc}"


_MEMORY_CHILD = """
import json, resource, sys, tempfile
def peak_mb():
    # VmHWM is this process's own peak; ru_maxrss also counts the parent's RSS at the fork
    # (Linux keeps it across exec), so it is only the fallback.
    try:
        with open("/proc/self/status") as f:
            return next(int(l.split()[1]) for l in f if l.startswith("VmHWM")) / 1024.0
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
from bimanual.sim.run import simulate
from bimanual.scenario.loading import load_scenario
d = float(sys.argv[2])
sc = load_scenario(sys.argv[1]).with_overrides({"time.duration_s": d, "operator.duration_s": d})
simulate(sc.with_overrides({"time.duration_s": 0.01}))  # load the compiled code first
rss_before = peak_mb()
# no tracemalloc here: its own bookkeeping would inflate the peak being measured
results = simulate(sc)
with tempfile.TemporaryDirectory() as out:
    results.save(out)
print(json.dumps({
    "duration_s": d, "rows": int(results.data.shape[0]), "outcome": results.outcome,
    "recording_mb": results.data.nbytes / 2**20,
    "rss_before_run_mb": rss_before,
    "peak_rss_mb": peak_mb(),
}))
"""


def _memory() -> dict[str, Any]:
    """Peak memory of a 60 s run with full recording, in a fresh process."""
    out = subprocess.run(
        [sys.executable, "-c", _MEMORY_CHILD, str(SCENARIO), str(MEMORY_DURATION_S)],
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, Any] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main() -> None:
    """Run every case and the peer, print the table, write the JSON."""
    load_start = os.getloadavg()[0]
    paper = load_scenario(SCENARIO)
    realistic = load_scenario(REALISTIC)
    cases = {label: paper.with_controller(c).with_overrides(o) for label, c, o in CASES}
    cases.update({f"{c}, digital": paper.with_controller(c) for c in BASELINES})
    cases.update(
        {label: realistic.with_controller(c).with_overrides(o) for label, c, o in REALISTIC_CASES}
    )
    ours = {label: OurCase(scenario) for label, scenario in cases.items()}
    peer_runs = PeerRuns(paper.with_controller("pd-ff"))
    mj_runs = _mujoco_steps(paper.with_controller("pd-ff"))
    for _ in range(REPEATS):  # interleaved: the machine's drift hits the peers and ours alike
        peer_runs.time()
        if isinstance(mj_runs, MujocoSteps):
            mj_runs.time()
        for case in ours.values():
            case.time()
    peer = peer_runs.summary()
    mj = mj_runs.summary() if isinstance(mj_runs, MujocoSteps) else None
    rows = [case.row(label, peer) | case.mj_ratios(mj) for label, case in ours.items()]
    peer_row = next(r for r in rows if r["case"] == PEER_CASE)
    diff = np.abs(ours[PEER_CASE].distance_error()[1:] - peer_runs.trace)
    peer_row["peer_max_abs_diff_m"] = float(np.max(diff))  # the peer's tick: the traces agree
    pd_ff = rows[0]
    for r in rows:
        if r["case"].removesuffix(", digital") in BASELINES:
            r["vs_pd_ff_cpu"] = r["us_per_tick_cpu"] / pd_ff["us_per_tick_cpu"]
    memory = _memory()

    print(
        f"paper scenario, {paper.n_ticks} ticks at {1 / paper.dt:.0f} Hz; medians of {REPEATS} "
        "interleaved rounds (ratios: per round)"
    )
    head = ("case", "us/tick", "(cpu)", "20 s run", "x real", "vs peer", "vs mj_step(cpu)")
    print(
        f"{head[0]:40s} {head[1]:>8s} {head[2]:>7s} {head[3]:>9s} {head[4]:>7s} {head[5]:>8s} "
        f"{head[6]:>16s}"
    )
    for r in rows:
        vs_mj = "-" if r["vs_mj_step_cpu"] is None else f"{r['vs_mj_step_cpu']:.2f}x"
        print(
            f"{r['case']:40s} {r['us_per_tick_wall']:8.2f} {r['us_per_tick_cpu']:7.2f} "
            f"{r['run_wall_s']:8.3f}s {r['real_time_factor']:7.0f} {r['vs_peer_wall']:7.1f}x "
            f"{vs_mj:>16s}"
        )
    print(
        f"{'peer: Python over Pinocchio, pd-ff':40s} {peer['us_per_tick_wall']:8.1f} "
        f"{peer['us_per_tick_cpu']:7.1f} {peer['us_per_tick_wall'] * paper.n_ticks / 1e6:8.2f}s "
        f"{peer['real_time_factor']:7.1f}"
    )
    _print_mujoco(mj, mj_runs, rows)
    print(
        f"peer vs ours (pd-ff), distance error over {PEER_TICKS} ticks: max |diff| "
        f"{next(r for r in rows if r['case'] == PEER_CASE)['peer_max_abs_diff_m']:.2e} m"
    )
    print(
        f"60 s run, full recording: peak RSS {memory['peak_rss_mb']:.0f} MB "
        f"(before the run {memory['rss_before_run_mb']:.0f} MB), "
        f"recording {memory['recording_mb']:.0f} MB"
    )
    for r in rows:
        if "vs_pd_ff_cpu" in r:
            verdict = "met" if r["vs_pd_ff_cpu"] <= BASELINE_TARGET else "MISSED"
            print(f"{r['case']:40s} {r['vs_pd_ff_cpu']:.2f} x pd-ff's CPU time ({verdict})")
    fuzzy = rows[1]
    met = {
        "fuzzy_20s_wall_s": fuzzy["run_wall_s"] <= TARGETS["fuzzy_20s_wall_s"],
        "real_time_factor": fuzzy["real_time_factor"] >= TARGETS["real_time_factor"],
        "vs_peer": fuzzy["vs_peer_wall"] >= TARGETS["vs_peer"],
        "memory_mb": memory["peak_rss_mb"] <= TARGETS["memory_mb"],
    }
    print(
        "targets (fuzzy centroid, digital): "
        + ", ".join(f"{k} {'met' if v else 'MISSED'}" for k, v in met.items())
    )
    mj_met = _mj_targets_met(rows)
    print(
        "targets vs mj_step (CPU): "
        + ", ".join(
            f"{k} >= {MJ_TARGETS[k][1]}: {'-' if v is None else 'met' if v else 'MISSED'}"
            for k, v in mj_met.items()
        )
    )
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(
        json.dumps(
            {
                "what": "one closed-loop tick of the paper scenario, ours vs Python+Pinocchio",
                "scenario": str(SCENARIO.relative_to(ROOT)),
                "rounds": REPEATS,
                "machine": {
                    "platform": platform.platform(),
                    "processor": platform.processor(),
                    "note": "2 cores, shared and noisy: medians; CPU time beside wall time",
                    "load_average_1min": [load_start, os.getloadavg()[0]],
                },
                "versions": {
                    "python": platform.python_version(),
                    "numba": numba.__version__,
                    "numpy": np.__version__,
                    "pinocchio": pin.__version__,
                    "mujoco": None if mj is None else mj["mujoco"],
                },
                "rows": rows,
                "peer": peer,
                "mujoco_peer": mj if mj is not None else {"missing": mj_runs},
                "memory": memory,
                "targets": TARGETS | {k: v[1] for k, v in MJ_TARGETS.items()},
                "targets_vs_mj_step_cases": {k: v[0] for k, v in MJ_TARGETS.items()},
                "baseline_target_vs_pd_ff_cpu": BASELINE_TARGET,
                "targets_met": met | mj_met,
            },
            indent=2,
        )
        + "\n"
    )


def _mj_targets_met(rows: list[dict[str, Any]]) -> dict[str, bool | None]:
    """Each of :data:`MJ_TARGETS` met (CPU ratio), or ``None`` without MuJoCo."""
    by_case = {r["case"]: r for r in rows}
    met: dict[str, bool | None] = {}
    for key, (case, least) in MJ_TARGETS.items():
        ratio = by_case[case]["vs_mj_step_cpu"]
        met[key] = None if ratio is None else bool(ratio >= least)
    return met


def _print_mujoco(mj: dict[str, Any] | None, runs: MujocoSteps | str, rows: list[Any]) -> None:
    """The MuJoCo peer's line (or why it is missing)."""
    if mj is None:
        print(f"peer: MuJoCo mj_step {runs}")
        return
    print(
        f"{'peer: MuJoCo mj_step (RK4, 1 ms, numba)':40s} {mj['us_per_step_wall']:8.2f} "
        f"{mj['us_per_step_cpu']:7.2f} us a step; from Python {mj['python_us_per_step_cpu']:.2f} "
        f"(cpu; call overhead {mj['python_call_overhead_us_cpu']:+.2f} us); "
        f"constraints after the run: {mj['constraints_after_run']}"
    )


if __name__ == "__main__":
    main()
