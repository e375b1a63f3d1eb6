r"""What a controller sees: the layout of the ``view`` array the tick hands every law.

A law is called once per control period with the joint errors :math:`e = q_d - \hat q`,
:math:`\dot e = \dot q_d - \hat{\dot q}` and this flat float64 array, which the tick fills
from what the controller sees (:func:`bimanual.tick.step._view`: the sensed, possibly
delayed state, or the exact one) and from its reference. Each slot below is the offset of
one quantity; matrices are row-major. SI units throughout.

The tick fills it at every update; the model slots only for the controllers whose torque
structure needs them
(:data:`bimanual.control.registry.STRUCTURES`): ``MASS``, ``ROT`` and ``JAC_W`` for
``"cartesian"``,
``REGRESSOR`` for ``"passivity"``; elsewhere they hold zeros.
"""

from __future__ import annotations

from bimanual._jit import kernel

_SLOTS = (
    ("Q", 7),  # [rad] the follower's joints as seen, q^
    ("DQ", 7),  # [rad/s] their rates as seen
    ("Q_D", 7),  # [rad] the reference q_d at the update's start
    ("DQ_D", 7),  # [rad/s] its rate
    ("DDQ_D", 7),  # [rad/s^2] its (low-passed) acceleration
    ("HAND", 3),  # [m] the follower's hand at q^, root frame
    ("JAC", 21),  # [m/rad] the hand's linear Jacobian J_v(q^), (3, 7) row-major
    ("FORCE", 3),  # [N] the ball's force on the follower's hand as sensed, f
    ("LEADER", 3),  # [m] the leader's hand X^l as seen
    ("TARGET", 3),  # [m] the follower hand's target X^l + p n
    ("TARGET_VEL", 3),  # [m/s] the target's velocity (the leader hand's)
    ("MASS", 49),  # [kg m^2] M(q^) of the controller's model, (7, 7) ("cartesian")
    # Y (7, 4), row-major by joint: the torque per unit of a payload's mass [N m/kg] and of
    # its first moment along the hand frame's x, y, z [N m/(kg m)] ("passivity")
    ("REGRESSOR", 28),
    ("ROT", 9),  # [-] the follower hand's rotation R(q^) in the root frame, row-major ("cartesian")
    # [1/1] the hand's angular Jacobian J_w(q^), (3, 7) row-major: column j the axis z_j of
    # joint j + 1 in the root frame ("cartesian")
    ("JAC_W", 21),
)


def _offsets() -> dict[str, int]:
    out, start = {}, 0
    for name, width in _SLOTS:
        out[name] = start
        start += width
    out["SIZE"] = start
    return out


_AT = _offsets()
# Module-level ints, which numba freezes into the laws that read them.
Q, DQ, Q_D, DQ_D, DDQ_D = _AT["Q"], _AT["DQ"], _AT["Q_D"], _AT["DQ_D"], _AT["DDQ_D"]
HAND, JAC, FORCE, LEADER = _AT["HAND"], _AT["JAC"], _AT["FORCE"], _AT["LEADER"]
TARGET, TARGET_VEL, MASS, REGRESSOR = (
    _AT["TARGET"],
    _AT["TARGET_VEL"],
    _AT["MASS"],
    _AT["REGRESSOR"],
)
ROT, JAC_W = _AT["ROT"], _AT["JAC_W"]
#: Length of the view array.
SIZE = _AT["SIZE"]

#: (name, width) of every slot, in order.
SLOTS = _SLOTS


@kernel
def fill_view(view, q, dq, q_d, dq_d, ddq_d, hand, J, force, leader, offset, target_vel):
    """Write the seen state and the reference into ``view`` (the model slots are left alone).

    ``leader`` is the leader's hand :math:`X^l` the reference is at, ``offset`` :math:`p n`
    (so ``TARGET`` = :math:`X^l + p n`), ``target_vel`` its velocity.
    """
    for i in range(7):
        view[Q + i] = q[i]
        view[DQ + i] = dq[i]
        view[Q_D + i] = q_d[i]
        view[DQ_D + i] = dq_d[i]
        view[DDQ_D + i] = ddq_d[i]
    for r in range(3):
        view[HAND + r] = hand[r]
        view[FORCE + r] = force[r]
        view[LEADER + r] = leader[r]
        view[TARGET + r] = leader[r] + offset[r]
        view[TARGET_VEL + r] = target_vel[r]
        for j in range(7):
            view[JAC + 7 * r + j] = J[r, j]
