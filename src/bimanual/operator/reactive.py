r"""The reactive operator: the human arm at the device handle as a seeded mass-damper-spring.

The operator intends a plan :math:`p(t)` (a seeded :class:`HumanOperator`'s minimum-jerk
reaches, dwells and tremor, in the device frame) and holds the handle with an arm of
endpoint mass :math:`m`, damping :math:`b` and stiffness :math:`k` (one value per axis:
an isotropic arm, assumed) pulled towards that plan; the device pushes the hand with the
rendered force :math:`F`:

.. math:: m \ddot x = k (p - x) + b (\dot p - \dot x) + m \ddot p + F

The :math:`m \ddot p` term is the operator's internal model of its own arm's inertia (the
planned motion is the one the arm makes when nothing pushes it; assumed, after the
equilibrium-trajectory models of Flash 1987 with a feed-forward of the planned
acceleration). In the deviation :math:`e = x - p` the plan drops out:

.. math:: m \ddot e + b \dot e + k e = F

which is stepped exactly for a force held over each tick (zero-order hold,
:func:`handle_matrices`): with :math:`F = 0` and :math:`e(0) = \dot e(0) = 0` the handle is
the plan to the bit, and a constant :math:`F` settles at :math:`e = F / k`.

:func:`sample_arm` draws :math:`k, b, m` for one seeded human from the scenario's ranges
(``[human_arm]``); :func:`channel_schedule` is the seeded delayed, jittered and lossy link
between device and simulation; :func:`reactive_tick` is the per-tick stage: the channel,
the passivity observer and controller on the force-feedback port, and the handle's step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg

from bimanual._jit import compiled
from bimanual.operator.source import require
from bimanual.operator.synthetic import HumanOperator

#: Added to the operator's seed to draw its arm, so the arm and the plan's draws differ.
ARM_STREAM = 0xA3


@dataclass(frozen=True)
class ReactiveHuman(HumanOperator):
    """A seeded human-like operator whose handle reacts to the rendered force.

    As a :class:`~bimanual.operator.source.Source`, its positions are the intended plan
    (the :class:`HumanOperator` of the same seed and parameters, to the bit); the handle's
    motion exists only in a run, where the simulation's force pushes it
    (:func:`reactive_tick`). Its arm (:func:`sample_arm`) is drawn from the same seed.
    """


class ArmRanges(NamedTuple):
    """The ranges one seeded human's arm is drawn from (``[human_arm]``, SI)."""

    stiffness_n_per_m: tuple[float, float]
    damping_n_s_per_m: tuple[float, float]
    mass_kg: tuple[float, float]


class Arm(NamedTuple):
    """One human's endpoint impedance at the handle."""

    stiffness: float  # k [N/m]
    damping: float  # b [N s/m]
    mass: float  # m [kg]


def check_arm(arm: Arm, where: str = "human_arm") -> None:
    """Refuse a stiffness, damping or mass that is not finite and > 0 (damping >= 0)."""
    for key, value, low in (
        ("stiffness_n_per_m", arm.stiffness, 0.0),
        ("mass_kg", arm.mass, 0.0),
    ):
        require(math.isfinite(value) and value > low, f"{where}.{key}: must be > 0, got {value}")
    require(
        math.isfinite(arm.damping) and arm.damping >= 0.0,
        f"{where}.damping_n_s_per_m: must be >= 0, got {arm.damping}",
    )


def sample_arm(seed: int, ranges: ArmRanges) -> Arm:
    """The arm of human ``seed``: each value uniform in its range, from its own stream.

    .. math:: k \\sim U(k_{min}, k_{max}),\\; b \\sim U(b_{min}, b_{max}),\\;
              m \\sim U(m_{min}, m_{max})
    """
    rng = np.random.default_rng([int(seed), ARM_STREAM])
    k, b, m = (float(rng.uniform(lo, hi)) for lo, hi in ranges)
    arm = Arm(k, b, m)
    check_arm(arm)
    return arm


def handle_matrices(arm: Arm, dt: float) -> tuple[np.ndarray, np.ndarray]:
    r"""Exact zero-order-hold step of :math:`m \ddot e + b \dot e + k e = F` over ``dt``.

    .. math:: \begin{pmatrix} e \\ \dot e \end{pmatrix}_{j+1}
              = \Phi \begin{pmatrix} e \\ \dot e \end{pmatrix}_j + \Gamma F_j, \quad
              \exp\left(\begin{pmatrix} A & B \\ 0 & 0 \end{pmatrix} \Delta t\right)
              = \begin{pmatrix} \Phi & \Gamma \\ 0 & 1 \end{pmatrix}

    with :math:`A = ((0, 1), (-k/m, -b/m))`, :math:`B = (0, 1/m)`. Returns ``(Phi (2, 2),
    Gamma (2,))``.
    """
    check_arm(arm)
    block = np.zeros((3, 3))
    block[0, 1] = 1.0
    block[1, 0] = -arm.stiffness / arm.mass
    block[1, 1] = -arm.damping / arm.mass
    block[1, 2] = 1.0 / arm.mass
    step = scipy.linalg.expm(block * dt)
    return np.ascontiguousarray(step[:2, :2]), np.ascontiguousarray(step[:2, 2])


