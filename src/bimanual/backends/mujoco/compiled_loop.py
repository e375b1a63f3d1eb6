r"""The closed loop in MuJoCo, compiled: measurement, controller, servo, checks and recording.

One tick (:mod:`bimanual.backends.mujoco.closed_loop` lists its steps) runs here in numba
around MuJoCo's own C functions (:mod:`bimanual.backends.mujoco.native`), with no Python call
per tick:

1. the controller: :func:`bimanual.tick.step.controller_fields`, the analytic tick's compiled
   kernels, on the measured follower state, force and leader hand written into its handle;
2. the leader servo (:class:`~bimanual.backends.mujoco.controllers.LeaderServo`'s law):
   the leader model's Newton-Euler torque on the command, less :math:`J^T f^l`, plus PD;
3. the torques into ``ctrl``, ``substeps`` calls of ``mj_step``, each after the follower's
   motor friction at the step's velocity into ``qfrc_applied`` when the scenario has it
   (:mod:`bimanual.backends.mujoco.drives`; the rotors are tendons of the world);
4. the measurement: the palms' contacts of the last engine step (``mj_contactForce`` for
   each contact of the ball on a palm, rotated by its frame into the world), then the
   position and velocity stages of the forward pass at the new state (``mj_fwdPosition``,
   ``mj_fwdVelocity``), the joints and the hands' sites;
5. the run's status and the recording of its row.

The arithmetic is :mod:`bimanual.backends.mujoco.python_loop`'s (numpy's) operation for
operation, in the same order, so the two loops record the same numbers
(``tests/mujoco/test_mujoco_compiled_loop.py``).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from bimanual._jit import compiled, inline_kernel, internal_kernel
from bimanual.backends.mujoco.controllers import EngineController, LeaderServo, servo_feedback
from bimanual.backends.mujoco.drives import apply_friction, plant_friction
from bimanual.backends.mujoco.native import (
    MAX_CONTACTS,
    call_contact_force,
    call_forward_skip,
    call_model_data,
    data_layout,
    data_views,
    function_address,
)
from bimanual.backends.mujoco.results import ENGINE_SIGNALS, engine_columns
from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.backends.mujoco.world import World, build_world
from bimanual.ball import DAMAGED, DROPPED, HELD
from bimanual.robot.dynamics import rnea
from bimanual.robot.kinematics import jacobian, link_trig
from bimanual.scenario.loading import PALM_NORMAL_SIGN, Scenario
from bimanual.tick.step import (
    BALL_DAMAGED,
    BALL_DROPPED,
    DIVERGED,
    N_COLUMNS,
    RUNNING,
    controller_fields,
    signal_slices,
)

_C = signal_slices()
_E = engine_columns()
# first columns of the recorded signals (compile-time constants of the kernels)
T_, X_CMD, Q_L, DQ_L = _C["t"].start, _C["x_cmd"].start, _C["q_l"].start, _C["dq_l"].start
Q_F, DQ_F, Q_D, DQ_D = _C["q_f"].start, _C["dq_f"].start, _C["q_d"].start, _C["dq_d"].start
E_, DE, KP, KD, TAU = _C["e"].start, _C["de"].start, _C["kp"].start, _C["kd"].start, _C["tau"].start
HAND_L, HAND_F, COMPRESSION = _C["hand_l"].start, _C["hand_f"].start, _C["compression"].start
CONTACT_FORCE, FORCE = _C["contact_force"].start, _C["force"].start
DISTANCE_ERROR, BALL_STATE = _C["distance_error"].start, _C["ball_state"].start
TILT_L, TILT_F = _C["palm_tilt_l"].start, _C["palm_tilt_f"].start
TAU_CMD, TAU_FB = _C["tau_cmd"].start, _C["tau_fb"].start
TAU_EST, Q_MEAS, Q_SEEN = _C["tau_est"].start, _C["q_meas"].start, _C["q_seen"].start
FORCE_MEAS = _C["force_meas"].start
BALL, PEN_L, PEN_F, SQUEEZE = (
    _E["ball"].start,
    _E["penetration_l"].start,
    _E["penetration_f"].start,
    _E["squeeze"].start,
)
NORMAL_L, NORMAL_F = _E["normal_force_l"].start, _E["normal_force_f"].start
FRICTION_L, FRICTION_F = _E["friction_force_l"].start, _E["friction_force_f"].start
TAU_L, Q_C = _E["tau_l"].start, _E["q_c"].start

#: Slots of :attr:`EngineArgs.ints`.
I_SITE_L, I_SITE_F, I_PALM_L, I_PALM_F, I_BALL, I_SUBSTEPS = range(6)
I_DIST, I_FRAME, I_GEOM = 6, 7, 8  # mjContact offsets in float64 / int32 words
I_EULER = 9  # 1: the integrator is Euler (the first step reuses the measuring pass)
#: Slots of :attr:`EngineArgs.reals`.
R_RADIUS, R_DAMAGE, R_DISTANCE0, R_SPEED, R_LOSS_S, R_DT = range(6)
R_SIGN_L, R_SIGN_F, R_ALPHA = 6, 7, 8
#: Slots of :attr:`EngineArgs.calls` (function and struct addresses).
F_STEP, F_FORWARD, F_CONTACT_FORCE, P_MODEL, P_DATA = range(5)
F_CHECK_POS, F_CHECK_VEL, F_FORWARD_SKIP, F_CHECK_ACC, F_EULER = range(5, 10)
F_FWD_POSITION, F_FWD_VELOCITY = 10, 11
#: The C functions of the ``calls`` slots, in order (then the model's and data's addresses).
FUNCTIONS = ("mj_step", "mj_forward", "mj_contactForce")
STEP_PARTS = ("mj_checkPos", "mj_checkVel", "mj_forwardSkip", "mj_checkAcc", "mj_Euler")
MEASURE_PARTS = ("mj_fwdPosition", "mj_fwdVelocity")
#: ``mjSTAGE_VEL``: mj_forwardSkip from the acceleration stage on.
STAGE_VEL = 2


class EngineArgs(NamedTuple):
    """Everything the compiled tick reads and writes besides the controller's handle.

    The mjData arrays are the bindings' own views (written in place); ``ncon``,
    ``contact_f``, ``contact_i`` and ``warnings`` are :class:`~bimanual.backends.mujoco.
    native.DataViews`'; the rest is this run's: indices, constants, the servo's gains and
    state, the leader model, and the run's status ``[status, lost ticks as time]``.
    """

    calls: np.ndarray  # int64 (12,): F_* and P_* slots
    ints: np.ndarray  # int64: I_* slots
    reals: np.ndarray  # float64: R_* slots
    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    site_xpos: np.ndarray
    site_xmat: np.ndarray
    xpos: np.ndarray
    qpos_l: np.ndarray
    qpos_f: np.ndarray
    dof_l: np.ndarray
    dof_f: np.ndarray
    act_l: np.ndarray
    act_f: np.ndarray
    root_r: np.ndarray  # (3, 3): root frame in the world
    root_p: np.ndarray  # (3,)
    ncon: np.ndarray
    contact_f: np.ndarray
    contact_i: np.ndarray
    warnings: np.ndarray
    bad_warnings: np.ndarray
    warnings0: np.ndarray  # the bad warnings' counts at the run's start
    kp: np.ndarray  # the leader servo's gain matrices (7, 7) and torque limit (7,)
    kd: np.ndarray
    limit: np.ndarray
    feedback: np.ndarray  # (7,) scratch: the servo's feedback torque
    dq_c: np.ndarray  # the servo's state: the command's rate, its filtered derivative
    ddq_c: np.ndarray
    leader: Any  # ArmModel of the leader
    leader_data: Any  # ArmData scratch
    zero3: np.ndarray
    T: np.ndarray  # (3, 4) scratch
    J: np.ndarray  # (6, 7) scratch
    hand_l: np.ndarray  # (3,) the measured leader hand, C-contiguous for controller_step
    force_l: np.ndarray  # (3,) the ball's measured force on the leader's palm
    palm: np.ndarray  # (2, 3) scratch: force and friction on one palm
    result: np.ndarray  # (6,) mj_contactForce's output
    toward: np.ndarray  # (3,) scratch: the unit vector from the leader's hand to the follower's
    q: np.ndarray  # (7,) scratch: the leader's measured joints
    tau_l: np.ndarray  # (7,) the leader servo's torque
    state: np.ndarray  # float64 (2,): [status, seconds without both contacts]
    qfrc_applied: np.ndarray  # mjData's applied joint forces: the follower's motor friction
    friction: Any  # Friction of the follower's motors (drives.plant_friction)
    fric_v: np.ndarray  # (7,) scratch: the follower's velocity at an engine step
    fric_tau: np.ndarray  # (7,) scratch: its friction torque


@inline_kernel
def _to_root(eng, p, out, off):
    """``R^T (p - p_root)`` into ``out[off:off+3]`` (numpy's ``R.T @ v`` order)."""
    R, p0 = eng.root_r, eng.root_p
    v0, v1, v2 = p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]
    for i in range(3):
        out[off + i] = R[0, i] * v0 + R[1, i] * v1 + R[2, i] * v2


