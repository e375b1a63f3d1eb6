"""Whole trajectories through either IK form, compiled, for experiments and tests.

Sampled-data convention: sample ``k`` (time ``k dt``) is consumed by tick ``k``, which
advances the joints from ``q[k-1]`` to ``q[k]``; ``q[0] = q0`` is the start (paper Eq. 8).
The achieved hand position of tick ``k`` is ``fk(q[k])``, compared with the command ``x[k]``.
These are the IK's allocating, user-facing forms; each allocates its kernel's scratch once.
"""

from __future__ import annotations

import numpy as np

from bimanual._jit import compiled
from bimanual.ik.clik import ClikParams, clik_scratch, clik_step
from bimanual.ik.paper import pinv_scratch, pinv_start, pinv_step
from bimanual.robot.kinematics import fk
from bimanual.robot.model import ArmModel


@compiled
def track_paper(model: ArmModel, q0: np.ndarray, xdot: np.ndarray, dt: float) -> np.ndarray:
    """Joint path (n, 7) [rad] of paper Eq. (9) for velocities ``xdot`` (n, 3) [m/s]."""
    n = xdot.shape[0]
    q = np.empty((n, 7))
    q[0] = q0
    scr = pinv_scratch()
    for k in range(1, n):
        pinv_start(model, q[k - 1], scr)
        pinv_step(model, q[k - 1], xdot[k], dt, scr, q[k])
    return q


@compiled
def track_clik(
    model: ArmModel,
    q0: np.ndarray,
    x: np.ndarray,
    xdot: np.ndarray,
    dt: float,
    prm: ClikParams,
) -> np.ndarray:
    """Joint path (n, 7) [rad] of CLIK for positions ``x`` and velocities ``xdot`` (n, 3)."""
    n = x.shape[0]
    q = np.empty((n, 7))
    q[0] = q0
    scr = clik_scratch()
    for k in range(1, n):
        clik_step(model, q[k - 1], x[k], xdot[k], dt, prm, scr, q[k])
    return q


@compiled
def hand_positions(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """Hand positions (n, 3) [m], root frame, along a joint path ``q`` (n, 7) (paper Eq. 5)."""
    T = np.empty((4, 4))
    out = np.empty((q.shape[0], 3))
    for k in range(q.shape[0]):
        fk(model, q[k], T)
        out[k] = T[:3, 3]
    return out