def channel_schedule(
    n: int,
    dt: float,
    delay_s: float,
    jitter_s: float,
    loss: float,
    rng: np.random.Generator,
    jitter_buffer: bool = False,
) -> np.ndarray:
    r"""Which packet a receiver holds at each tick: ``latest[j]``, -1 before the first.

    Packet :math:`i` is sent at tick :math:`i` (:math:`i = 0..n`) and arrives at tick
    :math:`a_i = i + \lceil (d + u_i) / \Delta t \rceil`, :math:`u_i \sim U(0, \sigma)`
    (``jitter_s``), unless lost (probability ``loss``, each packet independently). The
    receiver keeps the newest packet it has (by send tick) and holds it:

    .. math:: \text{latest}_j = \max\{i : a_i \le j,\ i \text{ not lost}\}

    With ``jitter_buffer`` it plays the packets out at the fixed delay
    :math:`D_p = \lceil (d + \sigma) / \Delta t \rceil` (every packet has arrived by then:
    :func:`bimanual.teleop.channel.playout_ticks`, the live channel's same rule), so that
    jitter does not make the held packet jump several periods at once:

    .. math:: \text{latest}_j = \max\{i : i \le j - D_p,\ i \text{ not lost}\}

    The draws do not depend on what is sent, so the schedule is made before the run and a
    run over the channel repeats exactly for a seed.
    """
    require(
        delay_s >= 0.0 and math.isfinite(delay_s), f"channel.delay_s: must be >= 0, got {delay_s}"
    )
    require(
        jitter_s >= 0.0 and math.isfinite(jitter_s),
        f"channel.jitter_s: must be >= 0, got {jitter_s}",
    )
    require(0.0 <= loss <= 1.0, f"channel.loss_probability: must be in [0, 1], got {loss}")
    sent = np.arange(n + 1)
    lag = np.ceil((delay_s + rng.uniform(0.0, 1.0, size=n + 1) * jitter_s) / dt - 1e-9)
    arrival = sent + lag.astype(np.int64)
    kept = rng.uniform(0.0, 1.0, size=n + 1) >= loss
    if jitter_buffer:  # the same draws: the losses are those of the newest-arrived rule
        arrival = sent + math.ceil((delay_s + jitter_s) / dt - 1e-9)
    latest = np.full(n + 1, -1, dtype=np.int64)
    ok = kept & (arrival <= n)
    np.maximum.at(latest, arrival[ok], sent[ok])
    return np.maximum.accumulate(latest)


#: Columns of the reactive trace, one row per tick (row 0 the initial state), by name.
TRACE: tuple[tuple[str, int], ...] = (
    ("plan", 3),  # [m] the intended handle position p, device frame
    ("handle", 3),  # [m] the handle position x, device frame
    ("deviation", 3),  # [m] x - p, the hand off its intended plan (e + c)
    ("deviation_v", 3),  # [m/s] de/dt of the arm's deviation e = x - (p + c)
    ("handle_v", 3),  # [m/s] the handle velocity as the device estimates it: (x_j - x_j-1) / dt
    ("force_sent", 3),  # [N] the force the simulation renders (gain, limit), device frame
    ("force_handle", 3),  # [N] the force on the hand over the tick: received, damped
    ("energy", 1),  # [J] the passivity observer's energy, into the network from the hand
    ("pc_damping", 1),  # [N s/m] the passivity controller's damping over the tick
    ("correction", 3),  # [m] c, the corrective loop's shift of the plan (0 when off)
    ("seen_error", 3),  # [m] p - y: the plan against the leader's hand y, device frame
)
TRACE_COLUMNS = sum(w for _, w in TRACE)


def trace_slices() -> dict[str, slice]:
    """Each trace column's slice, by name."""
    out, start = {}, 0
    for name, width in TRACE:
        out[name] = slice(start, start + width)
        start += width
    return out