@inline_kernel
def _palm(eng, palm, row, ex, normal_col, friction_col, pen_col, force_to, force_col):
    """The ball's contacts on geom ``palm`` (:func:`~bimanual.backends.mujoco.contact.
    palm_contacts`): force (root frame) into ``force_to[force_col:]``, the normal sum,
    friction magnitude and deepest penetration into ``ex``; returns the contact count."""
    n = min(eng.ncon[0], eng.contact_f.shape[0])  # more ends the run (engine_ticks)
    cf, ci, ints, calls, res = eng.contact_f, eng.contact_i, eng.ints, eng.calls, eng.result
    on = eng.palm
    for r in range(2):
        for c in range(3):
            on[r, c] = 0.0
    normal, deepest, count = 0.0, -np.inf, 0
    for c in range(n):
        g0, g1 = ci[c, ints[I_GEOM]], ci[c, ints[I_GEOM] + 1]
        sign = 1.0 if g1 == palm else (-1.0 if g0 == palm else 0.0)
        if sign == 0.0:
            continue
        call_contact_force(calls[F_CONTACT_FORCE], calls[P_MODEL], calls[P_DATA], c, res)
        f = ints[I_FRAME]
        for j in range(3):
            on[0, j] += (
                sign * cf[c, f + j] * res[0]
                + sign * cf[c, f + 3 + j] * res[1]
                + sign * cf[c, f + 6 + j] * res[2]
            )
            on[1, j] += sign * cf[c, f + 3 + j] * res[1] + sign * cf[c, f + 6 + j] * res[2]
        normal += res[0]
        depth = -cf[c, ints[I_DIST]]
        if depth > deepest:
            deepest = depth
        count += 1
    if count > 0:
        _rotate_to_root(eng, on, force_to, force_col)
        ex[normal_col] = normal
        ex[friction_col] = math.sqrt(
            on[1, 0] * on[1, 0] + on[1, 1] * on[1, 1] + on[1, 2] * on[1, 2]
        )
        ex[pen_col] = max(deepest, 0.0)
    else:
        for j in range(3):
            force_to[force_col + j] = 0.0
        ex[normal_col] = 0.0
        ex[friction_col] = 0.0
        ex[pen_col] = 0.0
    return count


