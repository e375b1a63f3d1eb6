"""Velocity-Jacobian inverse kinematics: the paper's open-loop form and a closed-loop form.

- :func:`pinv_step`: paper Eqs. (6) and (9), RK4 of :math:`\\dot q = J_v^+ \\dot X_d`.
- :func:`clik_step`: CLIK with damped least squares, null-space joint-limit avoidance and
  joint speed limits, parameters in :class:`ClikParams`.
- :func:`pinv_velocity`: the damped least-squares joint velocity for any 3x7 ``J_v``
  (also the follower reference, Eqs. 16-17).

All are ``numba.njit`` kernels taking an :class:`~bimanual.robot.model.ArmModel` first.
"""

from bimanual.ik.clik import CLIK_DEFAULTS, ClikConfig, ClikParams, clik_step
from bimanual.ik.dls import damping_sq, min_eig_sym3, pinv_velocity, pinv_velocity_into
from bimanual.ik.paper import pinv_step
from bimanual.ik.track import hand_positions, track_clik, track_paper

__all__ = [
    "CLIK_DEFAULTS",
    "ClikConfig",
    "ClikParams",
    "clik_step",
    "damping_sq",
    "hand_positions",
    "min_eig_sym3",
    "pinv_step",
    "pinv_velocity",
    "pinv_velocity_into",
    "track_clik",
    "track_paper",
]
