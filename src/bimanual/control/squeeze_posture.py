r"""The table the hand-space laws share: the squeeze's force loop and the null-space posture servo.

``impedance`` (:mod:`bimanual.control.impedance`) and ``grasp-impedance``
(:mod:`bimanual.control.grasp`) regulate the ball's squeeze :math:`f_n` to a set point
:math:`F_s` along the hands' line, :math:`k_f (F_s - f_n) + k_i \int (F_s - f_n)\,dt`, and servo
the joints towards :math:`q_d` in the task's null space, :math:`\tau_0 = K_n e + D_n \dot e`.
"""

from __future__ import annotations

from pydantic import Field

from bimanual.validation import NonNegative, Positive, StrictModel, joints


class SqueezeAndPosture(StrictModel):
    """What the hand-space laws share: the squeeze's force loop and the null-space posture servo.

    The fields of ``[controller.impedance]`` and ``[controller.grasp]`` of those names.
    """

    squeeze_force_n: Positive = Field(description="[N] F_s, the squeeze force's set point")
    force_gain: NonNegative = Field(description="[-] k_f, proportional gain of the force loop")
    force_integral_gain_per_s: NonNegative = Field(
        description="[1/s] k_i, integral gain of the force loop"
    )
    nullspace_stiffness_nm_per_rad: joints(NonNegative) = Field(  # type: ignore[valid-type]
        description="[N m/rad] per joint, K_n: the null-space servo towards q_d"
    )
    nullspace_damping_nm_s_per_rad: joints(NonNegative) = Field(  # type: ignore[valid-type]
        description="[N m s/rad] per joint, D_n"
    )