@inline_kernel
def _rotate_to_root(eng, on, out, off):
    """``R^T on[0]`` into ``out[off:off+3]``."""
    R = eng.root_r
    for i in range(3):
        out[off + i] = R[0, i] * on[0, 0] + R[1, i] * on[0, 1] + R[2, i] * on[0, 2]


@inline_kernel
def _tilt(eng, site, sign, toward):
    """Angle [rad] of the palm normal ``sign`` z (root frame) of ``site`` off ``toward``."""
    R, m = eng.root_r, eng.site_xmat[site]
    dot = 0.0
    for r in range(3):  # row r of the root-frame rotation's third column
        z = R[0, r] * m[2] + R[1, r] * m[5] + R[2, r] * m[8]
        dot += sign * z * toward[r]
    return np.arccos(min(max(dot, -1.0), 1.0))


@inline_kernel
def _measure(eng, row, ex):
    r"""Row ``row``/``ex``'s measured columns; returns True if the ball touches both palms.

    The palms' contacts and forces are those of the last forward pass MuJoCo ran, the
    engine step's (for Euler's integrator, at the state one engine step before this one,
    under the tick's torques): the constraint forces that acted on the ball over that step.
    Then the position and velocity stages of the forward pass (``mj_fwdPosition``,
    ``mj_fwdVelocity``) at the current state give the joints and the hands' frames, and are
    what the next tick's first engine step reuses (:func:`_plant`). The acceleration
    stage, the constraint solve, is left to that step: solved here as well, under the
    tick's old torques, it cost ~3.6 us a tick for a force that no step applies.
    """
    calls, ints, reals = eng.calls, eng.ints, eng.reals
    n_l = _palm(eng, ints[I_PALM_L], row, ex, NORMAL_L, FRICTION_L, PEN_L, eng.force_l, 0)
    n_f = _palm(eng, ints[I_PALM_F], row, ex, NORMAL_F, FRICTION_F, PEN_F, row, FORCE)
    call_model_data(calls[F_FWD_POSITION], calls[P_MODEL], calls[P_DATA])
    call_model_data(calls[F_FWD_VELOCITY], calls[P_MODEL], calls[P_DATA])
    for i in range(7):
        row[Q_L + i] = eng.qpos[eng.qpos_l[i]]
        row[DQ_L + i] = eng.qvel[eng.dof_l[i]]
        row[Q_F + i] = eng.qpos[eng.qpos_f[i]]
        row[DQ_F + i] = eng.qvel[eng.dof_f[i]]
    _to_root(eng, eng.site_xpos[ints[I_SITE_L]], row, HAND_L)
    _to_root(eng, eng.site_xpos[ints[I_SITE_F]], row, HAND_F)
    _to_root(eng, eng.xpos[ints[I_BALL]], ex, BALL)
    between = eng.toward
    for i in range(3):
        eng.hand_l[i] = row[HAND_L + i]
        between[i] = row[HAND_F + i] - row[HAND_L + i]
    distance = math.sqrt(
        between[0] * between[0] + between[1] * between[1] + between[2] * between[2]
    )
    if distance > 0.0:
        for i in range(3):
            between[i] = between[i] / distance
    else:
        between[:] = 0.0
    squeeze = ex[PEN_L] + ex[PEN_F]
    touching = n_l > 0 and n_f > 0
    row[COMPRESSION] = 2.0 * reals[R_RADIUS] - distance
    row[CONTACT_FORCE] = ex[NORMAL_F]
    row[DISTANCE_ERROR] = distance - reals[R_DISTANCE0]
    state = DAMAGED if squeeze > reals[R_DAMAGE] else HELD
    row[BALL_STATE] = state if touching else DROPPED
    row[TILT_L] = _tilt(eng, ints[I_SITE_L], reals[R_SIGN_L], between)
    row[TILT_F] = _tilt(eng, ints[I_SITE_F], -reals[R_SIGN_F], between)
    ex[SQUEEZE] = squeeze
    return touching


