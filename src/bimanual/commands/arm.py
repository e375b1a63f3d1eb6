"""``bimanual arm``: both iCub arms at a named pose: hand pose and dynamics terms."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

import numpy as np

from bimanual.errors import InputError
from bimanual.robot import NAMED_POSES, VERSIONS

if TYPE_CHECKING:
    from bimanual.robot import Arm


def register(subparsers: Any) -> None:
    """Add the ``arm`` subcommand."""
    parser = subparsers.add_parser(
        "arm",
        help="print both arms' hand pose and dynamics terms at a named pose",
        description=(
            "For the left and right iCub arm (torso blocked at zero, root frame: x backward, "
            "y right, z up), print the hand pose at a named pose and, per joint, the "
            "mass-matrix diagonal M_ii, the gravity torque G_i and the inverse-dynamics "
            "torque at the state (q = pose, every dq_i = --dq, every ddq_i = --ddq, no hand "
            "force), next to the joint torque limit."
        ),
    )
    parser.add_argument("--version", default="1", choices=VERSIONS, help="iCub hardware version")
    parser.add_argument(
        "--pose", default="facing", help=f"named pose, one of {sorted(NAMED_POSES)}"
    )
    parser.add_argument(
        "--dq", type=float, default=0.5, help="joint rate of the state, every joint [rad/s]"
    )
    parser.add_argument(
        "--ddq",
        type=float,
        default=1.0,
        help="joint acceleration of the state, every joint [rad/s^2]",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report for both arms; exit status 0."""
    from bimanual.robot import icub_arm

    if args.pose not in NAMED_POSES:
        raise InputError(f"unknown pose {args.pose!r}; expected one of {sorted(NAMED_POSES)}")
    if not (np.isfinite(args.dq) and np.isfinite(args.ddq)):
        raise InputError(f"--dq and --ddq must be finite, got {args.dq} and {args.ddq}")
    q = NAMED_POSES[args.pose]
    print(
        f"iCub arms, hardware v{args.version}, pose {args.pose!r}; state: dq_i = {args.dq} "
        f"rad/s, ddq_i = {args.ddq} rad/s^2, no hand force; root frame (x back, y right, z up)"
    )
    for side in ("left", "right"):
        print()
        print(_report(icub_arm(side, args.version), q, args.dq, args.ddq))
    return 0


def _report(arm: Arm, q: np.ndarray, dq: float, ddq: float) -> str:
    pose = arm.fk(q)
    M = arm.mass_matrix(q)
    G = arm.gravity(q)
    tau = arm.inverse_dynamics(q, np.full(7, dq), np.full(7, ddq))
    x, y, z = pose[:3, 3]
    lines = [
        f"{arm.side} arm: hand at ({x:+.4f}, {y:+.4f}, {z:+.4f}) m, orientation",
        *(f"    [{r[0]:+.4f} {r[1]:+.4f} {r[2]:+.4f}]" for r in pose[:3, :3]),
        f"  {'joint':<18}{'q [deg]':>9}{'M_ii [kg m2]':>14}{'G [N m]':>10}"
        f"{'tau_ID [N m]':>14}{'tau_max':>9}",
    ]
    for i, name in enumerate(arm.joint_names):
        lines.append(
            f"  {name:<18}{np.degrees(q[i]):>9.2f}{M[i, i]:>14.3e}{G[i]:>+10.4f}"
            f"{tau[i]:>+14.4f}{arm.tau_max[i]:>9.2f}"
        )
    return "\n".join(lines)
