r"""The project's controllers on the engine's measured state: the analytic tick's own code.

The follower's reference and control law, and the leader's IK command, are not written
again here: :class:`EngineController` runs the analytic tick's compiled kernels on a
:class:`~bimanual.tick.step.TickState` (:func:`bimanual.tick.step.controller_step`), built
once by :func:`bimanual.sim.run.tick_inputs`, into which it writes what the engine measured
before each tick: the leader's IK (Eqs. 6-9, or CLIK) on the operator's target, the
follower's reference :math:`q_d` (Eqs. 16-17, in the scenario's ``follower.reference``
form, on the measured leader hand), the registered law with its torque structure (Eq. 15
for the paper's feed-forward) and the measured contact force, and the saturation. A change
to those equations is made once, and both backends run it.

What is the engine's own is :class:`LeaderServo`: the leader arm is a body of the engine,
which a joint servo drives to the IK's command (the analytic leader follows it exactly).
Its feedback (:func:`servo_feedback`) is one compiled kernel that both MuJoCo loops call.

Everything is in the iCub root frame and SI units.
"""

from __future__ import annotations

import numpy as np

from bimanual._jit import kernel
from bimanual.operator import lowpass_alpha
from bimanual.robot import Arm, arm_data
from bimanual.robot.dynamics import rnea
from bimanual.robot.kinematics import jacobian, link_trig
from bimanual.scenario.loading import Scenario
from bimanual.sim.run import tick_inputs
from bimanual.tick.loop import make_loop
from bimanual.tick.step import TickState, controller_step


