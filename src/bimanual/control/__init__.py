"""Follower controllers: PD + feed-forward (paper Eq. 15) and its fuzzy-tuned form (Eqs. 18-23).

A controller is one small module that registers a compiled *gain law* by name with
:func:`register`; the simulation tick calls the law through a first-class function pointer, so
a new controller needs no change to the tick. See :mod:`bimanual.control.registry`.
"""

from bimanual.control import external, fuzzy_pd_ff, pd_ff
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
    "controller_names",
    "external",
    "fuzzy_pd_ff",
    "get_controller",
    "pd_ff",
    "register",
]