_T = trace_slices()
_PLAN, _X, _E3, _DE = (
    _T["plan"].start,
    _T["handle"].start,
    _T["deviation"].start,
    _T["deviation_v"].start,
)
_V, _FS, _FH = _T["handle_v"].start, _T["force_sent"].start, _T["force_handle"].start
_E, _ALPHA = _T["energy"].start, _T["pc_damping"].start
_C, _SEEN = _T["correction"].start, _T["seen_error"].start


class Stage(NamedTuple):
    """What :func:`reactive_tick` reads: the arm's step, the channel, the port's settings."""

    phi: np.ndarray  # (2, 2) exact step of the deviation (handle_matrices)
    gamma: np.ndarray  # (2,)
    down: np.ndarray  # (n + 1,) int64 channel_schedule of the force, simulation -> device
    up: np.ndarray  # (n + 1,) int64 channel_schedule of the position, device -> simulation
    half: np.ndarray  # (3,) device workspace half sides [m]
    rotation: np.ndarray  # (3, 3) device-to-root rotation
    scale: float  # root metres per device metre
    origin: np.ndarray  # (3,) root target of the device origin [m]
    gain: float  # device force per newton on the leader's hand
    limit: float  # [N] the largest rendered force (norm)
    passivity: bool  # the passivity controller on
    min_speed2: float  # [m^2/s^2] below this squared speed the controller adds no damping
    max_damping: float  # [N s/m] the controller's largest damping
    dt: float  # [s] the tick
    reference: np.ndarray  # (3,) [N] force subtracted before rendering (0: the force itself)
    correction: bool  # the corrective loop on what the operator sees
    seen_ticks: int  # the corrective loop's delay [ticks]: reaction plus the channel's delay
    correction_gain: float  # [1/s] K_c, the corrective loop's gain


def start_trace(plan: np.ndarray) -> np.ndarray:
    r"""The trace of a run whose intended plan is ``plan`` (n + 1, 3): the hand on the plan
    at rest relative to it (:math:`e = \dot e = 0`), no force, no energy."""
    trace = np.zeros((plan.shape[0], TRACE_COLUMNS))
    trace[:, _PLAN : _PLAN + 3] = plan
    trace[0, _X : _X + 3] = plan[0]
    return trace


@compiled
def render(force, reference, rotation, gain, limit, out):
    r"""The force the device renders for the ball's force ``f`` on the follower's hand.

    .. math:: F = -g R^T (f - f_{ref}) \min(1, F_{max} / \lVert g R^T (f - f_{ref}) \rVert)

    (the live loop's rendering, :math:`f_{ref} = 0`: the ball pushes the leader's hand with
    :math:`-f`; ``device.force_feedback_rendered = "force-error"``: :math:`f_{ref}` is the
    force at the run's start, the grasp's squeeze); a force that is not finite renders as
    none.
    """
    norm2 = 0.0
    for i in range(3):
        v = 0.0
        for r in range(3):
            v -= gain * rotation[r, i] * (force[r] - reference[r])
        out[i] = v
        norm2 += v * v
    if not math.isfinite(norm2):
        for i in range(3):
            out[i] = 0.0
        return
    norm = math.sqrt(norm2)
    if norm > limit:
        for i in range(3):
            out[i] *= limit / norm