@inline_kernel
def _servo(eng, q_c, dq_cmd, row):
    """The leader servo's torque (:meth:`LeaderServo.torque`) toward ``q_c``, ``dq_cmd``,
    at the joints measured in ``row``, into ``eng.tau_l``."""
    alpha, dt = eng.reals[R_ALPHA], eng.reals[R_DT]
    dq_c, ddq_c, out = eng.dq_c, eng.ddq_c, eng.tau_l
    for i in range(7):
        ddq_c[i] += alpha * ((dq_cmd[i] - dq_c[i]) / dt - ddq_c[i])
        dq_c[i] = dq_cmd[i]
    link_trig(eng.leader, eng.leader_data, q_c)
    rnea(eng.leader, eng.leader_data, dq_c, ddq_c, eng.zero3, out)
    q = eng.q
    for i in range(7):
        q[i] = row[Q_L + i]
    jacobian(eng.leader, q, eng.T, eng.J)
    J, f, fb = eng.J, eng.force_l, eng.feedback
    servo_feedback(eng.kp, eng.kd, q_c, q, dq_c, row[DQ_L : DQ_L + 7], fb)
    for i in range(7):
        out[i] -= J[0, i] * f[0] + J[1, i] * f[1] + J[2, i] * f[2]
        out[i] += fb[i]
        lim = eng.limit[i]
        out[i] = min(max(out[i], -lim), lim) if out[i] == out[i] else out[i]


