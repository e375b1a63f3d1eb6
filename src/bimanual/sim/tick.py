r"""One compiled control tick of the whole bimanual loop, and the loop over many ticks.

A tick of period :math:`\Delta t` (1 ms in the paper scenario) does, in order:

1. **Leader** (left arm): the operator's next target :math:`X_d(t+\Delta t)` (already through
   the device map) drives the leader's IK, the paper's open-loop RK4 form of Eqs. (6)-(9) or the
   closed-loop form; its hand moves from :math:`X^l(t)` to :math:`X^l(t+\Delta t)`.
2. **Follower reference**, Eqs. (16)-(17): :math:`\dot q_d = J_v^f(q^f)^+ \dot X^l` with the
   Jacobian at the *measured* follower joints, integrated from :math:`q^f(0)`; the reference
   acceleration is the low-passed difference of :math:`\dot q_d`.
3. **Ball**, Eqs. (10)-(12): compression and contact force at the tick's start (the measured
   force, as a wrist force/torque sensor would give it).
4. **Controller**, Eq. (15): the registered law sets :math:`K_p, K_d` (fixed, or from the
   fuzzy scheduler of Eqs. 18-23); the feed-forward is
   :math:`M(q_d)\ddot q_d + C(q_d,\dot q_d)\dot q_d + G(q_d)` (one Newton-Euler pass) plus
   :math:`J^T F^f` with :math:`F^f = -f` the force the hand exerts on the ball.
5. **Plant**: ``substeps`` implicit steps of the follower's dynamics, Eq. (14), with the
   contact force recomputed each step (:mod:`bimanual.sim.plant`).
6. **Outcome**: the ball falls (:math:`\Delta \le 0`), breaks, or the state diverges; each
   ends the run with its time recorded.

Everything runs inside :func:`run_ticks` with no Python per tick, for offline batches and for
the paced live loop alike.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit, typeof, types
from numba.experimental import structref

from bimanual.control.registry import LAW_TYPE
from bimanual.ik.clik import ClikParams, clik_step
from bimanual.ik.dls import pinv_velocity_into
from bimanual.ik.paper import pinv_step
from bimanual.robot.dynamics import inverse_dynamics_into, work_size
from bimanual.robot.kinematics import fk_into, jacobian_into
from bimanual.robot.model import ArmModel
from bimanual.sim.plant import STEP_OK, implicit_pd_step, plant_buffers
from bimanual.task import DAMAGED, DROPPED, HELD, Ball, ball_state, compression, contact_force

#: Run status codes, kept in ``TickState.status[0]``.
RUNNING, BALL_DROPPED, BALL_DAMAGED, DIVERGED = 0, 1, 2, 3

#: Leader IK modes.
IK_PAPER, IK_CLIK = 0, 1

#: Recorded signals: (name, width). One row per instant, row 0 the initial state.
SIGNALS: tuple[tuple[str, int], ...] = (
    ("t", 1),
    ("x_cmd", 3),
    ("q_l", 7),
    ("dq_l", 7),
    ("q_f", 7),
    ("dq_f", 7),
    ("q_d", 7),
    ("dq_d", 7),
    ("e", 7),
    ("de", 7),
    ("kp", 7),
    ("kd", 7),
    ("tau", 7),
    ("hand_l", 3),
    ("hand_f", 3),
    ("compression", 1),
    ("contact_force", 1),
    ("force", 3),
    ("distance_error", 1),
    ("ball_state", 1),
)
N_COLUMNS = sum(w for _, w in SIGNALS)


def signal_slices() -> dict[str, slice]:
    """Column slice of every recorded signal in a recording row."""
    out, start = {}, 0
    for name, width in SIGNALS:
        out[name] = slice(start, start + width)
        start += width
    return out


# Column offsets used inside the compiled code (literal so that numba's cache stays valid).
_C_T, _C_X, _C_QL, _C_DQL, _C_QF, _C_DQF, _C_QD, _C_DQD = 0, 1, 4, 11, 18, 25, 32, 39
_C_E, _C_DE, _C_KP, _C_KD, _C_TAU, _C_HL, _C_HF = 46, 53, 60, 67, 74, 81, 84
_C_DELTA, _C_FMAG, _C_F, _C_DERR, _C_BALL = 87, 88, 89, 92, 93


class TickParams(NamedTuple):
    """Everything constant over a run, as numba-passable values (SI units)."""

    leader: ArmModel
    follower: ArmModel
    ball: Ball
    dt: float  # control period [s]
    substeps: int  # plant steps per control period
    ik_mode: int  # IK_PAPER or IK_CLIK
    clik: ClikParams  # CLIK gains, damping and limits (IK_CLIK only)
    pinv_damping_max: float  # follower reference: DLS damping cap (0 = exact pseudo-inverse)
    pinv_sigma_threshold: float  # follower reference: singular value where damping starts [m]
    accel_alpha: float  # reference-acceleration low-pass coefficient, in (0, 1]
    max_joint_speed: float  # |dq| beyond this is a runaway [rad/s]
    distance0: float  # initial hand distance p [m]
    tau_max: np.ndarray  # follower torque limits [N m]
    law_params: np.ndarray  # the controller's packed parameters


class TickState(NamedTuple):
    """The loop's state, mutated in place by :func:`run_ticks`."""

    q_l: np.ndarray  # leader joints [rad]
    q_f: np.ndarray  # follower joints [rad]
    dq_f: np.ndarray  # follower joint velocities [rad/s]
    q_d: np.ndarray  # follower reference [rad]
    dq_d: np.ndarray  # follower reference velocity [rad/s]
    ddq_d: np.ndarray  # follower reference acceleration, low-passed [rad/s^2]
    hand_l: np.ndarray  # leader hand [m]
    hand_f: np.ndarray  # follower hand [m]
    memory: np.ndarray  # the controller law's state
    status: np.ndarray  # int64 (2,): run status, ticks done


