r"""``fuzzy-pd-ff``: PD + feed-forward with gains tuned online by fuzzy rules (Eqs. 15, 18-23).

.. math:: K_p = K_{p0} + \Delta K_p(|e|, |\dot e|), \qquad
          K_d = K_{d0} + \Delta K_d(|e|, |\dot e|)

per joint, :math:`\Delta K_p` from Table III and :math:`\Delta K_d` from Table IV through the
Mamdani scheduler of :mod:`bimanual.fuzzy.scheduler`. The scenario's ``[controller.fuzzy]``
table configures it (rule bases, defuzzification, input scales, output ranges).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numba import njit

from bimanual._jit import NO_NRT, ir_inline_kernel
from bimanual.control.packing import check_record, float1, pack_arrays, record_unpacker
from bimanual.control.registry import ControllerConfig, ControllerSpec, register
from bimanual.errors import InputError
from bimanual.fuzzy.inference import FIELD_KINDS, CompiledFIS
from bimanual.fuzzy.scheduler import Scheduler, SchedulerConfig, build_scheduler, fuzzy_gains

_N_FIS = len(CompiledFIS._fields)
_N = 7  # joints; the law's params start with kp0 (7) and kd0 (7)
_BASE = 2 * _N

#: The CompiledFIS packed as arrays ``k0 .. k0 + 22`` (views, no copy), generated from its
#: fields and :data:`~bimanual.fuzzy.inference.FIELD_KINDS`; inlined, never called.
_unpack_fis = record_unpacker(CompiledFIS, FIELD_KINDS, __name__)


@ir_inline_kernel
def unpack_scheduler(params, base):
    """The :class:`~bimanual.fuzzy.scheduler.Scheduler` packed at ``params[base:]`` by
    :func:`scheduler_arrays` (views, no copy); inlined at numba's IR level, never called."""
    n = 2 * _N_FIS
    return Scheduler(
        dkp=_unpack_fis(params, base, 0),
        dkd=_unpack_fis(params, base, _N_FIS),
        e_scale=float1(params, base, n),
        de_scale=float1(params, base, n + 1),
        dkp_max=float1(params, base, n + 2),
        dkd_max=float1(params, base, n + 3),
        shared_inputs=float1(params, base, n + 4)[0] != 0.0,
    )


@njit(**NO_NRT)  # compiled for LAW_SIGNATURE on first use (ControllerSpec.compiled_law)
def fuzzy_law(params, memory, e, de, view, dt, kp_out, kd_out, tau_out):
    """Law: ``K_p, K_d`` from the fuzzy scheduler (Eqs. 22-23); no extra torque."""
    scheduler = unpack_scheduler(params, _BASE)
    fuzzy_gains(scheduler, e, de, params[:_N], params[_N:_BASE], kp_out, kd_out)
    for i in range(tau_out.shape[0]):
        tau_out[i] = 0.0


class FuzzyTable(SchedulerConfig):
    """The scenario's ``[controller.fuzzy]`` table: the scheduler's configuration."""

    owner: ClassVar[str | None] = "fuzzy-pd-ff controller"


def scheduler_config(config: ControllerConfig) -> SchedulerConfig:
    """The validated ``[controller.fuzzy]`` table."""
    table = config.table("fuzzy")
    if table is None:
        raise InputError("fuzzy-pd-ff needs a [controller.fuzzy] table")
    fuzzy: SchedulerConfig = table
    return fuzzy


def scheduler_arrays(s: Scheduler) -> np.ndarray:
    """The scheduler ``s`` packed as :func:`unpack_scheduler` reads it back."""
    check_record(s.dkp, FIELD_KINDS)
    check_record(s.dkd, FIELD_KINDS)
    shared = np.array([1.0 if s.shared_inputs else 0.0])
    return pack_arrays([*s.dkp, *s.dkd, s.e_scale, s.de_scale, s.dkp_max, s.dkd_max, shared])


def build_params(config: ControllerConfig) -> np.ndarray:
    """Pack ``[kp0, kd0]`` and the compiled scheduler into the law's parameter array."""
    s = build_scheduler(scheduler_config(config))
    gains = np.concatenate([config.kp0_nm_per_rad, config.kd0_nm_s_per_rad])
    return np.ascontiguousarray(np.concatenate([gains, scheduler_arrays(s)]))


CONTROLLER = register(
    ControllerSpec(
        name="fuzzy-pd-ff",
        summary="PD + feed-forward with fuzzy-tuned gains Kp0 + dKp, Kd0 + dKd (Eqs. 15, 18-23)",
        law=fuzzy_law,
        build_params=build_params,
        tables={"fuzzy": FuzzyTable},
    )
)
