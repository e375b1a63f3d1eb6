"""The controller registry and the gain-law interface the compiled tick calls.

Every follower controller here has the structure of the paper's Eq. (15):

.. math:: \\tau = \\tau_{ff}(q_d, \\dot q_d, \\ddot q_d) + J^T F^f + \\tau_x + K_p e + K_d \\dot e

The tick computes the feed-forward part; a controller's *law* chooses the diagonal gains
``K_p``, ``K_d`` and an optional extra torque ``tau_x`` from the errors, once per control
period. The PD part is then integrated implicitly with the plant (see :mod:`bimanual.sim.plant`),
which keeps iCub's light wrist stable at any gain.

A law is an ``@njit`` function that compiles for the signature :data:`LAW_SIGNATURE`::

    law(params, memory, e, de, dt, kp_out, kd_out, tau_out) -> None

``params`` is the controller's configuration packed in one float64 array (by its
``build_params``), ``memory`` a float64 array the law may keep state in between calls (an
integral, an adaptive estimate). Fixing the signature lets the tick take the law as a typed
function pointer and keep its on-disk compile cache.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import types

from bimanual.errors import InputError

_VEC = types.float64[::1]

#: ``law(params, memory, e, de, dt, kp_out, kd_out, tau_out) -> None``.
LAW_SIGNATURE = types.void(_VEC, _VEC, _VEC, _VEC, types.float64, _VEC, _VEC, _VEC)

#: The numba type of a law as the tick receives it.
LAW_TYPE = types.FunctionType(LAW_SIGNATURE)


@dataclass(frozen=True)
class ControllerConfig:
    """The scenario's ``[controller]`` table.

    Attributes
    ----------
    name : str
        The registered controller to run.
    kp0 : ndarray, shape (7,)
        Initial (or fixed) proportional gains :math:`K_{p0}` [N m/rad].
    kd0 : ndarray, shape (7,)
        Initial (or fixed) derivative gains :math:`K_{d0}` [N m s/rad].
    extra : dict
        Sub-tables that individual controllers read (for example ``fuzzy``).
    """

    name: str
    kp0: np.ndarray
    kd0: np.ndarray
    extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller: its law and how to build the law's parameters."""

    name: str
    summary: str
    law: Any  # a numba dispatcher compiled with LAW_SIGNATURE
    build_params: Callable[[ControllerConfig], np.ndarray]
    memory_size: int = 0
    #: The sub-tables of ``[controller]`` this controller reads.
    tables: tuple[str, ...] = ()

    def compiled_law(self) -> Any:
        """The law, compiled for :data:`LAW_SIGNATURE` (or loaded from numba's disk cache).

        Laws are compiled on first use rather than at import, so that importing the registry
        is cheap and a process can compile one controller while another compiles the loop.
        """
        if LAW_SIGNATURE.args not in self.law.overloads:  # a law may come compiled eagerly
            self.law.compile(LAW_SIGNATURE.args)
        return self.law


_REGISTRY: dict[str, ControllerSpec] = {}


def register(spec: ControllerSpec) -> ControllerSpec:
    """Register a controller by its name; a second registration of a name is refused."""
    if spec.name in _REGISTRY:
        raise ValueError(f"controller {spec.name!r} is registered already")
    _REGISTRY[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove a registered controller (for plug-ins and tests that register their own)."""
    _REGISTRY.pop(name, None)


def controller_names() -> tuple[str, ...]:
    """Names of the registered controllers, sorted."""
    return tuple(sorted(_REGISTRY))


def get_controller(name: str) -> ControllerSpec:
    """The controller registered as ``name``; InputError listing the known names otherwise."""
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(controller_names())
        raise InputError(f"unknown controller {name!r} (known: {known})") from None


def known_tables() -> set[str]:
    """Every ``[controller]`` sub-table some registered controller reads."""
    return {t for spec in _REGISTRY.values() for t in spec.tables}
