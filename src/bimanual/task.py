"""The task: a compliant ball held between the two hands (paper Eqs. 10-12).

The ball is a massless spring-damper along the line that joins the hands. While compressed it
pushes the hands apart; when the hands separate by more than its diameter it falls, and when
they squeeze it past a damage threshold it breaks.

References
----------
The paper, Sec. II-C; erratum of Eq. (12) in SPEC section 4 (the damper acts on the rate of
compression, not on the compression).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bimanual._jit import compiled

#: Ball states, as stored in the recorder and the summary.
HELD, DROPPED, DAMAGED = 0, 1, 2
BALL_STATES = ("held", "dropped", "damaged")


class Ball(NamedTuple):
    """Ball parameters, all SI: radius [m], stiffness [N/m], damping [N s/m], damage [m]."""

    radius: float
    stiffness: float
    damping: float
    damage_compression: float


@compiled
def compression(ball: Ball, hand_leader: np.ndarray, hand_follower: np.ndarray) -> float:
    r"""Compression of the ball between the hands, Eq. (10).

    .. math:: \Delta = 2 r - \lVert X^f - X^l \rVert

    The paper's 1-D form uses the Y coordinates; the distance along the line joining the hands
    is the same quantity in 3-D.
    """
    dx = hand_follower[0] - hand_leader[0]
    dy = hand_follower[1] - hand_leader[1]
    dz = hand_follower[2] - hand_leader[2]
    return 2.0 * ball.radius - np.sqrt(dx * dx + dy * dy + dz * dz)


@compiled
def contact_force(
    ball: Ball,
    hand_leader: np.ndarray,
    hand_follower: np.ndarray,
    compression_rate: float,
    out: np.ndarray,
) -> float:
    r"""Force that the ball applies to the follower's hand, Eqs. (10)-(12), corrected.

    .. math:: F = \max(0,\; k \Delta + d \dot\Delta)\, n, \qquad
              n = \frac{X^f - X^l}{\lVert X^f - X^l \rVert}

    The force pushes the follower's hand away from the leader's and acts only while the ball is
    compressed (:math:`\Delta > 0`). A ball cannot pull, so a fast release that would make the
    damper term negative gives zero force rather than adhesion.

    Parameters
    ----------
    ball : Ball
    hand_leader, hand_follower : ndarray, shape (3,)
        Hand positions in the root frame [m].
    compression_rate : float
        :math:`\dot\Delta` [m/s].
    out : ndarray, shape (3,)
        Filled with the force on the follower's hand, root frame [N].

    Returns
    -------
    float
        The force's magnitude [N].
    """
    delta = compression(ball, hand_leader, hand_follower)
    out[:] = 0.0
    if delta <= 0.0:
        return 0.0
    magnitude = ball.stiffness * delta + ball.damping * compression_rate
    if magnitude <= 0.0:
        return 0.0
    dist = 2.0 * ball.radius - delta
    for i in range(3):
        out[i] = magnitude * (hand_follower[i] - hand_leader[i]) / dist
    return magnitude


@compiled
def ball_state(ball: Ball, delta: float) -> int:
    """Ball state at compression ``delta``: ``DROPPED`` if <= 0, ``DAMAGED`` past the threshold."""
    if delta <= 0.0:
        return DROPPED
    if delta > ball.damage_compression:
        return DAMAGED
    return HELD