@inline_kernel
def _status(eng, row, ex):
    """The run's status after a tick (closed_loop's step 5), with MuJoCo's bad-state
    warnings (it resets the data on them) as a divergence."""
    speed = eng.reals[R_SPEED]
    if _warned(eng):
        return DIVERGED
    fine = True
    fastest_f, fastest_l = 0.0, 0.0
    for i in range(7):
        for v in (row[Q_L + i], row[Q_F + i], row[DQ_L + i], row[DQ_F + i]):
            fine = fine and np.isfinite(v)
        fastest_f = max(fastest_f, abs(row[DQ_F + i]))
        fastest_l = max(fastest_l, abs(row[DQ_L + i]))
    for i in range(3):
        fine = fine and np.isfinite(ex[BALL + i])
    if not fine or fastest_f > speed or fastest_l > speed:
        return DIVERGED
    if ex[SQUEEZE] > eng.reals[R_DAMAGE]:
        return BALL_DAMAGED
    if eng.state[1] >= eng.reals[R_LOSS_S]:
        return BALL_DROPPED
    return RUNNING


@inline_kernel
def _warned(eng):
    """True if MuJoCo raised a bad-state warning since the run's start."""
    for w in range(eng.bad_warnings.shape[0]):
        if eng.warnings[eng.bad_warnings[w]] != eng.warnings0[w]:
            return True
    return False


@inline_kernel
def _plant(eng):
    r"""``substeps`` engine steps with the torques in ``ctrl``.

    With Euler's integrator the first is ``mj_step``'s own sequence (``mj_checkPos``,
    ``mj_checkVel``, the forward pass, ``mj_checkAcc``, ``mj_Euler``) with the forward pass
    from the acceleration stage on (``mj_forwardSkip``): its position and velocity stages,
    functions of ``qpos`` and ``qvel`` alone, are what the tick's measuring pass
    (:func:`_measure`) computed at this same state. The step's result is the same to the bit
    (the loop's equivalence test), for one forward pass fewer a tick. If the checks found a
    bad state (MuJoCo then resets the data), the whole forward pass runs, as in ``mj_step``.
    """
    c = eng.calls
    m, d = c[P_MODEL], c[P_DATA]
    first = 0
    if eng.ints[I_EULER] == 1:
        _drives(eng)
        call_model_data(c[F_CHECK_POS], m, d)
        call_model_data(c[F_CHECK_VEL], m, d)
        if _warned(eng):  # MuJoCo reset the data: nothing of the measuring pass holds
            call_model_data(c[F_FORWARD], m, d)
        else:
            call_forward_skip(c[F_FORWARD_SKIP], m, d, STAGE_VEL)
        call_model_data(c[F_CHECK_ACC], m, d)
        call_model_data(c[F_EULER], m, d)
        first = 1
    for _ in range(first, eng.ints[I_SUBSTEPS]):
        _drives(eng)
        call_model_data(c[F_STEP], m, d)


@inline_kernel
def _drives(eng):
    """The follower's motor friction at the current velocity into ``qfrc_applied``
    (:func:`~bimanual.backends.mujoco.drives.apply_friction`), if the scenario has it."""
    if eng.friction.enabled:
        apply_friction(
            eng.friction, eng.qvel, eng.dof_f, eng.qfrc_applied, eng.fric_v, eng.fric_tau
        )


@inline_kernel
def _sensed(st, now):
    """Row ``now``'s sensed columns: what the tick's sensors just read of its state (the
    analytic tick's row ``k`` has its sensors' reading of its state ``k`` too)."""
    for i in range(7):
        now[TAU_EST + i] = st.tau_est[i]
        now[Q_MEAS + i] = st.q_meas[i]
    for i in range(3):
        now[FORCE_MEAS + i] = st.force_meas[i]


