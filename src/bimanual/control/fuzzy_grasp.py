r"""``fuzzy-grasp``: the paper's fuzzy gain scheduling lifted to ``grasp-impedance``'s task space.

The law is :mod:`bimanual.control.grasp`'s 6-D impedance with its stiffness and damping
scaled online by the Mamdani scheduler of ``fuzzy-pd-ff`` (:mod:`bimanual.fuzzy.scheduler`,
the same rule bases, Tables III and IV). The scheduler's "joints" are the task's two blocks,
:math:`c \in \{v, \omega\}`, each judged by the size of its error and of its rate:

.. math:: \epsilon_v = \lVert x_d - x \rVert, \quad
          \dot\epsilon_v = \lVert \dot x_d - J_v \hat{\dot q} \rVert, \qquad
          \epsilon_\omega = \lVert e_o \rVert, \quad
          \dot\epsilon_\omega = \lVert J_\omega \hat{\dot q} \rVert

mapped onto the rule bases' universes as the joint errors are,
:math:`x = \min(\epsilon_c / s_c, 1)` (:math:`s_c` the input scales, calibrated on training
operators, ``docs/controllers.md``). With :math:`y_p, y_d \in [0, 1]` the two rule bases'
outputs (their output universe), the block's stiffness and damping are grasp-impedance's
scaled by

.. math:: \kappa_c = \kappa_{min} + (\kappa_{max} - \kappa_{min})\, y_p(\epsilon_c,
          \dot\epsilon_c), \qquad
          \delta_c = \delta_{min} + (\delta_{max} - \delta_{min})\, y_d(\epsilon_c,
          \dot\epsilon_c)

.. math:: K_v \to \kappa_v K_v, \quad D_v \to \delta_v D_v, \quad
          K_\omega \to \kappa_\omega K_\omega, \quad D_\omega \to \delta_\omega D_\omega

(Eq. 23's :math:`K_{p0} + \Delta K^{max}_p y` with :math:`K_{p0} = \kappa_{min}`,
:math:`\Delta K^{max}_p = \kappa_{max} - \kappa_{min}`). At :math:`\kappa = \delta = 1` it is
``grasp-impedance`` exactly. A block's loop then has the bandwidth
:math:`\omega\sqrt\kappa` and the damping ratio :math:`\zeta\delta/\sqrt\kappa`.

**Stability under delay** (:func:`check_delay`): grasp-impedance's phase-margin rule at every
point of a 9 x 9 grid of the scale box :math:`[\kappa_{min}, \kappa_{max}] \times
[\delta_{min}, \delta_{max}]` (corners included), for each bandwidth of the block it scales:
the box holds every gain the scheduler can give (the crisp outputs lie in the output
universe, :func:`bimanual.fuzzy.output_range.output_range` finds their actual range).

``memory`` is grasp-impedance's, then the four inputs the law saw,
:math:`(\epsilon_v, \epsilon_\omega, \dot\epsilon_v, \dot\epsilon_\omega)`, recorded every
tick as the ``estimate`` signal (what the calibration reads).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from numba import njit
from pydantic import Field, field_validator, model_validator

from bimanual._jit import NO_NRT
from bimanual.control import grasp
from bimanual.control.fuzzy_pd_ff import scheduler_arrays, unpack_scheduler
from bimanual.control.registry import ControllerConfig, ControllerSpec, register
from bimanual.errors import InputError
from bimanual.fuzzy.scheduler import (
    Defuzz,
    RuleBase,
    SchedulerConfig,
    build_scheduler,
    fuzzy_gains,
    load_rule_base,
)
from bimanual.validation import KeyedError, Positive, StrictModel

_NG = grasp.N_PARAMS
#: The scheduled blocks: position (0) and orientation (1).
N_BLOCKS = 2
#: params: grasp-impedance's, kappa_min (2), delta_min (2), then the packed scheduler.
_BASE = _NG + 2 * N_BLOCKS
#: memory: grasp-impedance's, then the scheduler's inputs (recorded), then its outputs.
_IN = grasp.CONTROLLER.memory_size
_OUT = _IN + 2 * N_BLOCKS
_MEMORY = _OUT + 2 * N_BLOCKS
#: Points per scale of the stability rule's grid over the scale box.
RULE_GRID = 9


@njit(**NO_NRT)
def _norm3(memory, at):
    return np.sqrt(memory[at] ** 2 + memory[at + 1] ** 2 + memory[at + 2] ** 2)


@njit(**NO_NRT)  # compiled for LAW_SIGNATURE on first use (ControllerSpec.compiled_law)
def fuzzy_grasp_law(params, memory, e, de, view, dt, kp_out, kd_out, tau_out):
    """Law: grasp-impedance's torque with the blocks' stiffness and damping scaled by the
    fuzzy scheduler (module docstring); no joint PD."""
    for j in range(kp_out.shape[0]):
        kp_out[j] = 0.0
        kd_out[j] = 0.0
        tau_out[j] = 0.0
    if not grasp.task_errors(view, memory):
        return
    scheduler = unpack_scheduler(params, _BASE)
    x = memory[_IN : _IN + 2 * N_BLOCKS]
    x[0] = _norm3(memory, grasp.EX)
    x[1] = _norm3(memory, grasp.EO)
    x[2] = _norm3(memory, grasp.EV)
    x[3] = _norm3(memory, grasp.EW)
    kappa = memory[_OUT : _OUT + N_BLOCKS]
    delta = memory[_OUT + N_BLOCKS : _OUT + 2 * N_BLOCKS]
    k0, d0 = params[_NG : _NG + N_BLOCKS], params[_NG + N_BLOCKS : _BASE]
    fuzzy_gains(scheduler, x[:N_BLOCKS], x[N_BLOCKS:], k0, d0, kappa, delta)
    grasp.task_torque(
        params[:_NG], memory, e, de, view, dt, kappa[0], delta[0], kappa[1], delta[1], tau_out
    )


class FuzzyGraspTable(StrictModel):
    """The scenario's ``[controller.fuzzy_grasp]`` table (the impedance: ``[controller.grasp]``)."""

    owner: ClassVar[str | None] = "fuzzy-grasp controller"

    dkp_fis: RuleBase = Field(description="stiffness rule base: a shipped name or a .fis path")
    dkd_fis: RuleBase = Field(description="damping rule base: a shipped name or a .fis path")
    defuzz: Defuzz = Field(description="defuzzification of both rule bases")
    position_e_scale_m: Positive = Field(
        description="[m] the position error |x_d - x| that maps to the top of the universe"
    )
    position_de_scale_m_per_s: Positive = Field(
        description="[m/s] the same for the hand's velocity error"
    )
    orientation_e_scale_rad: Positive = Field(
        description="[rad] the same for the palm's orientation error |e_o|"
    )
    orientation_de_scale_rad_per_s: Positive = Field(
        description="[rad/s] the same for the palm's angular velocity"
    )
    stiffness_scale_min: Positive = Field(description="[-] kappa_min, the stiffness at y_p = 0")
    stiffness_scale_max: Positive = Field(description="[-] kappa_max, the stiffness at y_p = 1")
    damping_scale_min: Positive = Field(description="[-] delta_min, the damping at y_d = 0")
    damping_scale_max: Positive = Field(description="[-] delta_max, the damping at y_d = 1")

    @field_validator("dkp_fis", "dkd_fis")
    @classmethod
    def _rule_base_fits(cls, value: str) -> str:
        try:
            system = load_rule_base(value, "centroid")
        except InputError as exc:
            raise ValueError(str(exc)) from None
        if tuple(system.outputs[0].range) != (0.0, 1.0):
            raise ValueError(f"{value}: the output universe must be [0, 1] (a scale's y)")
        return value

    @model_validator(mode="after")
    def _ordered(self) -> FuzzyGraspTable:
        for low, high in (("stiffness", "stiffness"), ("damping", "damping")):
            lo, hi = getattr(self, f"{low}_scale_min"), getattr(self, f"{high}_scale_max")
            if lo > hi:
                raise KeyedError(f"{high}_scale_max", f"{hi:g} is below {low}_scale_min {lo:g}")
        return self

    def scheduler_config(self) -> SchedulerConfig:
        """The scheduler's configuration: the blocks as its two "joints"."""
        scales = (self.stiffness_scale_max - self.stiffness_scale_min,)
        damps = (self.damping_scale_max - self.damping_scale_min,)
        return SchedulerConfig.model_construct(
            dkp_fis=self.dkp_fis,
            dkd_fis=self.dkd_fis,
            defuzz=self.defuzz,
            e_scale_rad=(self.position_e_scale_m, self.orientation_e_scale_rad),
            de_scale_rad_per_s=(
                self.position_de_scale_m_per_s,
                self.orientation_de_scale_rad_per_s,
            ),
            dkp_max_nm_per_rad=scales * N_BLOCKS,
            dkd_max_nm_s_per_rad=damps * N_BLOCKS,
        )


