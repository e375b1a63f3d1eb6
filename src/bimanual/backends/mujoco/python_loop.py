r"""The closed loop in MuJoCo stepped in Python: the reference of the compiled loop.

:class:`PythonRun` is the loop that :func:`~bimanual.backends.mujoco.closed_loop.simulate_engine`
ran before the compiled one (:mod:`bimanual.backends.mujoco.compiled_loop`): the same steps
(the :mod:`~bimanual.backends.mujoco.closed_loop` docstring), each a Python call per tick
(numpy, the bindings' ``mj_step`` and ``mj_forward``, the controller's compiled step). It
stays as the reference that the compiled loop's traces are tested against
(``tests/mujoco/test_mujoco_compiled_loop.py``) and as the benchmark's old loop
(``benchmarks/mujoco_loop.py``); :func:`simulate_engine_python` runs it.

One addition to the loop as it was: a run ends ``diverged`` on MuJoCo's bad-state warnings
(:data:`~bimanual.backends.mujoco.native.BAD_STATE_WARNINGS`, on which MuJoCo resets its
data to the rest pose) as the compiled loop's does, at the tick it happens; before, the reset
state was read as the plant's (a NaN in the ball's velocity ended the run a tick later, on the
arms' speed, with the reset pose recorded).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from bimanual.backends.mujoco.closed_loop import run_engine
from bimanual.backends.mujoco.contact import palm_contacts
from bimanual.backends.mujoco.controllers import EngineController, LeaderServo
from bimanual.backends.mujoco.drives import FOLLOWER, apply_friction, plant_friction
from bimanual.backends.mujoco.native import BAD_STATE_WARNINGS
from bimanual.backends.mujoco.results import ENGINE_SIGNALS, EngineResults, engine_columns
from bimanual.backends.mujoco.settings import MujocoTable
from bimanual.backends.mujoco.world import World, build_world
from bimanual.ball import DAMAGED, DROPPED, HELD
from bimanual.operator import Source
from bimanual.scenario.loading import PALM_NORMAL_SIGN, Scenario
from bimanual.tick.step import (
    BALL_DAMAGED,
    BALL_DROPPED,
    DIVERGED,
    N_COLUMNS,
    RUNNING,
    signal_slices,
)

_COLS = signal_slices()
_EXTRA = engine_columns()


def _tilt(sign: float, rotation: np.ndarray, toward: np.ndarray) -> float:
    """Angle [rad] of the palm normal ``sign`` z off the unit vector ``toward``."""
    return float(np.arccos(np.clip(sign * rotation[:, 2] @ toward, -1.0, 1.0)))


class _Recorder:
    """Rows of the analytic columns and of the engine's own, written after each tick."""

    def __init__(self, n: int) -> None:
        self.rows = np.zeros((n + 1, N_COLUMNS))
        self.extra = np.zeros((n + 1, sum(w for _, w in ENGINE_SIGNALS)))

    def write(self, k: int, t: float, x_cmd: np.ndarray, state: dict[str, Any]) -> None:
        row, extra = self.rows[k], self.extra[k]
        row[_COLS["t"]] = t
        row[_COLS["x_cmd"]] = x_cmd
        for name, value in state.items():
            if name in _COLS:
                row[_COLS[name]] = value
            elif name in _EXTRA:
                extra[_EXTRA[name]] = value


def _measure(world: World, scenario: Scenario) -> dict[str, Any]:
    """Everything a tick reads: the palms' contacts of MuJoCo's last forward pass (the
    engine step's), then the position and velocity stages at the engine's current state
    (the compiled loop's ``_measure``)."""
    mj, model, data = world.mj, world.model, world.data
    leader, follower = palm_contacts(model, data, world.palm_geom, world.root_rotation.T)
    mj.mj_fwdPosition(model, data)
    mj.mj_fwdVelocity(model, data)
    hand_l, rot_l = world.hand("left")
    hand_f, rot_f = world.hand("right")
    between = hand_f - hand_l
    distance = float(np.linalg.norm(between))
    toward = between / distance if distance > 0.0 else np.zeros(3)
    radius = scenario.ball.radius
    squeeze = leader.penetration + follower.penetration
    touching = leader.count > 0 and follower.count > 0
    state = DAMAGED if squeeze > scenario.ball.damage_compression else HELD
    return {
        "q_l": data.qpos[world.qpos["left"]].copy(),
        "dq_l": data.qvel[world.dof["left"]].copy(),
        "q_f": data.qpos[world.qpos["right"]].copy(),
        "dq_f": data.qvel[world.dof["right"]].copy(),
        "hand_l": hand_l,
        "hand_f": hand_f,
        "compression": 2.0 * radius - distance,
        "contact_force": follower.normal,
        "force": follower.force,
        "force_l": leader.force,
        "distance_error": distance - scenario.distance0,
        "ball_state": state if touching else DROPPED,
        "palm_tilt_l": _tilt(PALM_NORMAL_SIGN["left"], rot_l, toward),
        "palm_tilt_f": _tilt(-PALM_NORMAL_SIGN["right"], rot_f, toward),
        "ball": world.ball_position(),
        "penetration_l": leader.penetration,
        "penetration_f": follower.penetration,
        "normal_force_l": leader.normal,
        "normal_force_f": follower.normal,
        "friction_force_l": leader.friction,
        "friction_force_f": follower.friction,
        "touching": touching,
        "squeeze": squeeze,
    }