@inline_kernel
def _tick(p, law, st, s, buf, eng, targets, rec, extra, j):
    """Tick ``j``: the leader from ``targets[j]`` to ``targets[j + 1]``, then the plant;
    writes row ``j + 1`` (``p`` ... ``buf``: the controller handle's fields)."""
    now = rec[j]
    for i in range(7):
        st.q_f[i] = now[Q_F + i]
        st.dq_f[i] = now[DQ_F + i]
    for i in range(3):
        buf.force[i] = now[FORCE + i]
    controller_fields(p, law, st, s, buf, targets[j], targets[j + 1], eng.hand_l)
    _sensed(st, now)
    _servo(eng, st.q_l, s.dq_l, now)
    tau_l = eng.tau_l
    for i in range(7):
        eng.ctrl[eng.act_l[i]] = tau_l[i]
        eng.ctrl[eng.act_f[i]] = s.tau[i]
    _plant(eng)
    row, ex = rec[j + 1], extra[j + 1]
    touching = _measure(eng, row, ex)
    eng.state[1] = 0.0 if touching else eng.state[1] + eng.reals[R_DT]
    row[T_] = (j + 1) * eng.reals[R_DT]
    for i in range(3):
        row[X_CMD + i] = targets[j + 1, i]
    for i in range(7):
        row[Q_D + i] = st.q_d[i]
        row[DQ_D + i] = st.dq_d[i]
        row[E_ + i] = st.q_d[i] - row[Q_F + i]
        row[DE + i] = st.dq_d[i] - row[DQ_F + i]
        row[KP + i] = s.kp[i]
        row[KD + i] = s.kd[i]
        row[TAU + i] = s.tau[i]
        row[TAU_CMD + i] = st.tau_cmd[i]
        row[TAU_FB + i] = st.tau_fb[i]
        row[Q_SEEN + i] = s.view_q[i]
        ex[TAU_L + i] = tau_l[i]
        ex[Q_C + i] = st.q_l[i]
    eng.state[0] = _status(eng, row, ex)


@compiled
def engine_ticks(loop, eng, targets, rec, extra, j0, n):
    """Run ticks ``j0 .. j0 + n - 1`` (fewer if the run ends); return how many ran.

    Returns -1 if MuJoCo reported more contacts than :data:`~bimanual.backends.mujoco.
    native.MAX_CONTACTS` (the run cannot be read). The ticks run in :func:`_engine_loop`,
    compiled without numba's reference counting: with it, each tick's reads of ``eng``'s
    and the handle's arrays paid an atomic increment and decrement each.
    """
    p, law, st, s, buf = loop.params, loop.law, loop.state, loop.scratch, loop.buffers
    return _engine_loop(p, law, st, s, buf, eng, targets, rec, extra, j0, n)


@internal_kernel
def _engine_loop(p, law, st, s, buf, eng, targets, rec, extra, j0, n):
    """:func:`engine_ticks`' loop (``p`` ... ``buf``: the controller handle's fields)."""
    for j in range(j0, j0 + n):
        _tick(p, law, st, s, buf, eng, targets, rec, extra, j)
        if eng.ncon[0] > eng.contact_f.shape[0]:
            return -1
        if eng.state[0] != RUNNING:
            return j + 1 - j0
    return n


@compiled
def engine_start(eng, targets, rec, extra, q_d, dq_d):
    """Row 0: the measured initial state, the first target and the initial reference.

    No engine step has run yet, so a whole forward pass gives the initial contacts.
    """
    row, ex = rec[0], extra[0]
    c = eng.calls
    call_model_data(c[F_FORWARD], c[P_MODEL], c[P_DATA])
    _measure(eng, row, ex)
    for i in range(3):
        row[X_CMD + i] = targets[0, i]
    for i in range(7):
        row[Q_D + i] = q_d[i]
        row[DQ_D + i] = dq_d[i]


@compiled
def replay_steps(eng, ctrl):
    """The engine alone: for each row of ``ctrl`` (a tick's torques, by actuator id), that
    row into ``data.ctrl`` and ``substeps`` calls of ``mj_step`` (the benchmark's compiled
    baseline, ``benchmarks/mujoco_loop.py``)."""
    c = eng.calls
    for k in range(ctrl.shape[0]):
        for a in range(ctrl.shape[1]):
            eng.ctrl[a] = ctrl[k, a]
        for _ in range(eng.ints[I_SUBSTEPS]):
            call_model_data(c[F_STEP], c[P_MODEL], c[P_DATA])


