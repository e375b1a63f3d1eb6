"""From the haptic device's frame to a root-frame target for the left hand.

.. math:: X_d = t + s\\, R\\, \\operatorname{clip}(p, -w, w)

with ``p`` the device position, ``w`` the device workspace half sides, ``s`` the scale, ``R``
the device-to-root rotation and ``t`` the translation (the paper's "proper scaling and
translation", Sec. II-B; its values are open,
docs/sources.md, 'Values the paper leaves open').
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, field_validator

from bimanual.errors import InputError
from bimanual.validation import Finite, Flag, Positive, StrictModel, validate

#: Novint Falcon workspace: a 4 in (0.1016 m) cube, so +-0.0508 m per axis (Novint Falcon
#: technical specifications); rounded to the +-5 cm (docs/sources.md, 'Haptic device').
FALCON_WORKSPACE_HALF_M = (0.05, 0.05, 0.05)


def _vector3(name: str, value: Any) -> np.ndarray:
    """Return ``value`` as a finite float (3,) array or raise naming ``name``."""
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"device map: {name} must be 3 numbers, got {value!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InputError(f"device map: {name} must be 3 finite numbers, got {value!r}")
    return v


def _rotation(value: Any) -> np.ndarray:
    """Return ``value`` as a proper rotation matrix or raise."""
    try:
        r = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"device map: rotation must be a 3x3 matrix, got {value!r}") from None
    if r.shape != (3, 3) or not np.all(np.isfinite(r)):
        raise InputError(f"device map: rotation must be a finite 3x3 matrix, got {value!r}")
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-9) or np.linalg.det(r) < 0.0:
        raise InputError("device map: rotation must be orthonormal with determinant +1")
    return r


#: Three finite numbers (a position or a half side, in metres).
Vector3 = Annotated[tuple[Finite, ...], Field(min_length=3, max_length=3)]


class DeviceMapConfig(StrictModel):
    """A device map's table: the :class:`DeviceMap`'s values with their units."""

    scale: Positive = Field(1.0, description="[-] root-frame metres per device metre")
    translation_m: Literal["leader-start"] | Vector3 = Field(
        (0.0, 0.0, 0.0),
        description='[m] root-frame position of the device origin, or "leader-start": the '
        "leader's starting hand (the paper's Eq. 8)",
    )
    rotation: Annotated[tuple[Vector3, ...], Field(min_length=3, max_length=3)] | None = Field(
        None,
        description="[-] device-to-root rotation, three rows; identity when omitted",
    )
    workspace_half_m: Annotated[tuple[Positive, ...], Field(min_length=3, max_length=3)] = Field(
        FALCON_WORKSPACE_HALF_M, description="[m] device workspace half sides"
    )
    strict: Flag = Field(
        False, description="refuse samples outside the workspace instead of clipping them"
    )

    @field_validator("rotation")
    @classmethod
    def _proper(cls, value: tuple[tuple[float, ...], ...] | None) -> Any:
        if value is not None:
            r = np.asarray(value, dtype=np.float64)
            if not np.allclose(r @ r.T, np.eye(3), atol=1e-9) or np.linalg.det(r) < 0.0:
                raise ValueError("must be orthonormal with determinant +1")
        return value


@dataclass(frozen=True, eq=False)
class DeviceMap:
    """Scale, rotation and translation from the device frame to the root frame.

    Parameters
    ----------
    scale : float
        Root-frame metres per device metre [-].
    translation : array (3,)
        Root-frame position [m] of the device origin.
    rotation : array (3, 3), optional
        Device-to-root rotation; identity when omitted (device axes along root axes).
    workspace_half_m : array (3,)
        Device workspace half sides [m]; default the Falcon's.
    strict : bool
        Refuse samples outside the workspace instead of clipping them.
    """

    scale: float = 1.0
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotation: np.ndarray | None = None
    workspace_half_m: np.ndarray = field(default_factory=lambda: np.array(FALCON_WORKSPACE_HALF_M))
    strict: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.scale) and self.scale > 0.0):
            raise InputError(f"device map: scale must be a finite number > 0, got {self.scale}")
        object.__setattr__(self, "scale", float(self.scale))
        object.__setattr__(self, "translation", _vector3("translation", self.translation))
        rot = np.eye(3) if self.rotation is None else _rotation(self.rotation)
        object.__setattr__(self, "rotation", rot)
        half = _vector3("workspace_half_m", self.workspace_half_m)
        if np.any(half <= 0.0):
            raise InputError(f"device map: workspace_half_m must be > 0, got {half.tolist()}")
        object.__setattr__(self, "workspace_half_m", half)
        object.__setattr__(self, "strict", bool(self.strict))

    @classmethod
    def from_config(
        cls, config: DeviceMapConfig, leader_start: np.ndarray | None = None
    ) -> DeviceMap:
        """The map a validated table describes.

        ``translation_m = "leader-start"`` puts the device origin on ``leader_start``, the
        leader's starting hand [m].
        """
        if config.translation_m == "leader-start":
            if leader_start is None:
                raise InputError('device map: translation_m = "leader-start" needs the leader')
            translation = leader_start
        else:
            translation = np.asarray(config.translation_m, dtype=np.float64)
        return cls(
            scale=config.scale,
            translation=translation,
            rotation=None if config.rotation is None else np.asarray(config.rotation),
            workspace_half_m=np.asarray(config.workspace_half_m, dtype=np.float64),
            strict=config.strict,
        )

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any]) -> DeviceMap:
        """Build from the keyword names of :class:`DeviceMap` (``translation`` in metres)."""
        data = dict(table)
        if "translation" in data:
            data["translation_m"] = data.pop("translation")
        config = validate(DeviceMapConfig, data, "device map", listing="key(s)")
        return cls.from_config(config)

    @property
    def linear(self) -> np.ndarray:
        """The linear part ``s R`` (3, 3), which also maps device velocities to root ones."""
        assert self.rotation is not None
        return self.scale * self.rotation

    def clip(self, p_device: np.ndarray) -> tuple[np.ndarray, int]:
        """Clip device positions to the workspace; return them and the number of rows clipped.

        Raises
        ------
        InputError
            In strict mode, naming the first sample outside the workspace.
        """
        p = np.atleast_2d(np.asarray(p_device, dtype=np.float64))
        outside = np.any(np.abs(p) > self.workspace_half_m, axis=1)
        n_clipped = int(np.count_nonzero(outside))
        if n_clipped and self.strict:
            k = int(np.argmax(outside))
            raise InputError(
                f"device map: sample {k} at {p[k].tolist()} m is outside the device workspace "
                f"+-{self.workspace_half_m.tolist()} m (strict mode; {n_clipped} such samples)"
            )
        return np.clip(p, -self.workspace_half_m, self.workspace_half_m), n_clipped

    def to_root(self, p_device: np.ndarray) -> tuple[np.ndarray, int]:
        """Map device positions (n, 3) [m] to root-frame targets (n, 3) [m].

        Returns
        -------
        p_root : ndarray (n, 3)
            ``t + s R clip(p)``.
        n_clipped : int
            Samples that were outside the workspace and were clipped.
        """
        p, n_clipped = self.clip(p_device)
        return self.translation + p @ self.linear.T, n_clipped
