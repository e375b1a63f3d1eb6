r"""``slotine-li``: the Slotine-Li adaptive controller, the payload's mass as the unknown.

.. math:: \sigma = \dot e + \Lambda e, \qquad
          \tau = M(\hat q)\ddot q_r + C(\hat q, \hat{\dot q})\dot q_r + G(\hat q) + J^T F^f
          + Y \hat m + K_D \sigma, \qquad \dot{\hat m} = \gamma\, Y^T \sigma

with :math:`\dot q_r = \dot q_d + \Lambda e` (the registry's ``"passivity"`` structure: the
arm's own terms from its model, Christoffel-form :math:`C`) and
:math:`Y = J_v^T (J_v \ddot q_r + \dot J_v \dot q_r - g)` the regressor of a point mass held
at the hand (:func:`bimanual.control.model_terms.passivity_torque`): the dynamics are linear
in the payload's mass :math:`m`, which the plant adds there (``follower.plant.payload_kg``,
a point mass at the hand's origin, so its first moment about that origin is zero and the
mass is the one unknown). With :math:`\tilde m = \hat m - m`,

.. math:: V = \tfrac12 \sigma^T M \sigma + \tfrac{1}{2\gamma} \tilde m^2, \qquad
          \dot V = -\sigma^T K_D \sigma \le 0

(the skew symmetry of :math:`\dot M - 2C` cancels the rest), and a persistently exciting
motion drives :math:`\hat m \to m`. The recorded ``estimate`` is :math:`\hat m` [kg]; the
law integrates it by explicit Euler over the control period. ``K_p = K_D \Lambda``,
``K_d = K_D`` are the PD gains on :math:`e, \dot e` it reports.

References
----------
.. [1] J.-J. E. Slotine and W. Li, "On the adaptive control of robot manipulators",
   Int. J. Robotics Research 6(3), 1987.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from bimanual._jit import kernel
from bimanual.control import view as slots
from bimanual.control.registry import ControllerConfig, ControllerSpec, register
from bimanual.validation import Finite, NonNegative, Positive, StrictModel, joints


class SlotineLiTable(StrictModel):
    """The scenario's ``[controller.slotine_li]`` table."""

    owner: ClassVar[str | None] = "slotine-li controller"

    lambda_per_s: joints(Positive) = Field(  # type: ignore[valid-type]
        description="[1/s] per joint, Lambda: sigma = de + Lambda e"
    )
    kd_nm_s_per_rad: joints(Positive) = Field(  # type: ignore[valid-type]
        description="[N m s/rad] per joint, K_D: the damping on sigma"
    )
    adaptation_gain: NonNegative = Field(
        description="[kg^2/(N m)] gamma: the payload estimate's rate per unit Y^T sigma "
        "(0: no adaptation)"
    )
    payload_estimate0_kg: Finite = Field(description="[kg] the payload estimate at the start")


@kernel  # compiled for LAW_SIGNATURE on first use (ControllerSpec.compiled_law)
def adaptive_law(params, memory, e, de, view, dt, kp_out, kd_out, tau_out):
    """Law: ``tau_x = Y m^``, then ``m^ += dt gamma Y^T sigma``. ``params = [Lambda, K_D, gamma]``.

    ``memory[0]`` is the estimate :math:`\\hat m`; ``view[REGRESSOR]`` the regressor Y.
    """
    n = kp_out.shape[0]
    m_hat = memory[0]
    rate = 0.0
    for i in range(n):
        y = view[slots.REGRESSOR + i]
        sigma = de[i] + params[i] * e[i]
        kd_out[i] = params[n + i]
        kp_out[i] = params[n + i] * params[i]
        tau_out[i] = y * m_hat
        rate += y * sigma
    memory[0] = m_hat + dt * params[2 * n] * rate


def build_params(config: ControllerConfig) -> np.ndarray:
    """Pack ``[Lambda, K_D, gamma]`` (Lambda first: the passivity structure reads it there)."""
    t: SlotineLiTable = config.table("slotine_li")
    parts = [t.lambda_per_s, t.kd_nm_s_per_rad, [t.adaptation_gain]]
    return np.ascontiguousarray(np.concatenate(parts), dtype=np.float64)


def initial_memory(config: ControllerConfig) -> np.ndarray:
    """``[m^(0)]``: the configured starting estimate."""
    t: SlotineLiTable = config.table("slotine_li")
    return np.array([t.payload_estimate0_kg])


SPEC = register(
    ControllerSpec(
        name="slotine-li",
        summary="Slotine-Li adaptive: M qdd_r + C dq_r + G + Y m^ + K_D sigma, m^ adapted",
        law=adaptive_law,
        build_params=build_params,
        memory_size=1,
        structure="passivity",
        initial_memory=initial_memory,
        estimate_slot=0,
        estimate_label="payload estimate [kg]",
        tables={"slotine_li": SlotineLiTable},
        reads_gains=False,
    )
)