def _status(scenario: Scenario, m: dict[str, Any], lost_s: float, limit_s: float) -> int:
    """The run's status after a tick (module docstring, step 5)."""
    speed = scenario.config.follower.max_joint_speed_rad_per_s
    finite = all(np.all(np.isfinite(m[k])) for k in ("q_l", "q_f", "dq_l", "dq_f", "ball"))
    if not finite or np.max(np.abs(m["dq_f"])) > speed or np.max(np.abs(m["dq_l"])) > speed:
        return DIVERGED
    if m["squeeze"] > scenario.ball.damage_compression:
        return BALL_DAMAGED
    if lost_s >= limit_s:
        return BALL_DROPPED
    return RUNNING


class PythonRun:
    """The engine's closed loop in Python, stepped tick range by tick range."""

    def __init__(self, scenario: Scenario, config: MujocoTable, targets: np.ndarray) -> None:
        self.scenario, self.config, self.targets = scenario, config, targets
        self.world = build_world(scenario, config)
        limits = np.asarray(scenario.config.follower.torque_limit_nm, dtype=np.float64)
        self.servo = LeaderServo(scenario, config.leader.servo_hz, limits)
        self.control = EngineController(scenario)
        self.rec = _Recorder(scenario.n_ticks)
        self.world.mj.mj_forward(self.world.model, self.world.data)  # no step has run yet
        self.m = _measure(self.world, scenario)
        st = self.control.state
        self.rec.write(0, 0.0, targets[0], {**self.m, "q_d": st.q_d, "dq_d": st.dq_d})
        self.lost_s, self.status = 0.0, RUNNING
        self.bad = [int(getattr(self.world.mj.mjtWarning, w)) for w in BAD_STATE_WARNINGS]
        self.warnings0 = self.world.data.warning.number[self.bad].copy()
        self.friction = plant_friction(scenario)
        self.dof_f = self.world.dof[FOLLOWER].astype(np.int64)
        self.fric = (np.zeros(7), np.zeros(7))

    @property
    def rows(self) -> np.ndarray:
        """The recorded rows of the analytic columns."""
        return self.rec.rows

    @property
    def extra(self) -> np.ndarray:
        """The recorded rows of the engine's own columns."""
        return self.rec.extra

    def running(self) -> bool:
        """True while no terminal event ended the run."""
        return self.status == RUNNING

    def step(self, done: int, n: int) -> int:
        """Run ``n`` ticks from tick ``done`` (fewer if the run ends); return how many ran."""
        for j in range(done, done + n):
            self._tick(j)
            if self.status != RUNNING:
                return j + 1 - done
        return n

    def _tick(self, j: int) -> None:
        """Tick ``j``: the leader from ``targets[j]`` to ``targets[j + 1]``, then the plant."""
        world, m, control = self.world, self.m, self.control
        tau_f = control.torque(
            self.targets[j], self.targets[j + 1], m["q_f"], m["dq_f"], m["force"], m["hand_l"]
        )
        st, s = control.state, control.scratch
        sensed = self.rec.rows[j]  # what the sensors just read of row j's state
        sensed[_COLS["tau_est"]] = st.tau_est
        sensed[_COLS["q_meas"]] = st.q_meas
        sensed[_COLS["force_meas"]] = st.force_meas
        tau_l = self.servo.torque(st.q_l, s.dq_l, m["q_l"], m["dq_l"], m["force_l"])
        world.data.ctrl[world.actuator["left"]] = tau_l
        world.data.ctrl[world.actuator["right"]] = tau_f
        for _ in range(world.substeps):
            if self.friction.enabled:  # the motors' friction at this step's velocity
                data = world.data
                apply_friction(self.friction, data.qvel, self.dof_f, data.qfrc_applied, *self.fric)
            world.mj.mj_step(world.model, world.data)
        m = self.m = _measure(world, self.scenario)
        self.lost_s = 0.0 if m["touching"] else self.lost_s + self.scenario.dt
        row = {
            **m,
            "q_d": st.q_d,
            "dq_d": st.dq_d,
            "e": st.q_d - m["q_f"],
            "de": st.dq_d - m["dq_f"],
            "kp": s.kp,
            "kd": s.kd,
            "tau": tau_f,
            "tau_cmd": st.tau_cmd,
            "tau_fb": st.tau_fb,
            "q_seen": s.view_q,
            "tau_l": tau_l,
            "q_c": st.q_l,
        }
        self.rec.write(j + 1, (j + 1) * self.scenario.dt, self.targets[j + 1], row)
        self.status = _status(self.scenario, m, self.lost_s, self.config.ball.contact_loss_s)
        if not np.array_equal(world.data.warning.number[self.bad], self.warnings0):
            self.status = DIVERGED


def simulate_engine_python(
    scenario: Scenario,
    config: MujocoTable,
    source: Source | None = None,
    stop: Callable[[], bool] | None = None,
) -> EngineResults:
    """:func:`~bimanual.backends.mujoco.closed_loop.simulate_engine` on :class:`PythonRun`."""
    return run_engine(scenario, config, PythonRun, source, stop)
