"""Follower controllers: the paper's PD + feed-forward (Eq. 15), its fuzzy-tuned form (Eqs. 18-23)
and the baselines a reviewer asks for (computed torque, impedance, Slotine-Li, sliding mode,
a plain gain schedule, a 6-D grasp impedance and its fuzzy-scheduled form).

A controller is one small module that registers a compiled *gain law* by name with
:func:`register`; the simulation tick calls the law through a first-class function pointer, so
a new controller needs no change to the tick. See :mod:`bimanual.control.registry`.
"""

from bimanual.control import (
    computed_torque,
    external,
    fuzzy_grasp,
    fuzzy_pd_ff,
    gain_schedule,
    grasp,
    impedance,
    pd_ff,
    sliding_mode,
    slotine_li,
)
from bimanual.control.registry import (
    LAW_SIGNATURE,
    ControllerConfig,
    ControllerSpec,
    controller_names,
    get_controller,
    register,
)

__all__ = [
    "LAW_SIGNATURE",
    "ControllerConfig",
    "ControllerSpec",
    "computed_torque",
    "controller_names",
    "external",
    "fuzzy_grasp",
    "fuzzy_pd_ff",
    "gain_schedule",
    "get_controller",
    "grasp",
    "impedance",
    "pd_ff",
    "register",
    "sliding_mode",
    "slotine_li",
]
