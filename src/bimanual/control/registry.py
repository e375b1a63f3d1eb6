"""The controller registry and the gain-law interface the compiled tick calls.

A controller is a compiled *law* and a torque *structure*. Once per control period the law
chooses diagonal gains ``K_p``, ``K_d`` and an extra torque ``tau_x`` from the errors and what
the controller sees; the tick computes the model terms of the controller's structure
(:data:`STRUCTURES`) and adds them up. With :math:`F^f = -f` the force the hand exerts on the
ball, :math:`\\hat q, \\hat{\\dot q}` the joints as seen:

``"feedforward"``, the paper's Eq. (15), the model at the reference:

.. math:: \\tau = M(q_d)\\ddot q_d + C(q_d, \\dot q_d)\\dot q_d + G(q_d) + J^T F^f
          + \\tau_x + K_p e + K_d \\dot e

``"inverse-dynamics"``, the model at the measured state (``K_p, K_d`` are accelerations per
unit error here, [1/s^2] and [1/s]):

.. math:: \\tau = M(\\hat q)(\\ddot q_d + K_p e + K_d \\dot e)
          + C(\\hat q, \\hat{\\dot q})\\hat{\\dot q} + G(\\hat q) + J^T F^f + \\tau_x

``"passivity"``, the reference velocity :math:`\\dot q_r = \\dot q_d + \\Lambda e` with
:math:`\\Lambda` the first seven entries of the law's ``params``, and the Christoffel-form
:math:`C` (:func:`bimanual.robot.dynamics.rnea_bilinear`):

.. math:: \\tau = M(\\hat q)\\ddot q_r + C(\\hat q, \\hat{\\dot q})\\dot q_r + G(\\hat q)
          + J^T F^f + \\tau_x + K_p e + K_d \\dot e

``"cartesian"``, gravity only (the law shapes the hand's force itself, and the contact force
is not cancelled):

.. math:: \\tau = G(\\hat q) + \\tau_x + K_p e + K_d \\dot e

A law is an ``@njit`` function that compiles for the signature :data:`LAW_SIGNATURE`::

    law(params, memory, e, de, view, dt, kp_out, kd_out, tau_out) -> None

``params`` is the controller's configuration packed in one float64 array (by its
``build_params``), ``memory`` a float64 array the law may keep state in between calls (an
integral, an adaptive estimate), ``view`` what the controller sees (:mod:`bimanual.control.view`)
and ``dt`` the control period [s]. Fixing the signature lets the tick take the law as a typed
function pointer and keep its on-disk compile cache.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numba import types
from pydantic import Field, create_model, model_validator

from bimanual.errors import InputError
from bimanual.validation import KeyedError, NonNegative, StrictModel, Text, joints

_VEC = types.float64[::1]

#: ``law(params, memory, e, de, view, dt, kp_out, kd_out, tau_out) -> None``.
LAW_SIGNATURE = types.void(_VEC, _VEC, _VEC, _VEC, _VEC, types.float64, _VEC, _VEC, _VEC)

#: The torque structures (module docstring), by name, as the tick's codes.
STRUCTURES = {"feedforward": 0, "inverse-dynamics": 1, "passivity": 2, "cartesian": 3}

#: The numba type of a law as the tick receives it.
LAW_TYPE = types.FunctionType(LAW_SIGNATURE)


class ControllerConfig(StrictModel):
    """The scenario's ``[controller]`` table.

    :func:`controller_model` adds a field per sub-table a registered controller reads (for
    example ``fuzzy``, a :class:`~bimanual.fuzzy.scheduler.SchedulerConfig`) and restricts
    ``name`` to the registered controllers; :meth:`table` reads a sub-table.
    """

    name: Text = Field(description="[-] the registered controller to run")
    kp0_nm_per_rad: joints(NonNegative) = Field(  # type: ignore[valid-type]
        description="[N m/rad] per joint, initial (or fixed) proportional gains Kp0"
    )
    kd0_nm_s_per_rad: joints(NonNegative) = Field(  # type: ignore[valid-type]
        description="[N m s/rad] per joint, initial (or fixed) derivative gains Kd0"
    )

    def table(self, key: str) -> Any:
        """The validated ``[controller.<key>]`` sub-table, or None when absent."""
        return getattr(self, key, None)

    @model_validator(mode="after")
    def _tables_present(self) -> ControllerConfig:
        spec = _REGISTRY.get(self.name)
        for key in () if spec is None else sorted(spec.tables):
            if self.table(key) is None:
                raise KeyedError(key, f"missing ({self.name} reads it)")
        return self


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller: its law and how to build the law's parameters."""

    name: str
    summary: str
    law: Any  # a numba dispatcher compiled with LAW_SIGNATURE
    build_params: Callable[[ControllerConfig], np.ndarray]
    memory_size: int = 0
    #: The torque structure the tick computes around the law (a key of :data:`STRUCTURES`).
    structure: str = "feedforward"
    #: The law's memory at a run's start (zeros if None); ``memory_size`` entries.
    initial_memory: Callable[[ControllerConfig], np.ndarray] | None = None
    #: The first of four entries of ``memory`` recorded every tick (``estimate``), or None.
    estimate_slot: int | None = None
    #: The sub-tables of ``[controller]`` this controller reads, each with its model.
    tables: Mapping[str, type[StrictModel]] = field(default_factory=dict)
    #: Whether the law reads ``[controller]``'s own Kp0 and Kd0.
    reads_gains: bool = True
    #: The units of the gains the law chooses, ``(K_p, K_d)``, as plots and readouts label
    #: them: torque per unit error, except in the ``inverse-dynamics`` structure, where they
    #: are accelerations per unit error (module docstring).
    gain_units: tuple[str, str] = ("N m/rad", "N m s/rad")
    #: A stability rule on the controller's delay [s] (the state's age plus one control
    #: period), checked when a scenario is loaded: raises a ``KeyedError`` naming the key.
    check_delay: Callable[[ControllerConfig, float], None] | None = None

    def parameters(self, config: ControllerConfig) -> dict[str, Any]:
        """Every value this controller reads, by its scenario key under ``controller.``."""
        out: dict[str, Any] = {}
        if self.reads_gains:
            out["kp0_nm_per_rad"] = list(config.kp0_nm_per_rad)
            out["kd0_nm_s_per_rad"] = list(config.kd0_nm_s_per_rad)
        for key in sorted(self.tables):
            for name, value in config.table(key).model_dump().items():
                out[f"{key}.{name}"] = list(value) if isinstance(value, tuple) else value
        return out

    def memory(self, config: ControllerConfig) -> np.ndarray:
        """The law's memory at a run's start (at least one entry: numba wants no empty array)."""
        if self.initial_memory is None:
            return np.zeros(max(self.memory_size, 1))
        out = np.ascontiguousarray(self.initial_memory(config), dtype=np.float64)
        if out.shape != (self.memory_size,):
            raise ValueError(f"{self.name}: initial memory {out.shape} != ({self.memory_size},)")
        return out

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
    """Register a controller by its name; a second registration of a name is refused.

    A sub-table another controller reads already must come with the same model.
    """
    if spec.name in _REGISTRY:
        raise ValueError(f"controller {spec.name!r} is registered already")
    if spec.structure not in STRUCTURES:
        raise ValueError(f"controller {spec.name!r}: unknown structure {spec.structure!r}")
    for key, model in spec.tables.items():
        other = known_tables().get(key, model)
        if other is not model or key in ControllerConfig.model_fields:
            raise ValueError(f"controller {spec.name!r}: [controller.{key}] is taken already")
    _REGISTRY[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove a registered controller (for plug-ins and tests that register their own)."""
    _REGISTRY.pop(name, None)


def registry_state() -> tuple[tuple[str, tuple[tuple[str, type[StrictModel]], ...]], ...]:
    """What the scenario's model depends on: each controller's name and sub-tables."""
    return tuple(
        (name, tuple(sorted(_REGISTRY[name].tables.items()))) for name in sorted(_REGISTRY)
    )


_MODELS: dict[Any, type[ControllerConfig]] = {}


def controller_model() -> type[ControllerConfig]:
    """The ``[controller]`` table's model for the registered controllers (built once each)."""
    state = registry_state()
    model = _MODELS.get(state)
    if model is None:
        names = controller_names()
        tables: dict[str, Any] = {
            key: (sub | None, Field(None, description=f"[controller.{key}], read by {who}"))
            for key, (sub, who) in sorted(_table_readers().items())
        }
        model = create_model(
            "ControllerTable",
            __base__=ControllerConfig,
            __doc__=ControllerConfig.__doc__,
            name=(Literal[names], Field(description="[-] the registered controller to run")),  # type: ignore[arg-type]
            **tables,
        )
        _MODELS.clear()
        _MODELS[state] = model
    return model


def _table_readers() -> dict[str, tuple[type[StrictModel], str]]:
    """Each registered sub-table: its model and the controllers that read it."""
    out: dict[str, tuple[type[StrictModel], str]] = {}
    for name in controller_names():
        for key, model in _REGISTRY[name].tables.items():
            who = out[key][1] + ", " + name if key in out else name
            out[key] = (model, who)
    return out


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


def known_tables() -> dict[str, type[StrictModel]]:
    """Every ``[controller]`` sub-table some registered controller reads, with its model."""
    return {key: model for key, (model, _who) in _table_readers().items()}
