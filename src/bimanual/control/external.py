r"""``external``: PD + feed-forward whose gains and extra torque an outside agent sets.

.. math:: K_p^{(i)} = K_{p0}^{(i)}\, e^{m_i}, \qquad K_d^{(i)} = K_{d0}^{(i)}\, e^{m_{7+i}},
          \qquad \tau_x^{(i)} = m_{14+i}

with :math:`m` the law's ``memory`` (21 values): the log gain multipliers of Kp and Kd
[-] and a residual torque [N m] added to the feed-forward of Eq. (15). The law only reads
its memory; whoever drives it (the Gymnasium environment of :mod:`bimanual.envs`) writes the
memory between calls of the compiled loop. A zero memory, the state every run starts in,
gives :math:`e^0 = 1` exactly and no extra torque: ``pd-ff``, bit for bit.
"""

from __future__ import annotations

import numpy as np

from bimanual._jit import kernel
from bimanual.control import pd_ff
from bimanual.control.registry import ControllerSpec, register

#: Layout of the law's memory: log Kp multipliers, log Kd multipliers, residual torque.
N_JOINTS = 7
LOG_KP = slice(0, N_JOINTS)
LOG_KD = slice(N_JOINTS, 2 * N_JOINTS)
RESIDUAL = slice(2 * N_JOINTS, 3 * N_JOINTS)
MEMORY_SIZE = 3 * N_JOINTS


@kernel  # compiled for LAW_SIGNATURE on first use (ControllerSpec.compiled_law)
def external_law(params, memory, e, de, view, dt, kp_out, kd_out, tau_out):
    """Law: gains ``K_0 exp(m)``, extra torque ``m_tau``, from ``memory``; params ``[kp0, kd0]``."""
    n = kp_out.shape[0]
    for i in range(n):
        kp_out[i] = params[i] * np.exp(memory[i])
        kd_out[i] = params[n + i] * np.exp(memory[n + i])
        tau_out[i] = memory[2 * n + i]


CONTROLLER = register(
    ControllerSpec(
        name="external",
        summary="PD + feed-forward, gain multipliers and residual torque set by an agent "
        "through the law's memory (zero memory: pd-ff)",
        law=external_law,
        build_params=pd_ff.build_params,
        memory_size=MEMORY_SIZE,
    )
)