class _Scratch(NamedTuple):
    """Per-call scratch arrays."""

    T: np.ndarray
    J: np.ndarray
    J_l: np.ndarray
    q_tmp: np.ndarray
    dq_l: np.ndarray
    v_l: np.ndarray
    dq_new: np.ndarray
    e: np.ndarray
    de: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    tau_x: np.ndarray
    tau_ff: np.ndarray
    tau: np.ndarray
    q_ref: np.ndarray
    force: np.ndarray
    hand_sub: np.ndarray
    hand_l0: np.ndarray
    zero3: np.ndarray
    work: np.ndarray


@njit(cache=True)
def _scratch(work_n: int) -> _Scratch:
    return _Scratch(
        np.empty((4, 4)),
        np.empty((6, 7)),
        np.empty((6, 7)),
        np.empty(7),
        np.empty(7),
        np.empty(3),
        np.empty(7),
        np.empty(7),
        np.empty(7),
        np.empty(7),
        np.empty(7),
        np.empty(7),
        np.empty(7),
        np.zeros(7),
        np.empty(7),
        np.zeros(3),
        np.empty(3),
        np.empty(3),
        np.zeros(3),
        np.empty(work_n),
    )


@njit(cache=True)
def _hand_into(model, q, T, out):
    fk_into(model, q, T)
    out[0], out[1], out[2] = T[0, 3], T[1, 3], T[2, 3]


@njit(cache=True)
def _follower_contact(p, st, hand_leader, v_leader, s):
    """Contact force on the follower's hand at its current state; returns its magnitude."""
    _hand_into(p.follower, st.q_f, s.T, st.hand_f)
    jacobian_into(p.follower, st.q_f, s.J)
    rate = 0.0  # dDelta/dt = -n . (v_f - v_l)
    dist = 0.0
    for i in range(3):
        dist += (st.hand_f[i] - hand_leader[i]) ** 2
    dist = np.sqrt(dist)
    if dist > 0.0:
        for i in range(3):
            v_f = 0.0
            for j in range(7):
                v_f += s.J[i, j] * st.dq_f[j]
            rate -= (st.hand_f[i] - hand_leader[i]) / dist * (v_f - v_leader[i])
    return contact_force(p.ball, hand_leader, st.hand_f, rate, s.force)