def engine_args(world: World, scenario: Scenario, config: MujocoTable) -> EngineArgs:
    """The compiled tick's :class:`EngineArgs` for ``world`` (built for ``scenario``).

    Its header and contact views are made from ``world.data``'s address and do not hold it:
    they are valid while ``world`` lives (a :class:`CompiledRun` holds both).
    """
    model, data = world.model, world.data
    views = data_views(data)
    layout = data_layout()
    limits = np.asarray(scenario.config.follower.torque_limit_nm, dtype=np.float64)
    servo = LeaderServo(scenario, config.leader.servo_hz, limits)
    calls = [function_address(f) for f in FUNCTIONS]
    parts = [function_address(f) for f in (*STEP_PARTS, *MEASURE_PARTS)]
    ints = [
        world.hand_site["left"],
        world.hand_site["right"],
        *world.palm_geom,
        world.ball_body,
        world.substeps,
        layout.dist // 8,
        layout.frame // 8,
        layout.geom // 4,
        int(config.integrator == "Euler"),
    ]
    reals = [
        scenario.ball.radius,
        scenario.ball.damage_compression,
        scenario.distance0,
        scenario.config.follower.max_joint_speed_rad_per_s,
        config.ball.contact_loss_s,
        scenario.dt,
        PALM_NORMAL_SIGN["left"],
        PALM_NORMAL_SIGN["right"],
        servo.alpha,
    ]
    i64 = np.int64
    return EngineArgs(
        calls=np.array([*calls, int(model._address), int(data._address), *parts], dtype=i64),
        ints=np.array(ints, dtype=i64),
        reals=np.array(reals, dtype=np.float64),
        qpos=data.qpos,
        qvel=data.qvel,
        ctrl=data.ctrl,
        site_xpos=data.site_xpos,
        site_xmat=data.site_xmat,
        xpos=data.xpos,
        qpos_l=world.qpos["left"].astype(i64),
        qpos_f=world.qpos["right"].astype(i64),
        dof_l=world.dof["left"].astype(i64),
        dof_f=world.dof["right"].astype(i64),
        act_l=world.actuator["left"].astype(i64),
        act_f=world.actuator["right"].astype(i64),
        root_r=np.ascontiguousarray(world.root_rotation),
        root_p=world.root_position.copy(),
        ncon=views.ncon,
        contact_f=views.contact_f,
        contact_i=views.contact_i,
        warnings=views.warnings,
        bad_warnings=views.bad_warnings,
        warnings0=views.warnings[views.bad_warnings].astype(np.int32),
        kp=servo.kp,
        kd=servo.kd,
        limit=limits,
        feedback=np.zeros(7),
        dq_c=servo.dq_c.copy(),
        ddq_c=servo.ddq_c.copy(),
        leader=servo.terms.model,
        leader_data=servo.terms.data,
        zero3=np.zeros(3),
        T=np.empty((3, 4)),
        J=np.empty((6, 7)),
        hand_l=np.zeros(3),
        force_l=np.zeros(3),
        palm=np.zeros((2, 3)),
        result=np.zeros(6),
        toward=np.zeros(3),
        q=np.zeros(7),
        tau_l=np.zeros(7),
        state=np.zeros(2),
        qfrc_applied=data.qfrc_applied,
        friction=plant_friction(scenario),
        fric_v=np.zeros(7),
        fric_tau=np.zeros(7),
    )


class CompiledRun:
    """The engine's closed loop, compiled, stepped tick range by tick range."""

    def __init__(self, scenario: Scenario, config: MujocoTable, targets: np.ndarray) -> None:
        self.world = build_world(scenario, config)
        self.targets = np.ascontiguousarray(targets, dtype=np.float64)
        self.control = EngineController(scenario)
        self.eng = engine_args(self.world, scenario, config)
        n = scenario.n_ticks
        self.rows = np.zeros((n + 1, N_COLUMNS))
        self.extra = np.zeros((n + 1, sum(w for _, w in ENGINE_SIGNALS)))
        st = self.control.state
        engine_start(self.eng, self.targets, self.rows, self.extra, st.q_d, st.dq_d)

    @property
    def status(self) -> int:
        """The run's status code (:mod:`bimanual.tick.step`)."""
        return int(self.eng.state[0])

    def running(self) -> bool:
        """True while no terminal event ended the run."""
        return self.status == RUNNING

    def step(self, done: int, n: int) -> int:
        """Run ``n`` ticks from tick ``done`` (fewer if the run ends); return how many ran."""
        ran = engine_ticks(
            self.control.loop, self.eng, self.targets, self.rows, self.extra, done, n
        )
        if ran < 0:
            raise RuntimeError(f"MuJoCo reported more than {MAX_CONTACTS} contacts")
        return int(ran)