@compiled
def reactive_tick(st, trace, j, force_sim, seen, target):
    r"""The operator's tick ``j``: from the state at :math:`t_j` to the handle at
    :math:`t_{j+1}` and the leader's target the simulation receives for it.

    ``trace[j]`` holds the state at :math:`t_j` (``plan`` filled for every row beforehand,
    :func:`start_trace`); ``force_sim`` (3,) the ball's force on the follower's hand at
    :math:`t_j` [N]; ``seen`` (3,) the leader's hand at :math:`t_j` [m, root frame];
    ``target`` (3,) receives the root-frame target. In order:

    1. the simulation renders :math:`F^s_j` (:func:`render`) and sends it; the device
       holds the newest force received, :math:`F_j = F^s_{down_j}` (0 before any);
    2. passivity controller (when on): with the observer's energy :math:`E_j` and the
       handle's velocity :math:`v_j`, the port's energy after the tick is predicted as
       :math:`E_j - F_j \cdot v_j \Delta t`; when that is negative, the device adds the
       damping :math:`\alpha = -(E_j - F_j \cdot v_j \Delta t) / (\Delta t
       \lVert v_j \rVert^2)`, at most :math:`\alpha_{max}` (the damper acts over the
       tick at the velocity it saw: above :math:`m / \Delta t` it would reverse a hand of
       mass :math:`m` within the tick, and the controller itself would generate energy),
       :math:`F_j \leftarrow F_j - \alpha v_j` (the variable damper of Hannaford and Ryu
       2002, one step ahead), scaled back to the device's limit if it exceeds it (then,
       as at the damping's cap, the energy may stay below zero);
    3. the corrective loop (when on): the operator sees the leader's hand in the device
       frame, :math:`y_j = R^T (X_j - o) / s`, and its error from the plan
       :math:`s_j = p_j - y_j`; it shifts its plan by the error it saw :math:`D` ticks
       ago (the reaction delay plus the channel's), an integrator (the crossover model's
       form): :math:`c_{j+1} = c_j + K_c \Delta t\, s_{j-D}` (:math:`c = 0` while
       :math:`j < D`);
    4. the hand under :math:`F_j`, pulled towards the corrected plan :math:`u = p + c`:
       per axis the arm's deviation :math:`e = x - u` steps exactly,
       :math:`(e, \dot e)_{j+1} = \Phi (e, \dot e)_j + \Gamma F_j`, :math:`x = u + e`
       (the correction is the operator's own intention: its motion is planned, as the
       plan's), held inside the workspace (an axis at its stop stays there, at rest:
       :math:`\dot e = -\Delta u / \Delta t`);
    5. passivity observer: :math:`E_{j+1} = E_j - F_j \cdot (x_{j+1} - x_j)`, the work
       the hand did on the device (the running integral of the port's power
       :math:`-F \cdot v`, exact for a force held over the tick);
    6. the device sends :math:`x_{j+1}`; the simulation's target is the newest position
       received, mapped to the root frame: :math:`X_d = o + s R x_{up_{j+1}}`.
    """
    render(force_sim, st.reference, st.rotation, st.gain, st.limit, trace[j, _FS : _FS + 3])
    i = st.down[j]
    power = 0.0
    speed2 = 0.0
    for a in range(3):
        trace[j, _FH + a] = trace[i, _FS + a] if i >= 0 else 0.0
        power += trace[j, _FH + a] * trace[j, _V + a]
        speed2 += trace[j, _V + a] * trace[j, _V + a]
    alpha = 0.0
    if st.passivity:
        predicted = trace[j, _E] - power * st.dt
        if predicted < 0.0 and speed2 > st.min_speed2:
            alpha = min(-predicted / (st.dt * speed2), st.max_damping)
            norm2 = 0.0
            for a in range(3):
                trace[j, _FH + a] -= alpha * trace[j, _V + a]
                norm2 += trace[j, _FH + a] * trace[j, _FH + a]
            if norm2 > st.limit * st.limit:  # the device renders no more than its limit
                for a in range(3):
                    trace[j, _FH + a] *= st.limit / math.sqrt(norm2)
    trace[j, _ALPHA] = alpha
    for a in range(3):  # what the operator sees: the plan against the leader's hand
        y = 0.0
        for r in range(3):
            y += st.rotation[r, a] * (seen[r] - st.origin[r])
        trace[j, _SEEN + a] = trace[j, _PLAN + a] - y / st.scale
    late = j - st.seen_ticks
    work = 0.0
    for a in range(3):
        c1 = trace[j, _C + a]
        if st.correction and late >= 0:
            c1 += st.correction_gain * st.dt * trace[late, _SEEN + a]
        f = trace[j, _FH + a]
        e, de = trace[j, _E3 + a] - trace[j, _C + a], trace[j, _DE + a]
        e1 = st.phi[0, 0] * e + st.phi[0, 1] * de + st.gamma[0] * f
        de1 = st.phi[1, 0] * e + st.phi[1, 1] * de + st.gamma[1] * f
        u0 = trace[j, _PLAN + a] + trace[j, _C + a]
        u1 = trace[j + 1, _PLAN + a] + c1
        x1 = u1 + e1
        if x1 > st.half[a] or x1 < -st.half[a]:
            x1 = min(max(x1, -st.half[a]), st.half[a])
            e1 = x1 - u1
            de1 = -(u1 - u0) / st.dt
        trace[j + 1, _C + a] = c1
        trace[j + 1, _E3 + a] = e1 + c1
        trace[j + 1, _DE + a] = de1
        trace[j + 1, _X + a] = x1
        trace[j + 1, _V + a] = (x1 - trace[j, _X + a]) / st.dt
        work += f * (x1 - trace[j, _X + a])
    trace[j + 1, _E] = trace[j, _E] - work
    k = st.up[j + 1]
    k = k if k >= 0 else 0
    for r in range(3):
        v = st.origin[r]
        for a in range(3):
            v += st.scale * st.rotation[r, a] * trace[k, _X + a]
        target[r] = v