@njit(cache=True)
def _record(rec, k, t, x_cmd, st, s, f_mag, distance0, ball):
    row = rec[k]
    row[_C_T] = t
    for i in range(3):
        row[_C_X + i] = x_cmd[i]
        row[_C_HL + i] = st.hand_l[i]
        row[_C_HF + i] = st.hand_f[i]
        row[_C_F + i] = s.force[i]
    for i in range(7):
        row[_C_QL + i] = st.q_l[i]
        row[_C_DQL + i] = s.dq_l[i]
        row[_C_QF + i] = st.q_f[i]
        row[_C_DQF + i] = st.dq_f[i]
        row[_C_QD + i] = st.q_d[i]
        row[_C_DQD + i] = st.dq_d[i]
        row[_C_E + i] = st.q_d[i] - st.q_f[i]
        row[_C_DE + i] = st.dq_d[i] - st.dq_f[i]
        row[_C_KP + i] = s.kp[i]
        row[_C_KD + i] = s.kd[i]
        row[_C_TAU + i] = s.tau[i]
    delta = compression(ball, st.hand_l, st.hand_f)
    row[_C_DELTA] = delta
    row[_C_FMAG] = f_mag
    row[_C_DERR] = (2.0 * ball.radius - delta) - distance0
    row[_C_BALL] = ball_state(ball, delta)


@njit(cache=True)
def _leader_step(p, st, x_prev, x_next, s):
    """Advance the leader's joints toward ``x_next``; fills ``s.dq_l`` and ``s.v_l``."""
    for i in range(3):
        s.v_l[i] = (x_next[i] - x_prev[i]) / p.dt
    for i in range(7):
        s.q_tmp[i] = st.q_l[i]
    if p.ik_mode == IK_CLIK:
        clik_step(p.leader, st.q_l, x_next, s.v_l, p.dt, p.clik, st.q_l)
    else:
        pinv_step(p.leader, st.q_l, s.v_l, p.dt, st.q_l)
    for i in range(7):
        s.dq_l[i] = (st.q_l[i] - s.q_tmp[i]) / p.dt
    for i in range(3):
        s.hand_l0[i] = st.hand_l[i]  # the leader's hand at the tick's start
    _hand_into(p.leader, st.q_l, s.T, st.hand_l)
    for i in range(3):
        s.v_l[i] = (st.hand_l[i] - s.hand_l0[i]) / p.dt


@njit(cache=True)
def _reference_step(p, st, s):
    """Eqs. (16)-(17): integrate the follower reference with J at the measured joints."""
    jacobian_into(p.follower, st.q_f, s.J)
    pinv_velocity_into(s.J[:3, :], s.v_l, p.pinv_damping_max, p.pinv_sigma_threshold, s.dq_new)
    a = p.accel_alpha
    for i in range(7):
        raw = (s.dq_new[i] - st.dq_d[i]) / p.dt
        st.ddq_d[i] += a * (raw - st.ddq_d[i])
        s.q_ref[i] = st.q_d[i]  # reference at the tick's start, for interpolation
        st.dq_d[i] = s.dq_new[i]
        st.q_d[i] += p.dt * s.dq_new[i]


@njit(cache=True)
def _feedforward(p, st, s, law):
    """Controller gains from the law, and the feed-forward torque of Eq. (15) into tau_ff."""
    for i in range(7):
        s.e[i] = st.q_d[i] - st.q_f[i]
        s.de[i] = st.dq_d[i] - st.dq_f[i]
    law(p.law_params, st.memory, s.e, s.de, p.dt, s.kp, s.kd, s.tau_x)
    inverse_dynamics_into(p.follower, st.q_d, st.dq_d, st.ddq_d, s.zero3, s.work, s.tau_ff)
    # J^T F^f with F^f = -f: cancel the measured ball force (s.force, s.J from the last contact)
    for j in range(7):
        comp = 0.0
        for i in range(3):
            comp -= s.J[i, j] * s.force[i]
        s.tau_ff[j] += comp + s.tau_x[j]


@njit(cache=True)
def _diverged(p, st):
    for i in range(7):
        if not (np.isfinite(st.q_f[i]) and np.isfinite(st.q_l[i])):
            return True
        if not abs(st.dq_f[i]) <= p.max_joint_speed:
            return True
    return False


@structref.register
class LoopType(types.StructRef):
    """numba type of :class:`Loop`."""

    def preprocess_fields(self, fields: Any) -> Any:
        """Store fields by their non-literal types."""
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class Loop(structref.StructRefProxy):
    """One run's parameters, state and scratch space, held on the compiled side.

    Passing this handle into compiled code costs a pointer, where unpacking the ~50 arrays
    of the parameters and state would cost ~100 us a call: that is what lets the live
    session call the loop once per 1 ms tick.
    """


_FIELDS = ("params", "law", "state", "scratch", "buffers")
structref.define_proxy(Loop, LoopType, list(_FIELDS))


_new_struct: Any = structref.new  # typed Any: mypy cannot see numba's intrinsic signature


