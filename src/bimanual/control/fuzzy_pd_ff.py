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
from bimanual.control.packing import float1, float2, int1, int2, layout, pack_arrays
from bimanual.control.registry import ControllerConfig, ControllerSpec, register
from bimanual.errors import InputError
from bimanual.fuzzy.inference import CompiledFIS
from bimanual.fuzzy.scheduler import Scheduler, SchedulerConfig, build_scheduler, fuzzy_gains

#: How CompiledFIS's fields are stored, in order; checked against the real arrays when packing.
_FIS_LAYOUT = [
    ("int", 1), ("float", 2), ("int", 1), ("float", 2), ("int", 1), ("float", 2), ("int", 1),
    ("float", 2), ("float", 1), ("int", 2), ("int", 2), ("float", 1), ("int", 1), ("int", 1),
    ("float", 1), ("float", 1), ("float", 1), ("float", 1), ("int", 1), ("float", 1),
    ("int", 1), ("float", 2), ("float", 1),
]  # fmt: skip
_N_FIS = len(_FIS_LAYOUT)
_N = 7  # joints; the law's params start with kp0 (7) and kd0 (7)
_BASE = 2 * _N


@ir_inline_kernel  # returns views: inlined, never called (see bimanual._jit)
def _fis(p, k0):
    """The CompiledFIS packed as arrays ``k0 .. k0 + 22`` (views, no copy)."""
    b = _BASE
    return CompiledFIS(
        int1(p, b, k0), float2(p, b, k0 + 1), int1(p, b, k0 + 2), float2(p, b, k0 + 3),
        int1(p, b, k0 + 4), float2(p, b, k0 + 5), int1(p, b, k0 + 6), float2(p, b, k0 + 7),
        float1(p, b, k0 + 8), int2(p, b, k0 + 9), int2(p, b, k0 + 10), float1(p, b, k0 + 11),
        int1(p, b, k0 + 12), int1(p, b, k0 + 13), float1(p, b, k0 + 14),
        float1(p, b, k0 + 15), float1(p, b, k0 + 16), float1(p, b, k0 + 17),
        int1(p, b, k0 + 18), float1(p, b, k0 + 19), int1(p, b, k0 + 20),
        float2(p, b, k0 + 21), float1(p, b, k0 + 22),
    )  # fmt: skip


@njit(**NO_NRT)  # compiled for LAW_SIGNATURE on first use (ControllerSpec.compiled_law)
def fuzzy_law(params, memory, e, de, dt, kp_out, kd_out, tau_out):
    """Law: ``K_p, K_d`` from the fuzzy scheduler (Eqs. 22-23); no extra torque."""
    b, n = _BASE, 2 * _N_FIS
    scheduler = Scheduler(
        _fis(params, 0),
        _fis(params, _N_FIS),
        float1(params, b, n),
        float1(params, b, n + 1),
        float1(params, b, n + 2),
        float1(params, b, n + 3),
        float1(params, b, n + 4)[0] != 0.0,
    )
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


def build_params(config: ControllerConfig) -> np.ndarray:
    """Pack ``[kp0, kd0]`` and the compiled scheduler into the law's parameter array."""
    s = build_scheduler(scheduler_config(config))
    shared = np.array([1.0 if s.shared_inputs else 0.0])
    arrays = [*s.dkp, *s.dkd, s.e_scale, s.de_scale, s.dkp_max, s.dkd_max, shared]
    if layout(arrays[:_N_FIS]) != _FIS_LAYOUT or layout(arrays[_N_FIS : 2 * _N_FIS]) != _FIS_LAYOUT:
        raise TypeError("CompiledFIS changed: update _FIS_LAYOUT and _fis to match")
    gains = np.concatenate([config.kp0_nm_per_rad, config.kd0_nm_s_per_rad])
    return np.ascontiguousarray(np.concatenate([gains, pack_arrays(arrays)]))


SPEC = register(
    ControllerSpec(
        name="fuzzy-pd-ff",
        summary="PD + feed-forward with fuzzy-tuned gains Kp0 + dKp, Kd0 + dKd (Eqs. 15, 18-23)",
        law=fuzzy_law,
        build_params=build_params,
        tables={"fuzzy": FuzzyTable},
    )
)
