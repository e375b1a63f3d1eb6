r"""The environment's configuration: action mode, agent rate, reward, observation, randomisation.

Every value of :class:`EnvConfig` has its unit in its name (``_hz``, ``_m``, ``_n``, ``_s``,
``_rad_per_s``, ``_m_per_s``)
or is dimensionless; :meth:`EnvConfig.check` refuses a bad value with a ``ValueError`` that
starts with the argument's name (``agent_rate_hz: ...``). The scenario file supplies the
physics (the tick rate, the duration, the ball, the follower's gains); this record adds only
what the learning problem adds.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path

from bimanual.errors import InputError
from bimanual.scenario.loading import Scenario
from bimanual.scenario.overrides import PAPER_SCENARIO
from bimanual.validation import RenamedKeyError, refuse_renamed, renamed_message

#: The action modes: per-joint log gain multipliers of Kp and Kd, or a residual torque.
GAINS, RESIDUAL = "gains", "residual"
ACTION_MODES = (GAINS, RESIDUAL)

#: The plants an environment runs on: the analytic model (the default) or MuJoCo.
ANALYTIC, MUJOCO = "analytic", "mujoco"
BACKENDS = (ANALYTIC, MUJOCO)

#: Seeds of the operators an episode draws from by default. Disjoint from the seeds the
#: project evaluates and calibrates on (``human-1`` .. ``human-N`` of ``bimanual compare`` and
#: ``reproduce``, seeds 1 .. N; ``fuzzy calibrate``'s 1000 - 1009), so those stay held out.
TRAINING_SEEDS = range(100_000, 200_000)


@dataclass(frozen=True)
class Range:
    """A closed interval ``[low, high]`` an episode draws a value from uniformly."""

    low: float
    high: float


@dataclass(frozen=True)
class EnvConfig:
    r"""What ``bimanual/CarryBall-v0`` adds to a scenario.

    Attributes
    ----------
    scenario : Scenario or path
        The scenario (its controller is replaced by ``external``); the paper's by default.
    action_mode : str
        ``"gains"``: 14 actions :math:`a \in [-1, 1]`, the per-joint multipliers of Kp (7)
        and Kd (7), :math:`K = K_0\,g^{a}` with :math:`g` = ``gain_range`` (so :math:`a = 0`
        is the scenario's Kp0, Kd0, the ``pd-ff`` controller). ``"residual"``: 7 actions, a
        torque :math:`\tau_x = a\,\rho\,\tau_{max}` added to PD + feed-forward, with
        :math:`\rho` = ``residual_fraction`` and :math:`\tau_{max}` the follower's torque
        limits. Actions outside the box are clipped to it.
    agent_rate_hz : float
        How often the agent acts [Hz]; it must divide the tick rate
        (``time.control_rate_hz``): one step runs ``control_rate_hz / agent_rate_hz`` ticks
        with the action held.
    duration_s : float or None
        An episode's length [s] (truncation); the scenario's ``time.duration_s`` if None.
        A whole number of agent periods.
    gain_range : float
        :math:`g \ge 1` [-]: the gains span :math:`[K_0 / g, K_0\,g]`.
    residual_fraction : float
        :math:`\rho \ge 0` [-]: the residual torque's bound as a fraction of each joint's limit.
    distance_weight, force_weight, effort_weight : float
        :math:`w_d, w_f, w_e \ge 0` [-] of the reward (:mod:`bimanual.envs.reward`).
    distance_scale_m, force_scale_n : float
        :math:`d_s` [m] and :math:`\phi_s` [N]: the distance and squeeze-force errors are
        measured in these units in the reward and the observation. The defaults are about
        the RMS errors of ``pd-ff`` on the human-like operators of the paper's scenario
        (4e-5 m, 0.013 N), so that a step of ``pd-ff`` costs about 1.
    max_step_cost : float
        :math:`c_{max}` [-]: a step's cost is clipped to it, and losing the ball costs
        :math:`c_{max}` for every step left (so it never pays to lose it).
    joint_error_scale_rad, joint_rate_error_scale_rad_per_s, hand_speed_scale_m_per_s : float
        Observation units for the joint errors [rad], their rates [rad/s] and the leader
        hand's velocity [m/s] (:mod:`bimanual.envs.spaces`).
    operator_seeds : sequence of int
        The seeded human-like operators an episode draws from (:data:`TRAINING_SEEDS`);
        ``reset(options={"operator_seed": s})`` picks one.
    ball_radius_m, ball_stiffness_n_per_m, payload_kg : Range or None
        If set, each episode draws the ball's radius [m], its stiffness [N/m] and an
        unmodelled payload at the follower's hand [kg] uniformly in the range.
    backend : str
        The plant: ``"analytic"`` (the compiled tick, default) or ``"mujoco"`` (the
        compiled MuJoCo loop, :class:`~bimanual.backends.mujoco.session.EngineSession`,
        with the official iCub and a rigid ball; the ``[mujoco]`` extra). The spaces and
        the reward are the same on both.
    engine : path or None
        The MuJoCo engine file (``backend="mujoco"`` only); the shipped
        ``configs/engine/mujoco.toml`` if None.
    """

    scenario: Scenario | str | Path = PAPER_SCENARIO
    action_mode: str = GAINS
    agent_rate_hz: float = 100.0
    duration_s: float | None = None
    gain_range: float = 4.0
    residual_fraction: float = 0.02
    distance_weight: float = 1.0
    force_weight: float = 0.5
    effort_weight: float = 1.0
    distance_scale_m: float = 5e-5
    force_scale_n: float = 0.015
    max_step_cost: float = 100.0
    joint_error_scale_rad: float = 1e-4
    joint_rate_error_scale_rad_per_s: float = 1e-3
    hand_speed_scale_m_per_s: float = 0.05
    operator_seeds: Sequence[int] = field(default=TRAINING_SEEDS)
    ball_radius_m: Range | None = None
    ball_stiffness_n_per_m: Range | None = None
    payload_kg: Range | None = None
    backend: str = ANALYTIC
    engine: str | Path | None = None

    def check(self, tick_rate_hz: float, scenario_duration_s: float) -> None:
        """Raise ValueError, naming the argument, unless every value is valid."""
        if self.backend not in BACKENDS:
            known = ", ".join(BACKENDS)
            raise ValueError(f"backend: unknown backend {self.backend!r} (known: {known})")
        if self.engine is not None and self.backend != MUJOCO:
            raise ValueError(
                f"engine: the MuJoCo backend's setting (with backend={MUJOCO!r}), "
                f"not {self.backend!r}'s"
            )
        if self.action_mode not in ACTION_MODES:
            known = ", ".join(ACTION_MODES)
            raise ValueError(f"action_mode: unknown mode {self.action_mode!r} (known: {known})")
        rate = self.agent_rate_hz
        if not (_finite(rate) and rate > 0.0):
            raise ValueError(f"agent_rate_hz: must be a finite rate > 0 Hz, got {rate}")
        if not _whole(tick_rate_hz / rate):
            raise ValueError(
                f"agent_rate_hz: {rate} Hz does not divide the tick rate {tick_rate_hz} Hz "
                "(time.control_rate_hz): a step must be a whole number of ticks"
            )
        duration = scenario_duration_s if self.duration_s is None else self.duration_s
        if not (_finite(duration) and duration > 0.0 and _whole(duration * rate)):
            raise ValueError(
                f"duration_s: must be > 0 s and a whole number of agent periods "
                f"(1 / {rate} Hz), got {duration}"
            )
        if not (_finite(self.gain_range) and self.gain_range >= 1.0):
            raise ValueError(f"gain_range: must be a finite number >= 1, got {self.gain_range}")
        for name in _NON_NEGATIVE:
            if not (_finite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {getattr(self, name)}")
        for name in _POSITIVE:
            if not (_finite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"{name}: must be a finite number > 0, got {getattr(self, name)}")
        if len(self.operator_seeds) == 0:
            raise ValueError("operator_seeds: needs at least one seed")
        for name in _RANGES:
            r = getattr(self, name)
            if r is not None and not (_finite(r.low) and _finite(r.high) and r.low <= r.high):
                raise ValueError(f"{name}: need finite low <= high, got {r.low}, {r.high}")

    def ticks_per_step(self, tick_rate_hz: float) -> int:
        """Ticks of one agent step: ``tick_rate_hz / agent_rate_hz``."""
        return round(tick_rate_hz / self.agent_rate_hz)


def _finite(x: object) -> bool:
    """``x`` is a finite real number (not a bool, a string or None)."""
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)


def _whole(x: float) -> bool:
    """``x`` is a positive whole number, to a relative 1e-9 (rates are decimal fractions)."""
    return x >= 1.0 - 1e-9 and abs(x - round(x)) <= 1e-9 * x


_NON_NEGATIVE = ("residual_fraction", "distance_weight", "force_weight", "effort_weight")
_POSITIVE = (
    "distance_scale_m",
    "force_scale_n",
    "max_step_cost",
    "joint_error_scale_rad",
    "joint_rate_error_scale_rad_per_s",
    "hand_speed_scale_m_per_s",
)
_RANGES = ("ball_radius_m", "ball_stiffness_n_per_m", "payload_kg")
FIELD_NAMES = tuple(f.name for f in fields(EnvConfig))
#: The former names of :class:`EnvConfig`'s fields (the unit now in the name): a keyword
#: argument by a former name is refused, naming the new one (:func:`refuse_renamed_fields`).
RENAMED: dict[str, str] = {
    "joint_rate_error_scale_rad_s": "joint_rate_error_scale_rad_per_s",
    "hand_speed_scale_m_s": "hand_speed_scale_m_per_s",
}


def refuse_renamed_fields(names: Iterable[str]) -> None:
    """Refuse a former field name among ``names``: one-line InputError naming the new one."""
    try:
        refuse_renamed(RENAMED, names)
    except RenamedKeyError as exc:
        raise InputError(renamed_message("EnvConfig", (), exc.old, exc.new)) from None
