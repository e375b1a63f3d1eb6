"""``pd-ff``: PD + feed-forward with fixed gains, the paper's Eq. (15).

.. math:: \\tau = M(q_d)\\ddot q_d + C(q_d, \\dot q_d)\\dot q_d + G(q_d) + J^T F^f
          + K_{p0} e + K_{d0} \\dot e

The tick supplies the feed-forward terms; this law only sets the fixed diagonal gains.
"""

from __future__ import annotations

import numpy as np

from bimanual._jit import kernel
from bimanual.control.registry import ControllerConfig, ControllerSpec, register


@kernel  # compiled for LAW_SIGNATURE on first use (ControllerSpec.compiled_law)
def fixed_gains(params, memory, e, de, view, dt, kp_out, kd_out, tau_out):
    """Law: ``K_p = K_{p0}``, ``K_d = K_{d0}``, no extra torque. ``params = [kp0, kd0]``."""
    n = kp_out.shape[0]
    for i in range(n):
        kp_out[i] = params[i]
        kd_out[i] = params[n + i]
        tau_out[i] = 0.0


def build_params(config: ControllerConfig) -> np.ndarray:
    """Pack ``[kp0, kd0]`` into the law's parameter array."""
    gains = [config.kp0_nm_per_rad, config.kd0_nm_s_per_rad]
    return np.ascontiguousarray(np.concatenate(gains), dtype=np.float64)


CONTROLLER = register(
    ControllerSpec(
        name="pd-ff",
        summary="PD + feed-forward with fixed gains Kp0, Kd0 (paper Eq. 15)",
        law=fixed_gains,
        build_params=build_params,
    )
)