def _loop_builder(arg_types: tuple[Any, ...]) -> Any:
    """A compiled constructor of the :class:`Loop` type with these field types."""
    loop_type = LoopType(list(zip(_FIELDS, arg_types, strict=True)))

    @njit(loop_type(*arg_types))
    def build(params, law, state, scratch, buffers):
        loop = _new_struct(loop_type)
        loop.params = params
        loop.law = law
        loop.state = state
        loop.scratch = scratch
        loop.buffers = buffers
        return loop

    return build


_BUILDERS: dict[Any, Any] = {}


def make_loop(params: TickParams, law: Any, state: TickState) -> Loop:
    """A :class:`Loop` holding ``params``, the controller ``law`` and ``state`` (shared).

    The law is stored as a typed function pointer (``LAW_TYPE``), so the compiled loop does
    not depend on which controller it is and keeps one on-disk cache entry for all of them.
    """
    scratch, buffers = _scratch(work_size()), plant_buffers(7)
    arg_types = (typeof(params), LAW_TYPE, typeof(state), typeof(scratch), typeof(buffers))
    if arg_types not in _BUILDERS:
        _BUILDERS[arg_types] = _loop_builder(arg_types)
    loop: Loop = _BUILDERS[arg_types](params, law, state, scratch, buffers)
    return loop


@njit(cache=True)
def run_ticks(loop, targets, rec, n):
    """Run ``n`` ticks: tick ``j`` moves the leader from ``targets[j]`` to ``targets[j+1]``.

    Row ``j+1`` of ``rec`` receives the state after tick ``j``; time is counted from the
    run's start (``st.status[1]`` ticks done so far), so a live session can call this chunk
    after chunk. Stops early at the first terminal event (status in ``st.status[0]``).
    Returns the number of ticks run.
    """
    p, law, st, s, buf = loop.params, loop.law, loop.state, loop.scratch, loop.buffers
    h = p.dt / p.substeps
    f_mag = _follower_contact(p, st, st.hand_l, s.zero3, s)
    for j in range(n):
        if st.status[0] != RUNNING:
            return j
        _leader_step(p, st, targets[j], targets[j + 1], s)
        _reference_step(p, st, s)
        _feedforward(p, st, s, law)
        for m in range(p.substeps):
            c = (m + 1.0) / p.substeps
            for i in range(3):
                s.hand_sub[i] = s.hand_l0[i] + (m / p.substeps) * (st.hand_l[i] - s.hand_l0[i])
            for i in range(7):
                s.q_tmp[i] = s.q_ref[i] + c * (st.q_d[i] - s.q_ref[i])
            f_mag = _follower_contact(p, st, s.hand_sub, s.v_l, s)
            code = implicit_pd_step(
                p.follower, st.q_f, st.dq_f, h, s.tau_ff, s.kp, s.kd, s.q_tmp, st.dq_d,
                s.force, p.tau_max, buf, s.tau,
            )  # fmt: skip
            if code != STEP_OK:
                st.status[0] = DIVERGED
                break
        f_mag = _follower_contact(p, st, st.hand_l, s.v_l, s)
        st.status[1] += 1
        _record(rec, j + 1, st.status[1] * p.dt, targets[j + 1], st, s, f_mag, p.distance0, p.ball)
        if st.status[0] == RUNNING and _diverged(p, st):
            st.status[0] = DIVERGED
        if st.status[0] == RUNNING:
            state = ball_state(p.ball, compression(p.ball, st.hand_l, st.hand_f))
            if state == DROPPED:
                st.status[0] = BALL_DROPPED
            elif state == DAMAGED:
                st.status[0] = BALL_DAMAGED
    return n


@njit(cache=True)
def record_initial(p, st, x0, rec):
    """Row 0 of ``rec``: the initial state, before any tick."""
    s = _scratch(work_size())
    f_mag = _follower_contact(p, st, st.hand_l, s.zero3, s)
    _record(rec, 0, 0.0, x0, st, s, f_mag, p.distance0, p.ball)
    return HELD


__all__ = [
    "BALL_DAMAGED",
    "BALL_DROPPED",
    "DIVERGED",
    "IK_CLIK",
    "IK_PAPER",
    "N_COLUMNS",
    "RUNNING",
    "SIGNALS",
    "Loop",
    "TickParams",
    "TickState",
    "make_loop",
    "record_initial",
    "run_ticks",
    "signal_slices",
]