class ArmTerms:
    """The arm model's torques the leader's servo needs, on preallocated scratch.

    The kernels are called directly (not through :class:`~bimanual.robot.Arm`'s checked,
    allocating forms): the leader's servo calls them every tick.
    """

    def __init__(self, arm: Arm) -> None:
        self.model = arm.model
        self.data = arm_data()
        self.zero3 = np.zeros(3)
        self.T = np.empty((3, 4))
        self.J = np.empty((6, 7))

    def inverse_dynamics(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        r""":math:`M(q)\ddot q + C(q, \dot q)\dot q + G(q)` [N m]."""
        out = np.empty(7)
        link_trig(self.model, self.data, q)
        rnea(self.model, self.data, dq, ddq, self.zero3, out)
        return out

    def force_torque(self, q: np.ndarray, force: np.ndarray) -> np.ndarray:
        """:math:`J_v(q)^T f` [N m] of a force ``force`` [N] at the hand."""
        jacobian(self.model, q, self.T, self.J)
        return self.J[:3].T @ force


class LeaderServo:
    r"""The leader's joint servo: PD + feed-forward of the leader's model on its command.

    .. math:: \tau^l = M(q_c)\ddot q_c + C(q_c, \dot q_c)\dot q_c + G(q_c) - J^T f^l
              + K_p (q_c - q^l) + K_d (\dot q_c - \dot q^l)

    with :math:`q_c` the IK's command, :math:`\dot q_c` its rate over the tick,
    :math:`\ddot q_c` that rate's low-passed difference (``follower.accel_filter_hz``, the
    reference's filter), :math:`f^l` the measured force of the ball on the leader's hand,
    and the gain matrices of a critically damped servo of ``servo_hz`` on the arm's whole
    inertia matrix at the initial pose,

    .. math:: K_p = \omega^2 M(q_0), \qquad K_d = 2\omega\,M(q_0),

    so that the error obeys :math:`\ddot e + 2\omega\,\dot e + \omega^2 e \approx 0` in
    every joint mode near :math:`q_0`. Held over a control tick :math:`h`, the velocity
    feedback is stable while :math:`h\,\lambda_{max}(M(q)^{-1} K_d) < 2`: here
    :math:`2\omega h\,\lambda_{max}(M(q)^{-1} M(q_0))`, 0.13 at 10 Hz and 1 kHz near
    :math:`q_0`, 0.36 at most over a human operator's 3 s run (human-1). Gains on the
    diagonal :math:`M_{ii}(q_0)` alone, as before, ignore the coupling of the joints: with
    them :math:`h\,\lambda_{max}` was 1.86 at :math:`q_0` (15x the one-joint
    :math:`2\omega h`) and passed 2 as human-1's reach bent the elbow (at ~1 s); the leader
    then rang at half the tick rate until a joint passed the speed limit (``diverged``).
    In the analytic model the leader follows its IK exactly; this servo is what makes that
    nearly true of a body in the engine.
    """

    def __init__(self, scenario: Scenario, servo_hz: float, torque_limit: np.ndarray):
        arm = scenario.leader
        w = 2.0 * np.pi * servo_hz
        inertia = np.ascontiguousarray(arm.mass_matrix(scenario.q0_leader), dtype=np.float64)
        self.terms = ArmTerms(arm)
        self.kp = inertia * (w * w)
        self.kd = inertia * (2.0 * w)
        self.limit = torque_limit
        self.dt = scenario.dt
        self.alpha = lowpass_alpha(scenario.config.follower.accel_filter_hz, scenario.dt)
        self.dq_c = np.zeros(7)
        self.ddq_c = np.zeros(7)
        self.feedback = np.zeros(7)

    def torque(
        self, q_c: np.ndarray, dq_c: np.ndarray, q: np.ndarray, dq: np.ndarray, force: np.ndarray
    ) -> np.ndarray:
        """The servo's torque [N m] toward the command ``q_c``, ``dq_c`` (this tick's) at
        measured ``q``, ``dq`` and hand force ``force`` [N]."""
        self.ddq_c += self.alpha * ((dq_c - self.dq_c) / self.dt - self.ddq_c)
        self.dq_c = dq_c.copy()
        tau = self.terms.inverse_dynamics(q_c, self.dq_c, self.ddq_c)
        tau -= self.terms.force_torque(q, force)
        servo_feedback(self.kp, self.kd, q_c, q, self.dq_c, dq, self.feedback)
        tau += self.feedback
        return np.clip(tau, -self.limit, self.limit)


@kernel
def servo_feedback(
    kp: np.ndarray,
    kd: np.ndarray,
    q_c: np.ndarray,
    q: np.ndarray,
    dq_c: np.ndarray,
    dq: np.ndarray,
    out: np.ndarray,
) -> None:
    r""":math:`K_p (q_c - q) + K_d (\dot q_c - \dot q)` [N m] into ``out`` (7,).

    ``kp``, ``kd``: (7, 7) gain matrices [N m/rad], [N m s/rad]; each row is summed over the
    joints in order, so that the Python and the compiled loop get the same bits.
    """
    for i in range(7):
        acc = 0.0
        for j in range(7):
            acc += kp[i, j] * (q_c[j] - q[j]) + kd[i, j] * (dq_c[j] - dq[j])
        out[i] = acc


class EngineController:
    """The analytic tick's leader IK, follower reference and control law on measured states.

    One :class:`~bimanual.tick.loop.Loop` of the scenario's parameters (``view_exact``
    false: the controller reads the rings the tick's sensors fill) and of ``state``
    (default: the run's initial state, :func:`bimanual.sim.run.tick_inputs`), stepped once a
    tick by :meth:`torque`. After a tick, :attr:`state` and :attr:`scratch` hold what the
    analytic tick would: ``state.q_l`` the leader's command, ``scratch.dq_l`` its rate,
    ``state.q_d``, ``state.dq_d`` the reference, ``scratch.kp``, ``scratch.kd`` the law's gains,
    ``state.tau_cmd`` and ``state.tau_fb`` the torque reference and its feedback part.
    """

    def __init__(self, scenario: Scenario, state: TickState | None = None) -> None:
        inputs = tick_inputs(scenario)
        params = inputs.params._replace(view_exact=False)
        self.loop = make_loop(params, inputs.law, inputs.state if state is None else state)
        self.state: TickState = self.loop.held.state
        self.scratch = self.loop.held.scratch
        self._force = self.loop.held.buffers.force

    def torque(
        self,
        x_prev: np.ndarray,
        x_next: np.ndarray,
        q_f: np.ndarray,
        dq_f: np.ndarray,
        force: np.ndarray,
        hand_l: np.ndarray,
    ) -> np.ndarray:
        """The follower's torque [N m] over the tick, the leader commanded from ``x_prev`` to
        ``x_next`` [m].

        ``q_f``, ``dq_f``: the follower's measured joints [rad] and rates [rad/s]; ``force``:
        the ball's measured force on the follower's hand [N]; ``hand_l``: the leader's
        measured hand [m], all at the tick's start.
        """
        self.state.q_f[:] = q_f
        self.state.dq_f[:] = dq_f
        self._force[:] = force
        controller_step(self.loop, _row(x_prev), _row(x_next), _row(hand_l))
        return self.scratch.tau.copy()


def _row(x: np.ndarray) -> np.ndarray:
    """``x`` as the compiled step takes a vector: C-contiguous float64 (one compiled type)."""
    return np.ascontiguousarray(x, dtype=np.float64)
