"""Velocity-Jacobian inverse kinematics: the paper's open-loop form and a closed-loop form.

- :func:`pinv_step`: paper Eqs. (6) and (9), RK4 of :math:`\\dot q = J_v^+ \\dot X_d`
  (after :func:`pinv_start`, which puts :math:`J_v(q)` in the scratch).
- :func:`clik_step`: CLIK with damped least squares, null-space joint-limit avoidance and
  joint speed limits, parameters in :class:`ClikParams`.
- :func:`pinv_velocity`: the damped least-squares joint velocity for any 3x7 ``J_v``
  (also the follower reference, Eqs. 16-17).

One name per algorithm: each is a ``numba.njit`` kernel that allocates nothing and takes its
caller's scratch record (:func:`pinv_scratch`, :func:`clik_scratch`, :func:`dls_scratch`,
allocated once). The allocating forms are the whole-trajectory functions of
:mod:`bimanual.ik.track` (``track_paper``, ``track_clik``, ``hand_positions``).
"""

from bimanual.ik.clik import (
    CLIK_DEFAULTS,
    ClikConfig,
    ClikParams,
    ClikScratch,
    clik_scratch,
    clik_step,
)
from bimanual.ik.dls import DlsScratch, damping_sq, dls_scratch, min_eig_sym3, pinv_velocity
from bimanual.ik.paper import PinvScratch, pinv_scratch, pinv_start, pinv_step
from bimanual.ik.track import hand_positions, track_clik, track_paper

__all__ = [
    "CLIK_DEFAULTS",
    "ClikConfig",
    "ClikParams",
    "ClikScratch",
    "DlsScratch",
    "PinvScratch",
    "clik_scratch",
    "clik_step",
    "damping_sq",
    "dls_scratch",
    "hand_positions",
    "min_eig_sym3",
    "pinv_scratch",
    "pinv_start",
    "pinv_step",
    "pinv_velocity",
    "track_clik",
    "track_paper",
]
