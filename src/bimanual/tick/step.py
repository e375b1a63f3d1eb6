r"""One compiled control tick of the whole bimanual loop, and the loop over many ticks.

A tick of period :math:`\Delta t` (1 ms in the paper scenario: the boards' loop, the device and
the plant) does, in order:

1. **Leader** (left arm): the operator's next target :math:`X_d(t+\Delta t)` (already through
   the device map) drives the leader's IK, the paper's open-loop RK4 form of Eqs. (6)-(9) or the
   closed-loop form; its hand moves from :math:`X^l(t)` to :math:`X^l(t+\Delta t)`.
2. **What the controller sees** (:func:`_view`), on the ticks where the PC-side controller
   runs (every ``controller_every`` ticks; every tick in the paper): the follower's state as
   sensed ``latency_ticks`` ago, or exactly as it is (the paper), and the leader's hand.
   Steps 3-5 run on those ticks only; their torque reference is held in between.
3. **Follower reference**, Eqs. (16)-(17), in one of four forms (``follower.reference``,
   :func:`_reference_step`): the paper as printed, :math:`\dot q_d = J_v^f(q^f)^+ \dot X^l`
   with the Jacobian at the *measured* joints, explicit Euler; the same integral taken as the
   leader's Eq. (9), RK4 with the Jacobian at the reference joints; CLIK of the follower's
   target :math:`X^l + p\,n`; or one Euler step closed on that target, the Jacobian at the
   reference joints (the default). The reference acceleration is the low-passed
   difference of :math:`\dot q_d`.
4. **Ball**, Eqs. (10)-(12): compression and contact force at the tick's start (the measured
   force, as a wrist force/torque sensor would give it).
5. **Controller**, Eq. (15): the registered law sets :math:`K_p, K_d` (fixed, or from the
   fuzzy scheduler of Eqs. 18-23); the feed-forward is
   :math:`M(q_d)\ddot q_d + C(q_d,\dot q_d)\dot q_d + G(q_d)` (one Newton-Euler pass) plus
   :math:`J^T F^f` with :math:`F^f = -f` the force the hand exerts on the ball.
6. **Boards and plant**: the boards turn the held reference into motor torque
   (:mod:`bimanual.tick.board`: at once, or through the torque loop, plus friction
   compensation), and ``plant_substeps`` steps of the follower's dynamics, Eq. (14), with its
   drives' inertia and friction when the scenario has them and the contact force recomputed
   each step (:mod:`bimanual.tick.plant`).
7. **Sensors** (:func:`_sense`, :mod:`bimanual.tick.sensors`): encoders, the F/T sensor and
   the torque estimate, or the exact state.
8. **Outcome**: the ball falls (:math:`\Delta \le 0`), breaks, slips (with
   ``drop_on_palm_tilt``) when a palm's contact force leaves its friction cone under the
   squeeze, the ball's weight and its acceleration (:func:`_grip`, the default
   ``loss_criterion``) or, the angle rule, when a palm tilts more than ``max_palm_tilt`` off
   the hands' line (the tilts and the friction margins are recorded every tick,
   ``palm_tilt_l``, ``palm_tilt_f``, ``grip_margin_l``, ``grip_margin_f``), or the state
   diverges; each ends the run with its time recorded.

Everything runs inside :func:`run_ticks` with no Python per tick, for offline batches and for
the paced live loop alike; :mod:`bimanual.tick.loop` holds its arguments. A backend with its
own plant (MuJoCo) runs the same code for steps 1-3 and 5 and the boards' torque, tick by
tick on the state it measures: :func:`controller_step`.

Cost: the loop and every kernel it calls are compiled without numba's reference counting
(:mod:`bimanual._jit`) and allocate nothing; each arm state's kinematic chain is
evaluated once (the leader's Jacobian at the end of a tick serves as the first RK4 stage of
the next IK step, the follower's measured frames as the first plant stage), and the helpers
below are inlined into :func:`tick_loop`. A tick costs ~5 us plus the controller law
(``benchmarks/tick.py``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from bimanual._jit import compiled, internal_kernel, ir_inline_kernel
from bimanual.ball import DAMAGED, DROPPED, Ball, ball_state, compression, friction_margin
from bimanual.control import view as slots
from bimanual.control.model_terms import (
    cartesian_terms,
    inverse_dynamics_feedforward,
    inverse_dynamics_torque,
    passivity_feedforward,
    passivity_torque,
)
from bimanual.control.view import fill_view
from bimanual.ik.clik import ClikParams, ClikScratch, clik_scratch, clik_step
from bimanual.ik.dls import DlsScratch, dls_into, dls_scratch, pinv_velocity
from bimanual.ik.paper import PinvScratch, pinv_scratch, pinv_start, pinv_step
from bimanual.robot.drive import Friction
from bimanual.robot.dynamics import rnea
from bimanual.robot.kinematics import hand_jacobian_at, jacobian_from_trig, link_trig
from bimanual.robot.model import ArmData, ArmModel, arm_data
from bimanual.tick.board import TorqueLoop, board_torque, integrate_torque_error
from bimanual.tick.plant import (
    STEP_OK,
    contact_from_prepared,
    hand_contact,
    implicit_pd_step,
    rk4_hold_step,
)
from bimanual.tick.sensors import (
    Sensing,
    copy_matrix,
    estimate_torque,
    exact,
    leader_seen,
    read_encoders,
    ring_read,
    ring_row,
    sample_ft,
)

#: Run status codes, kept in ``TickState.status[0]``.
RUNNING, BALL_DROPPED, BALL_DAMAGED, DIVERGED, PALM_TILTED = 0, 1, 2, 3, 4
#: Status: a palm's contact force left its friction cone and the ball slipped (:func:`_grip`).
FRICTION_SLIPPED = 5

#: The ball's loss criteria (``ball.loss_criterion``): the palms' friction cones, or the tilt.
LOSS_FRICTION_CONE, LOSS_PALM_TILT = 0, 1

#: Leader IK modes.
IK_PAPER, IK_CLIK = 0, 1

#: Follower servo modes (see :mod:`bimanual.tick.plant`).
SERVO_DIGITAL, SERVO_IMPLICIT = 0, 1

#: The controllers' torque structures (``ControllerSpec.structure``, the registry's codes).
STRUCTURE_FEEDFORWARD, STRUCTURE_INVERSE_DYNAMICS = 0, 1
STRUCTURE_PASSIVITY, STRUCTURE_CARTESIAN = 2, 3

#: Follower reference forms (``follower.reference``, see :func:`_reference_step`).
REFERENCE_PAPER_EULER, REFERENCE_PAPER_RK4, REFERENCE_CLIK, REFERENCE_CLOSED_EULER = 0, 1, 2, 3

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
    ("palm_tilt_l", 1),  # [rad] leader palm normal off the line to the follower's hand
    ("palm_tilt_f", 1),  # [rad] follower palm normal off the line to the leader's hand
    ("tau_cmd", 7),  # [N m] the controller's torque reference, held between its updates
    ("tau_est", 7),  # [N m] the boards' estimate of the joint torque (torque loop)
    ("q_meas", 7),  # [rad] the joints as the encoders read them
    ("q_seen", 7),  # [rad] the joints as the controller saw them at its last update
    ("force_meas", 3),  # [N] the hand's force as the F/T sensor gives it
    # the controller's recorded estimates (slotine-li: the payload's mass [kg] and first
    # moment in the hand frame [kg m]), zeros for a controller without
    ("estimate", 4),
    # [N m] the feedback part of tau_cmd: tau_cmd less the feed-forward of the controller's
    # torque structure (:func:`_feedback`), held between its updates
    ("tau_fb", 7),
    # [N] each palm's friction margin mu f_n - f_t on the ball (:func:`_grip`): held while >= 0
    ("grip_margin_l", 1),
    ("grip_margin_f", 1),
)
N_COLUMNS = sum(w for _, w in SIGNALS)


def signal_slices(signals: tuple[tuple[str, int], ...] = SIGNALS) -> dict[str, slice]:
    """Column slice of every signal of ``signals`` (the recorded ones) in a row."""
    out, start = {}, 0
    for name, width in signals:
        out[name] = slice(start, start + width)
        start += width
    return out


# First column of each signal, for the compiled code: module-level ints, which numba freezes
# into the compiled tick as constants (and its disk cache is keyed by this file's contents).
_COLUMN = {name: sl.start for name, sl in signal_slices().items()}
_C_T, _C_X, _C_QL, _C_DQL = _COLUMN["t"], _COLUMN["x_cmd"], _COLUMN["q_l"], _COLUMN["dq_l"]
_C_QF, _C_DQF, _C_QD, _C_DQD = _COLUMN["q_f"], _COLUMN["dq_f"], _COLUMN["q_d"], _COLUMN["dq_d"]
_C_E, _C_DE, _C_KP, _C_KD = _COLUMN["e"], _COLUMN["de"], _COLUMN["kp"], _COLUMN["kd"]
_C_TAU, _C_HL, _C_HF = _COLUMN["tau"], _COLUMN["hand_l"], _COLUMN["hand_f"]
_C_DELTA, _C_FMAG, _C_F = _COLUMN["compression"], _COLUMN["contact_force"], _COLUMN["force"]
_C_DERR, _C_BALL = _COLUMN["distance_error"], _COLUMN["ball_state"]
_C_TILT_L, _C_TILT_F = _COLUMN["palm_tilt_l"], _COLUMN["palm_tilt_f"]
_C_TCMD, _C_TEST = _COLUMN["tau_cmd"], _COLUMN["tau_est"]
_C_QM, _C_FM, _C_QS = _COLUMN["q_meas"], _COLUMN["force_meas"], _COLUMN["q_seen"]
_C_EST, _C_TFB = _COLUMN["estimate"], _COLUMN["tau_fb"]
_C_GRIP_L, _C_GRIP_F = _COLUMN["grip_margin_l"], _COLUMN["grip_margin_f"]


class TickParams(NamedTuple):
    """Everything constant over a run, as numba-passable values (SI units).

    A value read from the scenario file keeps the file's key name, without its unit suffix
    (``follower.torque_limit_nm`` is ``torque_limit``); derived values have their own names.
    """

    leader: ArmModel
    follower: ArmModel  # the follower as the controller models it (feed-forward)
    plant: ArmModel  # the follower as it is (dynamics); differs by mass errors and payload
    ball: Ball  # [ball]
    dt: float  # tick [s], 1 / time.control_rate_hz: the boards' loop, the device, the plant
    plant_substeps: int  # time.plant_substeps: plant steps per tick
    controller_every: int  # ticks per update of the PC-side controller (follower.timing)
    controller_dt: float  # the controller's period [s], controller_every * dt
    latency_ticks: int  # follower.timing.state_latency_ms in ticks: age of what it sees
    view_exact: bool  # the controller sees the tick's own state (no sensing, no latency)
    friction: Friction  # follower.friction: the plant's, at the joints
    compensation: Friction  # follower.friction: the boards' estimate (enabled: compensate)
    sensing: Sensing  # follower.sensing
    torque_loop: TorqueLoop  # follower.torque_loop
    servo: int  # follower.servo: SERVO_DIGITAL or SERVO_IMPLICIT
    ik: int  # leader.ik: IK_PAPER or IK_CLIK
    clik: ClikParams  # leader.clik: CLIK gains, damping and limits (IK_CLIK only)
    reference: int  # follower.reference: REFERENCE_PAPER_EULER, _PAPER_RK4, _CLIK, _CLOSED_EULER
    reference_gain: float  # follower.reference_gain_per_s: closed-loop Euler's gain K_r [1/s]
    reference_damping_max: float  # paper-euler: DLS damping cap (0 = exact pseudo-inverse)
    reference_sigma_threshold: float  # paper-euler: where damping starts [m]
    reference_clik: ClikParams  # follower.reference_clik: CLIK of the reference (REFERENCE_CLIK)
    reference_offset: np.ndarray  # (3,) p n = X^f(0) - X^l(0): the follower's target offset [m]
    accel_alpha: float  # reference-acceleration low-pass coefficient, in (0, 1]
    max_joint_speed: float  # |dq| beyond this is a runaway [rad/s]
    distance0: float  # initial hand distance p [m]
    max_palm_tilt: float  # ball.max_palm_tilt_deg: a palm tilted beyond loses the ball [rad]
    drop_on_palm_tilt: bool  # ball.drop_on_palm_tilt: check the grip every tick (else t = 0)
    loss_criterion: int  # ball.loss_criterion: LOSS_FRICTION_CONE or LOSS_PALM_TILT
    palm_friction_coefficient: float  # ball.palm_friction_coefficient: mu, palms on ball [-]
    mass: float  # ball.mass_kg: the ball's mass in the grip criterion (not the contact) [kg]
    palm_sign_l: float  # sign of the leader hand's z axis out of its palm (PALM_NORMAL_SIGN)
    palm_sign_f: float  # the same for the follower's hand
    torque_limit: np.ndarray  # follower torque limits [N m]
    law_params: np.ndarray  # the controller's packed parameters
    structure: int  # the controller's torque structure (STRUCTURE_*)
    estimate_slot: int  # first of the law's memory entries recorded as estimate, -1: none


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
    v_l: np.ndarray  # leader hand velocity over the last tick [m/s]
    memory: np.ndarray  # the controller law's state
    status: np.ndarray  # int64 (2,): run status, ticks done
    tau_cmd: np.ndarray  # (7,) the controller's torque reference, held [N m]
    tau_fb: np.ndarray  # (7,) its feedback part (:func:`_feedback`), held [N m]
    ball_motion: np.ndarray  # (3, 3) the ball's centre [m], its velocity [m/s], the midpoint [m]
    torque_integral: np.ndarray  # (7,) the boards' torque-loop integral z [N m]
    tau_est: np.ndarray  # (7,) the boards' joint torque estimate [N m]
    q_meas: np.ndarray  # (7,) the joints as sensed now [rad]
    dq_meas: np.ndarray  # (7,) the joint velocities as sensed now [rad/s]
    force_meas: np.ndarray  # (3,) the hand's force as sensed now [N]
    rotors: np.ndarray  # (W + 1, 7) quantised rotor angles of the last W ticks [rad]
    est_dq: np.ndarray  # (7,) the estimator's low-passed joint velocity [rad/s]
    est_ddq: np.ndarray  # (7,) its difference, the estimator's acceleration [rad/s^2]
    seen_f: np.ndarray  # (latency + 1, 17) sensed q, dq, force of recent ticks (a ring)
    seen_l: np.ndarray  # (latency + every + 1, 3) the leader's hand of recent ticks (a ring)
    rng: np.ndarray  # (1,) uint64: the sensors' noise generator state


class TickScratch(NamedTuple):
    """Scratch arrays of the tick, allocated once per loop by :func:`tick_scratch`."""

    pinv: PinvScratch  # the leader's paper IK (pinv.J0: J_v^l at st.q_l, the next step's first)
    clik: ClikScratch  # the leader's CLIK
    dls: DlsScratch  # follower reference (paper-euler): J J^T and (J J^T)^-1 v
    pinv_f: PinvScratch  # follower reference (paper-rk4, closed-euler): J_v and hand at q_d
    clik_f: ClikScratch  # follower reference (clik)
    x_f: np.ndarray  # (3,) follower reference: clik's target X^l + p n; closed-euler's velocity
    q_prev: np.ndarray  # (7,) leader joints at the tick's start
    dq_l: np.ndarray  # (7,) leader joint velocity over the tick
    v_l: np.ndarray  # (3,) leader hand velocity over the tick
    dq_new: np.ndarray  # (7,) new reference velocity
    e: np.ndarray  # (7,) q_d - q at the tick's start
    de: np.ndarray  # (7,) dq_d - dq
    kp: np.ndarray  # (7,) gains from the law
    kd: np.ndarray
    tau_x: np.ndarray  # (7,) the law's extra torque
    tau_ff: np.ndarray  # (7,) feed-forward torque
    tau: np.ndarray  # (7,) applied torque
    q_ref: np.ndarray  # (7,) reference at the tick's start
    q_sub: np.ndarray  # (7,) reference at an implicit substep's end
    hand_sub: np.ndarray  # (3,) leader hand at a substep's start
    hand_l0: np.ndarray  # (3,) leader hand at the tick's start
    zero3: np.ndarray  # (3,) zeros
    tilt: np.ndarray  # (2,) palm tilts of the leader and the follower [rad]
    grip: np.ndarray  # (2,) friction margins of the leader's and the follower's palm [N]
    grip_n: np.ndarray  # (3,) the hands' line, leader to follower (_grip)
    grip_load: np.ndarray  # (3,) half the ball's load m (a - g) [N]
    tau_model: np.ndarray  # (7,) a structure's model torque along the reference (_feedback)
    tau_contact: np.ndarray  # (7,) the contact compensation J^T F^f the tick adds
    data: ArmData  # the follower model's chain and scratch, for the feed-forward
    view_q: np.ndarray  # (7,) what the controller sees: joints
    view_dq: np.ndarray  # (7,) joint velocities
    view_force: np.ndarray  # (3,) the hand's force
    view_jac: np.ndarray  # (3, 7) J_v at view_q
    view_hand: np.ndarray  # (3,) the follower's hand at view_q
    view_hand_l0: np.ndarray  # (3,) the leader's hand a controller period before view_hand_l
    view_hand_l: np.ndarray  # (3,) the leader's hand
    view_v_l: np.ndarray  # (3,) its velocity over the controller's period
    fric: np.ndarray  # (7,) the boards' friction compensation
    theta: np.ndarray  # (7,) rotor angles, quantised
    est_data: ArmData  # the estimator's chain and scratch
    law_view: np.ndarray  # (view.SIZE,) what the law sees (bimanual.control.view)
    v_r: np.ndarray  # (7,) the passivity structure's reference velocity; inverse dynamics' acc
    a_r: np.ndarray  # (7,) the passivity structure's reference acceleration
    hand_acc: np.ndarray  # (3,) J a_r + dJ v_r - g at the hand (the payload regressor's)
    payload_terms: np.ndarray  # (4, 3) the hand's omega, nu, alpha and a_7 in the root frame


def tick_scratch() -> TickScratch:
    """A fresh :class:`TickScratch` (zeroed; built by keyword, so no field can be misplaced)."""
    return TickScratch(
        pinv=pinv_scratch(),
        clik=clik_scratch(),
        dls=dls_scratch(),
        pinv_f=pinv_scratch(),
        clik_f=clik_scratch(),
        x_f=np.zeros(3),
        q_prev=np.zeros(7),
        dq_l=np.zeros(7),
        v_l=np.zeros(3),
        dq_new=np.zeros(7),
        e=np.zeros(7),
        de=np.zeros(7),
        kp=np.zeros(7),
        kd=np.zeros(7),
        tau_x=np.zeros(7),
        tau_ff=np.zeros(7),
        tau=np.zeros(7),
        q_ref=np.zeros(7),
        q_sub=np.zeros(7),
        hand_sub=np.zeros(3),
        hand_l0=np.zeros(3),
        zero3=np.zeros(3),
        tilt=np.zeros(2),
        grip=np.zeros(2),
        grip_n=np.zeros(3),
        grip_load=np.zeros(3),
        tau_model=np.zeros(7),
        tau_contact=np.zeros(7),
        data=arm_data(),
        view_q=np.zeros(7),
        view_dq=np.zeros(7),
        view_force=np.zeros(3),
        view_jac=np.zeros((3, 7)),
        view_hand=np.zeros(3),
        view_hand_l0=np.zeros(3),
        view_hand_l=np.zeros(3),
        view_v_l=np.zeros(3),
        fric=np.zeros(7),
        theta=np.zeros(7),
        est_data=arm_data(),
        law_view=np.zeros(slots.SIZE),
        v_r=np.zeros(7),
        a_r=np.zeros(7),
        hand_acc=np.zeros(3),
        payload_terms=np.zeros((4, 3)),
    )


@ir_inline_kernel
def _measure(p, st, buf):
    """The follower hand and the ball's force on it at the current state (into ``buf``).

    What the tick's next control step reads as *measured*: hand position, linear Jacobian
    and contact force. Returns the force's magnitude.
    """
    f_mag = hand_contact(p.follower, p.ball, st.q_f, st.dq_f, st.hand_l, st.v_l, buf)
    for i in range(3):
        st.hand_f[i] = buf.hand[i]
    return f_mag


@ir_inline_kernel
def _record(rec, k, t, x_cmd, p, st, s, buf, f_mag):
    """Row ``k`` of the recording: the state after a tick (columns of :data:`SIGNALS`)."""
    row = rec[k]
    row[_C_T] = t
    for i in range(3):
        row[_C_X + i] = x_cmd[i]
        row[_C_HL + i] = st.hand_l[i]
        row[_C_HF + i] = st.hand_f[i]
        row[_C_F + i] = buf.force[i]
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
    delta = compression(p.ball, st.hand_l, st.hand_f)
    row[_C_DELTA] = delta
    row[_C_FMAG] = f_mag
    row[_C_DERR] = (2.0 * p.ball.radius - delta) - p.distance0
    row[_C_BALL] = ball_state(p.ball, delta)
    row[_C_TILT_L] = s.tilt[0]
    row[_C_TILT_F] = s.tilt[1]
    for i in range(7):
        row[_C_TCMD + i] = st.tau_cmd[i]
        row[_C_TEST + i] = st.tau_est[i]
        row[_C_QM + i] = st.q_meas[i]
        row[_C_QS + i] = s.view_q[i]
    for i in range(3):
        row[_C_FM + i] = st.force_meas[i]
    for i in range(4):
        row[_C_EST + i] = st.memory[p.estimate_slot + i] if p.estimate_slot >= 0 else 0.0
    for i in range(7):
        row[_C_TFB + i] = st.tau_fb[i]
    row[_C_GRIP_L] = s.grip[0]
    row[_C_GRIP_F] = s.grip[1]


@ir_inline_kernel
def _angle_off(sign, R, col, n0, n1, n2):
    """Angle [rad] between ``sign`` times column ``col`` of ``R`` and the unit vector ``n``."""
    c = sign * (R[0, col] * n0 + R[1, col] * n1 + R[2, col] * n2)
    return np.arccos(min(1.0, max(-1.0, c)))


@ir_inline_kernel
def _palm_tilt(p, st, s, buf):
    r"""The tilt of each palm off the hands' line, into ``s.tilt`` [rad].

    .. math:: \theta^l = \arccos(\sigma^l z^l \cdot n), \quad
              \theta^f = \arccos(-\sigma^f z^f \cdot n), \quad
              n = \frac{X^f - X^l}{\lVert X^f - X^l \rVert}

    with :math:`z` the hand frame's z axis and :math:`\sigma` its sign out of the palm
    (``palm_sign_l``, ``palm_sign_f``). The frames are the ones the tick has already: the
    leader's hand pose ``s.pinv.T`` (from :func:`_leader_frames`) and the follower's hand
    rotation ``buf.data.rot[7]`` (from :func:`_measure`). Coincident hands give tilts of 0.
    """
    n0 = st.hand_f[0] - st.hand_l[0]
    n1 = st.hand_f[1] - st.hand_l[1]
    n2 = st.hand_f[2] - st.hand_l[2]
    norm = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if not norm > 0.0:
        s.tilt[0] = 0.0
        s.tilt[1] = 0.0
        return
    n0 /= norm
    n1 /= norm
    n2 /= norm
    s.tilt[0] = _angle_off(p.palm_sign_l, s.pinv.T, 2, n0, n1, n2)
    s.tilt[1] = _angle_off(-p.palm_sign_f, buf.data.rot[7], 2, n0, n1, n2)


@ir_inline_kernel
def _grip(p, st, s, buf, f_mag, advance):
    r"""Each palm's friction margin on the ball, into ``s.grip`` [N]: held while both >= 0.

    The ball, of mass :math:`m` (``mass``), is pinched between the palms along the hands'
    line :math:`n` (leader to follower, as in :func:`_palm_tilt`) by the squeeze
    :math:`N \ge 0`, the compression force of Eqs. (10)-(12) (``f_mag``, from
    :func:`_measure`). Newton's law on the ball, with :math:`F^l, F^f` the forces the palms
    exert on it, :math:`a` its centre's acceleration and :math:`g` gravity
    (``plant.gravity``):

    .. math:: F^l + F^f = m (a - g) =: L

    The squeeze is internal, :math:`\pm N n`; the load :math:`L` is shared equally by the
    two palms, the rule of two identical contacts (a displacement :math:`u` of the ball's
    centre off the hands' midpoint loads both by the same stiffness times :math:`u`):

    .. math:: F^l = N n + \tfrac12 L, \qquad F^f = -N n + \tfrac12 L

    The centre :math:`b` is taken to follow the hands' midpoint :math:`c = (X^l + X^f)/2`
    on the ball's own compliance, not rigidly: the ball as two halves of stiffness
    :math:`2k` and damping :math:`2d` in series (the ball's :math:`k, d`), a displacement
    :math:`u = b - c` meets :math:`4k u + 4d \dot u`, so

    .. math:: m \ddot b = 4k (c - b) + 4d (\dot c - \dot b)

    (natural frequency :math:`\sqrt{4k/m}`, 24.6 Hz for the paper's 300 N/m, 50 g ball: it
    follows the operator's 0.25 Hz motion as the midpoint does, and does not turn a one-tick
    velocity step of the hands into an acceleration of :math:`1/\Delta t`). One backward
    Euler step a tick (unconditionally stable), :math:`\dot c` the midpoint's mean velocity
    over the tick:

    .. math:: \dot b' (m + 4d\Delta t + 4k\Delta t^2)
              = m \dot b + \Delta t\,(4k (c' - b) + 4d \dot c), \qquad
              b' = b + \Delta t\,\dot b', \qquad a = (\dot b' - \dot b)/\Delta t

    (``st.ball_motion``: :math:`b`, :math:`\dot b` and the last midpoint; the ball starts at
    rest at the midpoint, :func:`_ball_at_rest`). A massless ball follows the midpoint and
    carries no load.

    Each palm's normal into the ball is :math:`\nu^l = \sigma^l z^l`,
    :math:`\nu^f = \sigma^f z^f` (the palm's z axis out of it, ``palm_sign_l``,
    ``palm_sign_f``). Coulomb's law with coefficient :math:`\mu`
    (``palm_friction_coefficient``) holds the ball while each contact force is in its cone
    (:func:`bimanual.ball.friction_margin`):

    .. math:: f_n = F \cdot \nu, \quad f_t = \lVert F - f_n \nu \rVert, \qquad
              \mathrm{margin} = \mu f_n - f_t \ge 0

    (a palm that would have to pull, :math:`f_n < 0`, has a negative margin). Worked cases:
    a massless ball gives :math:`f_n = N \cos\theta`, :math:`f_t = N \sin\theta` with
    :math:`\theta` the palm's tilt off the line, held iff :math:`\tan\theta \le \mu` (the
    angle rule at :math:`\arctan\mu`, 30.1 deg for :math:`\mu = 0.58`); palms facing along
    a horizontal line, at rest, hold a ball of weight :math:`m g` iff
    :math:`2 \mu N \ge m g`. The ball's mass enters here only: the contact of Eqs.
    (10)-(12) stays massless. ``advance``: the tick's own call, which moves
    ``st.ball_motion`` on (row 0's does not: the ball at rest, :math:`a = 0`).
    """
    m, dt = p.mass, p.dt
    k4, d4 = 4.0 * p.ball.stiffness, 4.0 * p.ball.damping
    n = s.grip_n
    norm = 0.0
    for i in range(3):
        mid = 0.5 * (st.hand_l[i] + st.hand_f[i])
        acc = 0.0
        if advance:
            b, vb = st.ball_motion[0, i], st.ball_motion[1, i]
            vc = (mid - st.ball_motion[2, i]) / dt
            v_new = (m * vb + dt * (k4 * (mid - b) + d4 * vc)) / (m + dt * (d4 + dt * k4))
            acc = (v_new - vb) / dt
            st.ball_motion[0, i] = b + dt * v_new
            st.ball_motion[1, i] = v_new
            st.ball_motion[2, i] = mid
        s.grip_load[i] = 0.5 * m * (acc - p.plant.gravity[i])
        n[i] = st.hand_f[i] - st.hand_l[i]
        norm += n[i] * n[i]
    norm = np.sqrt(norm)
    for i in range(3):
        n[i] = n[i] / norm if norm > 0.0 else 0.0
    mu = p.palm_friction_coefficient
    s.grip[0] = friction_margin(mu, p.palm_sign_l, s.pinv.T, f_mag, n, s.grip_load)
    s.grip[1] = friction_margin(mu, p.palm_sign_f, buf.data.rot[7], -f_mag, n, s.grip_load)


@ir_inline_kernel
def _ball_at_rest(st):
    """The run's start: the ball at rest at the hands' midpoint (``st.ball_motion``), whatever
    state the run starts from."""
    for i in range(3):
        mid = 0.5 * (st.hand_l[i] + st.hand_f[i])
        st.ball_motion[0, i] = mid
        st.ball_motion[1, i] = 0.0
        st.ball_motion[2, i] = mid


@ir_inline_kernel
def _leader_step(p, st, x_prev, x_next, s):
    """Move the leader toward ``x_next`` by its IK (Eqs. 6-9, or CLIK).

    Fills ``s.dq_l`` (joint velocity over the tick), ``s.hand_l0`` (hand at the tick's start)
    and ``st.v_l``, the hand's velocity over the tick: the :math:`\\dot X^l` that the
    follower's reference follows (Eq. 16, :math:`\\dot X^f_d = \\dot X^l`).
    """
    for i in range(3):
        st.v_l[i] = (x_next[i] - x_prev[i]) / p.dt  # the command's velocity, Xd_d
    for i in range(7):
        s.q_prev[i] = st.q_l[i]
    if p.ik == IK_CLIK:
        clik_step(p.leader, st.q_l, x_next, st.v_l, p.dt, p.clik, s.clik, st.q_l)
    else:
        pinv_step(p.leader, st.q_l, st.v_l, p.dt, s.pinv, st.q_l)
    for i in range(7):
        s.dq_l[i] = (st.q_l[i] - s.q_prev[i]) / p.dt
    # One pass over the chain gives the new hand and the next step's first Jacobian.
    _leader_frames(p, st, s)
    for i in range(3):
        s.hand_l0[i] = st.hand_l[i]
        st.hand_l[i] = s.pinv.T[i, 3]
        st.v_l[i] = (st.hand_l[i] - s.hand_l0[i]) / p.dt


@ir_inline_kernel
def _leader_frames(p, st, s):
    """``s.pinv.J0`` = :math:`J_v^l(q^l)`, ``s.pinv.T[:, 3]`` = the leader's hand at ``st.q_l``."""
    pinv_start(p.leader, st.q_l, s.pinv)


@ir_inline_kernel
def _reference_step(p, st, s):
    r"""The follower's reference over the tick, Eqs. (16)-(17), in the form ``p.reference``.

    With :math:`\dot X^l` = ``s.view_v_l``, the leader hand's velocity over the controller's
    period as the controller sees it (:func:`_view`; over the tick in the paper), held
    constant over it as the leader's own IK holds its command, and :math:`q_d(0) = q^f(0)`;
    :math:`\Delta t` here is the controller's period, ``controller_dt``:

    ``REFERENCE_PAPER_EULER`` (``"paper-euler"``), the paper as printed:

    .. math:: \dot q_d = J_v^f(q^f)^+ \dot X^l, \qquad q_d \mathrel{+}= \Delta t\,\dot q_d

    the Jacobian at the follower's joints as seen, ``s.view_jac`` (:func:`_view`), damped
    by ``reference_damping_max``. Its error is first order in :math:`\Delta t` and, the
    Jacobian being the measured one, depends on the tracking error: the reference drifts.

    ``REFERENCE_PAPER_RK4`` (``"paper-rk4"``), the paper's integral of Eq. (17) taken as the
    leader's Eq. (9): one classical RK4 step of :math:`\dot q_d = J_v^f(q_d)^+ \dot X^l` with
    the Jacobian at the *reference* joints (:func:`bimanual.ik.paper.pinv_step` on the
    follower model), so that :math:`fk(q_d)` moves with the leader's hand to RK4 accuracy.

    ``REFERENCE_CLOSED_EULER`` (``"closed-euler"``), one explicit Euler step closed on the
    follower's target :math:`X^f_d = X^l + p\,n` (below) with gain :math:`K_r`
    (``reference_gain``), the Jacobian and the hand at the reference joints:

    .. math:: \dot q_d = J_v^f(q_d)^+ \left(\dot X^l + K_r\,(X^l(t) + p\,n - x^f(q_d))\right),
              \qquad q_d \mathrel{+}= \Delta t\,\dot q_d

    The feedback removes what Euler's truncation adds each tick, so the reference cannot drift;
    it costs one Jacobian a tick (RK4's four; the Euler form's measured one is free).

    ``REFERENCE_CLIK`` (``"clik"``), closed loop: CLIK (:func:`bimanual.ik.clik.clik_step`,
    the leader's kernel, gains ``reference_clik``) of the follower's target

    .. math:: X^f_d(t) = X^l(t) + p\,n, \qquad p\,n = X^f(0) - X^l(0)

    (``reference_offset``; :math:`n` the unit vector from the leader's to the follower's hand
    at :math:`t = 0`, :math:`p` their distance), which removes any integration error.

    For the last two, :math:`\dot q_d` is the reference's mean rate over the tick,
    :math:`(q_d(t + \Delta t) - q_d(t)) / \Delta t`, so that :math:`q_d`, :math:`\dot q_d`
    and the low-passed difference :math:`\ddot q_d` of the feed-forward stay consistent,
    exactly as the Euler form's are. ``s.q_ref`` keeps the reference at the tick's start.
    """
    if p.reference == REFERENCE_PAPER_EULER:
        _pinv_rate(p, s, s.view_jac, s.view_v_l)
        _advance_by_rate(p, st, s)
    elif p.reference == REFERENCE_CLOSED_EULER:
        _closed_euler_rate(p, st, s)
        _advance_by_rate(p, st, s)
    else:
        for i in range(7):
            s.q_ref[i] = st.q_d[i]
        if p.reference == REFERENCE_PAPER_RK4:
            pinv_start(p.follower, st.q_d, s.pinv_f)
            pinv_step(p.follower, st.q_d, s.view_v_l, p.controller_dt, s.pinv_f, st.q_d)
        else:
            for r in range(3):
                s.x_f[r] = s.view_hand_l[r] + p.reference_offset[r]
            clik_step(
                p.follower, st.q_d, s.x_f, s.view_v_l, p.controller_dt, p.reference_clik, s.clik_f,
                st.q_d,
            )  # fmt: skip
        _rate_from_step(p, st, s)


@ir_inline_kernel
def _advance_by_rate(p, st, s):
    r"""An Euler form's update, :math:`q_d \mathrel{+}= \Delta t\,\dot q_d` at rate ``s.dq_new``.

    The low-passed difference of the rate goes into :math:`\ddot q_d`.
    """
    a = p.accel_alpha
    for i in range(7):
        raw = (s.dq_new[i] - st.dq_d[i]) / p.controller_dt
        st.ddq_d[i] += a * (raw - st.ddq_d[i])
        s.q_ref[i] = st.q_d[i]  # the reference at the update's start
        st.dq_d[i] = s.dq_new[i]
        st.q_d[i] += p.controller_dt * s.dq_new[i]


@ir_inline_kernel
def _rate_from_step(p, st, s):
    r"""A stepped form's rate, :math:`\dot q_d = (q_d(t + \Delta t) - q_d(t)) / \Delta t`.

    ``s.q_ref`` holds :math:`q_d(t)`; the low-passed difference of the rate goes into
    :math:`\ddot q_d`.
    """
    a = p.accel_alpha
    for i in range(7):
        dq = (st.q_d[i] - s.q_ref[i]) / p.controller_dt
        raw = (dq - st.dq_d[i]) / p.controller_dt
        st.ddq_d[i] += a * (raw - st.ddq_d[i])
        st.dq_d[i] = dq


@ir_inline_kernel
def _closed_euler_rate(p, st, s):
    r"""``s.dq_new`` = :math:`J_v^f(q_d)^+ (\dot X^l + K_r (X^l(t) + p n - x^f(q_d)))`.

    :math:`X^l(t)` is the leader's hand at the tick's start (``s.hand_l0``), where
    :math:`q_d` is; the pseudo-inverse is damped as the Euler form's (``reference_damping_max``).

    The Jacobian and the hand at :math:`q_d` (``s.pinv_f``, the numbers of
    :func:`~bimanual.ik.paper.pinv_start`) come from the link trig of :math:`q_d` in
    ``s.data``, which the feed-forward of :func:`_control`, evaluated at this :math:`q_d`
    too, then reuses rather than computing it again.
    """
    link_trig(p.follower, s.data, st.q_d)
    jacobian_from_trig(p.follower, s.data, s.pinv_f.T, s.pinv_f.J)
    for i in range(3):
        for j in range(7):
            s.pinv_f.J0[i, j] = s.pinv_f.J[i, j]
    for r in range(3):
        target = s.view_hand_l0[r] + p.reference_offset[r]
        s.x_f[r] = s.view_v_l[r] + p.reference_gain * (target - s.pinv_f.T[r, 3])
    _pinv_rate(p, s, s.pinv_f.J0, s.x_f)


@ir_inline_kernel
def _pinv_rate(p, s, J, xdot):
    r"""``s.dq_new`` = :math:`J^{\#} \dot X`, damped by the rule of :mod:`bimanual.ik.dls`.

    Undamped (``reference_damping_max = 0``, the paper's) it goes straight to
    :func:`~bimanual.ik.dls.dls_into` with :math:`\lambda^2 = 0`: the rule's smallest
    eigenvalue (an ``acos`` and a ``cos``) could only give that :math:`\lambda^2`.
    """
    if p.reference_damping_max == 0.0:
        dls_into(J, xdot, 0.0, s.dls.G, s.dls.w, s.dq_new)
    else:
        pinv_velocity(
            J, xdot, p.reference_damping_max, p.reference_sigma_threshold, s.dls, s.dq_new
        )


@ir_inline_kernel
def _control(p, law, st, s):
    """The law, the model terms of its torque structure, and the torque reference it holds.

    For the paper's structure (``STRUCTURE_FEEDFORWARD``, Eq. 15):

    .. math:: \\tau_{ff} = M(q_d)\\ddot q_d + C(q_d, \\dot q_d)\\dot q_d + G(q_d) + J^T F^f
              + \\tau_x, \\qquad
              \\tau^{ref} = \\tau_{ff} + K_p (q_d - \\hat q) + K_d (\\dot q_d - \\hat{\\dot q})

    at the update's start, on what the controller sees (:func:`_view`: :math:`\\hat q`,
    :math:`\\hat{\\dot q}`, the hand's force, :math:`F^f = -f` the force the hand exerts on
    the ball, and the Jacobian there). :math:`M` includes the drives' inertia if the
    controller's model has it (``follower.motors.in_model``). The other structures
    (:mod:`bimanual.control.registry`) take their model terms from
    :mod:`bimanual.control.model_terms`. ``st.tau_cmd`` holds :math:`\\tau^{ref}` until the
    next update, and ``st.tau_fb`` its feedback part (:func:`_feedback`).
    """
    for i in range(7):
        s.e[i] = s.q_ref[i] - s.view_q[i]
        s.de[i] = st.dq_d[i] - s.view_dq[i]
    _model_view(p, st, s)
    law(p.law_params, st.memory, s.e, s.de, s.law_view, p.controller_dt, s.kp, s.kd, s.tau_x)
    if p.structure == STRUCTURE_FEEDFORWARD:
        if p.reference != REFERENCE_CLOSED_EULER:  # that form left q_ref's link trig in s.data
            link_trig(p.follower, s.data, s.q_ref)
        rnea(p.follower, s.data, st.dq_d, st.ddq_d, s.zero3, s.tau_ff)
    elif p.structure == STRUCTURE_INVERSE_DYNAMICS:
        inverse_dynamics_torque(
            p.follower, s.data, s.view_q, s.view_dq, st.ddq_d, s.e, s.de, s.kp, s.kd, s.v_r,
            s.zero3, s.tau_ff,
        )  # fmt: skip
    if p.structure != STRUCTURE_CARTESIAN:  # the cartesian law shapes the contact force itself
        for j in range(7):
            comp = 0.0
            for i in range(3):
                comp -= s.view_jac[i, j] * s.view_force[i]
            s.tau_ff[j] += comp
            s.tau_contact[j] = comp
    for j in range(7):
        s.tau_ff[j] += s.tau_x[j]
    if p.structure == STRUCTURE_INVERSE_DYNAMICS:  # the gains act inside M(q)(...)
        for i in range(7):
            st.tau_cmd[i] = s.tau_ff[i]
    else:
        for i in range(7):
            st.tau_cmd[i] = s.tau_ff[i] + s.kp[i] * s.e[i] + s.kd[i] * s.de[i]
    _feedback(p, st, s)


@ir_inline_kernel
def _feedback(p, st, s):
    r"""``st.tau_fb``: the feedback part of the torque reference, what the controller adds.

    The reference splits into a *feed-forward*, the nominal model's torque along the
    reference with the measured contact force compensated, known before any tracking error
    is seen, and a *feedback*, everything else: what the errors and the law's own torque
    :math:`\tau_x` (its switching, its adaptive payload term, its hand wrench) add. With
    :math:`e = q_d - \hat q`, :math:`\dot e = \dot q_d - \hat{\dot q}` and
    :math:`\tau_c = J^T F^f` (:func:`_control`), per structure
    (:mod:`bimanual.control.registry`):

    ``STRUCTURE_FEEDFORWARD``, Eq. (15), :math:`\tau = K_p e + K_d \dot e + \tau_{ff}`:

    .. math:: \tau_{ff} = M(q_d)\ddot q_d + C(q_d, \dot q_d)\dot q_d + G(q_d) + \tau_c,
              \qquad \tau_{fb} = K_p e + K_d \dot e + \tau_x

    ``STRUCTURE_INVERSE_DYNAMICS`` (the gains act inside :math:`M`):

    .. math:: \tau_{ff} = M(\hat q)\ddot q_d + C(\hat q, \hat{\dot q})\hat{\dot q}
              + G(\hat q) + \tau_c, \qquad
              \tau_{fb} = \tau - \tau_{ff} = M(\hat q)(K_p e + K_d \dot e) + \tau_x

    ``STRUCTURE_PASSIVITY`` (:math:`\dot q_r = \dot q_d + \Lambda e`; the Christoffel form
    is linear in its second argument, so the :math:`\Lambda` terms are feedback):

    .. math:: \tau_{ff} = M(\hat q)\ddot q_d + C(\hat q, \hat{\dot q})\dot q_d + G(\hat q)
              + \tau_c, \qquad
              \tau_{fb} = M(\hat q)\Lambda\dot e + C(\hat q, \hat{\dot q})\Lambda e
              + \tau_x + K_p e + K_d \dot e

    ``STRUCTURE_CARTESIAN``: :math:`\tau_{ff} = G(\hat q)` (the tick adds no contact
    compensation; the law's hand force, its squeeze set point included, is its own
    regulation of the grip), :math:`\tau_{fb} = \tau_x + K_p e + K_d \dot e`.

    The first and last are the law's outputs, summed; the other two take one more
    Newton-Euler pass at the seen state (:mod:`bimanual.control.model_terms`), on the
    frames their structure's pass left in ``s.data``, and the difference. A law with zero
    gains and no torque of its own has :math:`\tau_{fb} = 0` (the first, last) or the
    rounding of :math:`\tau_{ff}` (the others).
    """
    if p.structure == STRUCTURE_INVERSE_DYNAMICS or p.structure == STRUCTURE_PASSIVITY:
        if p.structure == STRUCTURE_INVERSE_DYNAMICS:
            inverse_dynamics_feedforward(p.follower, s.data, s.view_dq, st.ddq_d, s.zero3,
                                         s.tau_model)  # fmt: skip
        else:
            passivity_feedforward(p.follower, s.data, s.view_dq, st.dq_d, st.ddq_d, s.tau_model,
                                  s.hand_acc)  # fmt: skip
        for i in range(7):
            st.tau_fb[i] = st.tau_cmd[i] - (s.tau_model[i] + s.tau_contact[i])
    else:
        for i in range(7):
            st.tau_fb[i] = s.tau_x[i] + s.kp[i] * s.e[i] + s.kd[i] * s.de[i]


@ir_inline_kernel
def _model_view(p, st, s):
    """What the law sees before it is called: the view, and its structure's model terms.

    The passivity and cartesian structures evaluate their model terms here, at the seen
    state, into ``s.tau_ff`` and the view's model slots (:mod:`bimanual.control.model_terms`);
    the passivity structure's :math:`\\Lambda` is the law's first seven parameters.
    """
    fill_view(
        s.law_view, s.view_q, s.view_dq, s.q_ref, st.dq_d, st.ddq_d, s.view_hand, s.view_jac,
        s.view_force, s.view_hand_l0, p.reference_offset, s.view_v_l,
    )  # fmt: skip
    if p.structure == STRUCTURE_PASSIVITY:
        passivity_torque(
            p.follower, s.data, s.view_q, s.view_dq, st.dq_d, st.ddq_d, s.e, s.de,
            p.law_params, s.v_r, s.a_r, s.hand_acc, s.payload_terms, s.law_view, s.tau_ff,
        )  # fmt: skip
    elif p.structure == STRUCTURE_CARTESIAN:
        cartesian_terms(p.follower, s.data, s.view_q, s.law_view, s.tau_ff)


@ir_inline_kernel
def _digital_plant(p, st, s, buf, h):
    """The boards' torque held over the tick (saturated), the arm integrated by RK4.

    The boards turn the held reference ``st.tau_cmd`` into the motors' torque
    (:func:`bimanual.tick.board.board_torque`: at once, or through the torque loop, plus any
    friction compensation at the boards' velocity); the plant feels it less its friction.
    ``buf`` holds the frames, hand and Jacobian at the tick's start (from :func:`_measure`),
    so the first stage of the first substep does not compute them again.
    """
    board_torque(
        p.torque_loop, p.compensation, p.torque_limit, st.tau_cmd, st.torque_integral,
        st.dq_meas, s.fric, s.tau,
    )  # fmt: skip
    for m in range(p.plant_substeps):
        code = rk4_hold_step(
            p.plant, p.ball, st.q_f, st.dq_f, h, m * h, s.hand_l0, st.v_l, s.tau, p.friction,
            buf, m == 0,
        )  # fmt: skip
        if code != STEP_OK:
            return code
    return STEP_OK


@ir_inline_kernel
def _implicit_plant(p, st, s, buf, h):
    """PD taken implicitly at every plant step, reference interpolated over the tick.

    As in :func:`_digital_plant`, the first step starts from the state :func:`_measure`
    prepared in ``buf``.
    """
    for m in range(p.plant_substeps):
        c = (m + 1.0) / p.plant_substeps
        for i in range(3):
            s.hand_sub[i] = s.hand_l0[i] + m * h * st.v_l[i]
        for i in range(7):
            s.q_sub[i] = s.q_ref[i] + c * (st.q_d[i] - s.q_ref[i])
        if m == 0:
            contact_from_prepared(p.ball, st.dq_f, s.hand_sub, st.v_l, buf)
        else:
            hand_contact(p.follower, p.ball, st.q_f, st.dq_f, s.hand_sub, st.v_l, buf)
        code = implicit_pd_step(
            p.plant, st.q_f, st.dq_f, h, s.tau_ff, s.kp, s.kd, s.q_sub, st.dq_d,
            buf.force, p.torque_limit, buf, s.tau,
        )  # fmt: skip
        if code != STEP_OK:
            return code
    return STEP_OK


@ir_inline_kernel
def _diverged(p, st):
    for i in range(7):
        if not (np.isfinite(st.q_f[i]) and np.isfinite(st.q_l[i])):
            return True
        if not abs(st.dq_f[i]) <= p.max_joint_speed:
            return True
    return False


@ir_inline_kernel
def _outcome(p, st, s, code):
    """The run's status after a tick: diverged, ball dropped or damaged, or still running.

    With ``drop_on_palm_tilt``, the grip is checked after the squeeze by ``loss_criterion``:
    a palm's contact force out of its friction cone (``s.grip``, from :func:`_grip`:
    ``FRICTION_SLIPPED``) or, the angle rule, a palm tilted beyond ``max_palm_tilt``
    (``s.tilt``, from :func:`_palm_tilt`: ``PALM_TILTED``); either is the outcome
    ``ball_dropped``.
    """
    if code != STEP_OK or _diverged(p, st):
        return DIVERGED
    state = ball_state(p.ball, compression(p.ball, st.hand_l, st.hand_f))
    if state == DROPPED:
        return BALL_DROPPED
    if state == DAMAGED:
        return BALL_DAMAGED
    if not p.drop_on_palm_tilt:
        return RUNNING
    if p.loss_criterion == LOSS_PALM_TILT:
        if s.tilt[0] > p.max_palm_tilt or s.tilt[1] > p.max_palm_tilt:
            return PALM_TILTED
    elif s.grip[0] < 0.0 or s.grip[1] < 0.0:
        return FRICTION_SLIPPED
    return RUNNING


#: ``n`` for :func:`tick_loop` that records the initial state as row 0 instead of running.
RECORD_START = -1


@compiled
def run_ticks(loop, targets, rec, n):
    """Run ``n`` ticks: tick ``j`` moves the leader from ``targets[j]`` to ``targets[j+1]``.

    Row ``j+1`` of ``rec`` receives the state after tick ``j``; time is counted from the
    run's start (``st.status[1]`` ticks done so far), so a live session can call this chunk
    after chunk. Stops at the first terminal event (status in ``st.status[0]``) and returns
    the number of ticks run. ``targets`` and ``rec`` are C-contiguous float64 rows.

    The loop itself is :func:`tick_loop`, compiled without reference counting and called
    through the handle's function pointer (``loop.run``): this function only unpacks the
    handle (which needs numba's runtime), once per call, not per tick. Through the pointer,
    the loop's machine code is not linked into this function and generated a second time
    (it was 9 s of the first run's compilation).
    """
    return loop.run(loop.params, loop.law, loop.state, loop.scratch, loop.buffers, targets, rec, n)


@internal_kernel
def tick_loop(p, law, st, s, buf, targets, rec, n):
    """:func:`run_ticks` on the handle's fields; ``n = RECORD_START``: :func:`record_start`."""
    h = p.dt / p.plant_substeps
    # Measure the state as it is now: the tick reads the measured hand, Jacobian and force
    # from ``buf``, and its first plant stage reuses the frames. Recomputing them here
    # (identically, for a run continued chunk by chunk) keeps that valid whatever happened
    # to ``buf`` or the state between calls, e.g. a live session's new handle.
    f_mag = _measure(p, st, buf)
    _leader_frames(p, st, s)
    if n == RECORD_START:
        _palm_tilt(p, st, s, buf)
        _ball_at_rest(st)
        _grip(p, st, s, buf, f_mag, False)
        _record(rec, 0, 0.0, targets[0], p, st, s, buf, f_mag)
        return 0
    for j in range(n):
        if st.status[0] != RUNNING:
            return j
        k = st.status[1]
        _leader_step(p, st, targets[j], targets[j + 1], s)
        _push_leader(st, k + 1)
        _controller_update(p, law, st, s, buf, k)
        if p.servo == SERVO_DIGITAL:
            code = _digital_plant(p, st, s, buf, h)
        else:
            code = _implicit_plant(p, st, s, buf, h)
        f_mag = _measure(p, st, buf)
        _sense(p, st, s, buf, k + 1)
        _palm_tilt(p, st, s, buf)
        _grip(p, st, s, buf, f_mag, True)
        st.status[1] += 1
        _record(rec, j + 1, st.status[1] * p.dt, targets[j + 1], p, st, s, buf, f_mag)
        st.status[0] = _outcome(p, st, s, code)
    return n


@ir_inline_kernel
def _controller_update(p, law, st, s, buf, k):
    """On the controller's ticks (every ``controller_every``-th): its view of the state
    (:func:`_view`), the reference (:func:`_reference_step`) and the law with its torque
    structure (:func:`_control`); between them ``st.tau_cmd`` is held. Both :func:`tick_loop`
    and :func:`controller_step` run it."""
    if k % p.controller_every == 0:
        _view(p, st, s, buf, k)
        _reference_step(p, st, s)
        _control(p, law, st, s)


@ir_inline_kernel
def _push_leader(st, k):
    """The leader's hand after tick ``k - 1`` into its ring (row ``k`` modulo its length)."""
    row = st.seen_l[k % st.seen_l.shape[0]]
    for i in range(3):
        row[i] = st.hand_l[i]


@ir_inline_kernel
def _view(p, st, s, buf, k):
    r"""What the PC-side controller sees at tick ``k``: the sensed state ``latency_ticks`` old.

    The follower's sensed joints, velocities and hand force of tick :math:`k - L`, and the
    leader's hand over the controller's period before the freshest one it can see,
    :math:`X^l_{k+1-L}` and :math:`X^l_{k+1-L-n_c}` (the leader's own step of this tick
    comes first, so with no latency the reference follows it as the paper's does). Before
    the run's start, the initial state (:func:`bimanual.sim.run.initial_state` fills the
    rings). With an exact view (no sensing, no latency) it is the tick's measured state and
    Jacobian; otherwise the Jacobian is evaluated at the seen joints.
    """
    if p.view_exact:  # the tick's own state, as measured at its start, and its Jacobian
        exact(st.q_f, st.dq_f, buf.force, s.view_q, s.view_dq, s.view_force)
        copy_matrix(buf.J, s.view_jac)
        for i in range(3):
            s.view_hand[i] = buf.hand[i]
    else:
        ring_read(st.seen_f, max(k - p.latency_ticks, 0), s.view_q, s.view_dq, s.view_force)
        hand_jacobian_at(p.follower, s.data, s.view_q, s.view_hand, s.view_jac)
    leader_seen(
        st.seen_l, k + 1 - p.latency_ticks, p.controller_every, p.controller_dt,
        s.view_hand_l0, s.view_hand_l, s.view_v_l,
    )  # fmt: skip


@ir_inline_kernel
def _sense(p, st, s, buf, k):
    """The sensors at tick ``k`` (the state after the plant): :mod:`bimanual.tick.sensors`.

    Sets ``st.q_meas``, ``st.dq_meas`` and ``st.force_meas``, the torque estimate every
    ``ft_period_ticks`` when the torque loop runs, and row ``k`` of the controller's ring.
    The work is in small-argument kernels: this helper is inlined into the loop, and what it
    inlines is typed again there, against the loop's large records.
    """
    se = p.sensing
    if se.enabled:
        read_encoders(se, st.q_f, st.rotors, k, p.dt, s.theta, s.fric, st.q_meas, st.dq_meas)
        if k % se.ft_period_ticks == 0:
            sample_ft(se, buf.force, st.rng, st.force_meas)
    else:
        exact(st.q_f, st.dq_f, buf.force, st.q_meas, st.dq_meas, st.force_meas)
    if p.torque_loop.enabled and k % se.ft_period_ticks == 0:
        estimate_torque(
            se, p.follower, s.est_data, st.q_meas, st.dq_meas, st.force_meas, p.dt,
            st.est_dq, st.est_ddq, st.tau_est,
        )  # fmt: skip
        integrate_torque_error(p.torque_loop, p.torque_limit, st.tau_cmd, st.tau_est,
                               st.torque_integral)  # fmt: skip
    ring_row(st.seen_f, k, st.q_meas, st.dq_meas, st.force_meas)


def record_start(loop: Any, x0: np.ndarray, rec: np.ndarray) -> None:
    """Measure the initial state and write it as row 0 of ``rec`` (``x0``: the first target).

    The same compiled loop as :func:`run_ticks` (``n = RECORD_START``), so that the first
    run compiles one loop, not a second copy of its measuring and recording helpers.
    """
    run_ticks(loop, np.ascontiguousarray(x0, dtype=np.float64).reshape(1, 3), rec, RECORD_START)


@compiled
def controller_step(loop, x_prev, x_next, hand_l):
    r"""The tick's controller on a state measured by another plant: the leader to ``x_next``.

    For a backend whose plant is not the tick's (:mod:`bimanual.backends.mujoco`), the same
    code as :func:`tick_loop` runs, in its order, on what that plant measured at the tick's
    start, which the caller writes into the handle first: the follower's joints and
    velocities (``st.q_f``, ``st.dq_f``) and the ball's force on its hand
    (``buffers.force``); ``hand_l`` is the leader's hand it measured [m]. In order:

    1. the leader's IK step from ``x_prev`` toward ``x_next`` (:func:`_leader_step`):
       ``st.q_l`` is the leader's *command*, ``s.dq_l`` its rate over the tick;
    2. the leader's ring (:func:`_push_measured_leader`) and the sensors on the measured
       state (:func:`_sense`, which fills the controller's ring);
    3. on the controller's ticks, the view (:func:`_view`), the reference
       (:func:`_reference_step`) and the law with its torque structure (:func:`_control`),
       as the tick does (:func:`_controller_update`);
    4. the boards' torque, saturated, into ``scratch.tau`` [N m]
       (:func:`~bimanual.tick.board.board_torque`), held over the tick by the caller.

    The tick is counted in ``st.status[1]``. The handle's parameters must have
    ``view_exact`` false: the view is read from the rings (the tick's exact view reads the
    frames of its own plant, which this plant does not have). Given the state of an
    analytic run at a tick, its measured force and its leader hand, this writes that tick's
    ``tau``, ``q_d``, ``kp``, ``kd`` to the bit (``tests/mujoco/test_mujoco_control.py``).
    """
    controller_fields(
        loop.params, loop.law, loop.state, loop.scratch, loop.buffers, x_prev, x_next, hand_l
    )


@internal_kernel
def controller_fields(p, law, st, s, buf, x_prev, x_next, hand_l):
    """:func:`controller_step` on the handle's fields, without reference counting: the
    MuJoCo loop's compiled tick calls it so (with the runtime, each tick's reads of the
    records' arrays paid an atomic increment and decrement each)."""
    k = st.status[1]
    _leader_frames(p, st, s)
    _leader_step(p, st, x_prev, x_next, s)
    _push_measured_leader(st, s, hand_l, k)
    _sense(p, st, s, buf, k)
    _controller_update(p, law, st, s, buf, k)
    board_torque(
        p.torque_loop, p.compensation, p.torque_limit, st.tau_cmd, st.torque_integral,
        st.dq_meas, s.fric, s.tau,
    )  # fmt: skip
    st.status[1] += 1


@ir_inline_kernel
def _push_measured_leader(st, s, hand_l, k):
    r"""The leader's ring from its hand measured at tick ``k``'s start, ``hand_l``.

    Row ``k`` is that hand; row ``k + 1``, the hand at the tick's end as the controller
    expects it, is the command's hand there plus the servo's offset at the start:

    .. math:: X^l_{k+1} = x(q_c(t + \Delta t)) + (X^l_k - x(q_c(t)))

    (``st.hand_l + (hand_l - s.hand_l0)`` after :func:`_leader_step`): the measured hand
    moved by the command's step. When the measured hand is the command's, as in the
    analytic tick, both rows are the ones :func:`_push_leader` writes, to the bit.
    """
    n = st.seen_l.shape[0]
    now = st.seen_l[k % n]
    end = st.seen_l[(k + 1) % n]
    for i in range(3):
        now[i] = hand_l[i]
        end[i] = st.hand_l[i] + (hand_l[i] - s.hand_l0[i])


__all__ = [
    "BALL_DAMAGED",
    "BALL_DROPPED",
    "DIVERGED",
    "FRICTION_SLIPPED",
    "IK_CLIK",
    "IK_PAPER",
    "LOSS_FRICTION_CONE",
    "LOSS_PALM_TILT",
    "N_COLUMNS",
    "PALM_TILTED",
    "RECORD_START",
    "REFERENCE_CLIK",
    "REFERENCE_CLOSED_EULER",
    "REFERENCE_PAPER_EULER",
    "REFERENCE_PAPER_RK4",
    "RUNNING",
    "SIGNALS",
    "STRUCTURE_CARTESIAN",
    "STRUCTURE_FEEDFORWARD",
    "STRUCTURE_INVERSE_DYNAMICS",
    "STRUCTURE_PASSIVITY",
    "TickParams",
    "TickScratch",
    "TickState",
    "controller_fields",
    "controller_step",
    "record_start",
    "run_ticks",
    "signal_slices",
    "tick_loop",
    "tick_scratch",
]