def build_params(config: ControllerConfig) -> np.ndarray:
    """Pack grasp-impedance's parameters, ``kappa_min``, ``delta_min`` per block and the
    compiled scheduler."""
    t: FuzzyGraspTable = config.table("fuzzy_grasp")
    s = build_scheduler(t.scheduler_config())
    floors = [t.stiffness_scale_min] * N_BLOCKS + [t.damping_scale_min] * N_BLOCKS
    parts = [grasp.build_params(config), np.array(floors), scheduler_arrays(s)]
    return np.ascontiguousarray(np.concatenate(parts))


#: The bandwidths each block's scales multiply (grasp-impedance's keys).
_BLOCK_BANDWIDTHS = (grasp.BANDWIDTHS[:2], grasp.BANDWIDTHS[2:])


def check_delay(config: ControllerConfig, delay: float) -> None:
    """grasp-impedance's stability rule (:func:`bimanual.control.grasp.check_delay`) on the
    unscaled loops, then at every point of the scale box's grid: a loop of bandwidth
    :math:`\\omega\\sqrt\\kappa` and damping ratio :math:`\\zeta\\delta/\\sqrt\\kappa`.

    Raises :class:`~bimanual.validation.KeyedError` naming the box's side at fault
    (``controller.fuzzy_grasp.stiffness_scale_max``, ``damping_scale_min`` or
    ``damping_scale_max``, :func:`_at_fault`) when a scaled loop keeps less than
    ``min_phase_margin_deg`` under ``delay`` [s].
    """
    grasp.check_delay(config, delay)
    g: grasp.GraspTable = config.table("grasp")
    t: FuzzyGraspTable = config.table("fuzzy_grasp")
    need = math.radians(g.min_phase_margin_deg)
    kappas = np.linspace(t.stiffness_scale_min, t.stiffness_scale_max, RULE_GRID)
    deltas = np.linspace(t.damping_scale_min, t.damping_scale_max, RULE_GRID)
    for keys in _BLOCK_BANDWIDTHS:
        for key in keys:
            w = math.sqrt(2.0) * getattr(g, key)  # the blocks' coupling, as grasp's rule
            for kappa in kappas:
                for delta in deltas:
                    zeta = g.damping_ratio * delta / math.sqrt(kappa)
                    margin = grasp.phase_margin(w * math.sqrt(kappa), zeta, delay)
                    if margin < need:
                        at = _at_fault(g, w, delay, need, kappas[0], delta, delta == deltas[0])
                        raise KeyedError(
                            f"controller.fuzzy_grasp.{at}",
                            f"at stiffness x {kappa:.3g}, damping x {delta:.3g} the loop of "
                            f"{key} keeps {math.degrees(margin):.1f} deg of phase margin under "
                            f"the controller's {1e3 * delay:g} ms delay, below "
                            f"controller.grasp.min_phase_margin_deg = {g.min_phase_margin_deg:g}",
                        )


def _at_fault(
    g: grasp.GraspTable,
    w: float,
    delay: float,
    need: float,
    kappa_min: float,
    delta: float,
    lowest: bool,
) -> str:
    """The key of the box's side at fault for a failing point at damping scale ``delta``:
    the stiffness's top if the point's damping holds at the lowest stiffness, else the
    damping's bottom (``lowest``) or top."""
    zeta = g.damping_ratio * delta / math.sqrt(kappa_min)
    if grasp.phase_margin(w * math.sqrt(kappa_min), zeta, delay) >= need:
        return "stiffness_scale_max"
    return "damping_scale_min" if lowest else "damping_scale_max"


CONTROLLER = register(
    ControllerSpec(
        name="fuzzy-grasp",
        summary="grasp-impedance with its task-space stiffness and damping fuzzy-scheduled",
        law=fuzzy_grasp_law,
        build_params=build_params,
        memory_size=_MEMORY,
        structure="cartesian",
        estimate_slot=_IN,
        tables={"grasp": grasp.GraspTable, "fuzzy_grasp": FuzzyGraspTable},
        reads_gains=False,
        check_delay=check_delay,
    )
)
