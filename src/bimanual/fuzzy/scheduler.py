"""The paper's fuzzy gain scheduler (Eqs. 18-23): per joint, dKp and dKd from |e| and |de|.

For joint ``i`` the crisp inputs are mapped onto the rule bases' input universes,
``x_e = lo + (hi - lo) min(|e_i| / e_scale_i, 1)`` (likewise ``x_de`` with ``de_scale``), the
two Mamdani systems (Tables III and IV) give normalised outputs ``y_p``, ``y_d``, and

.. math:: K_p^{(i)} = K_{p0}^{(i)} + \\Delta K_p^{(i)}, \\quad
          \\Delta K_p^{(i)} = \\text{dkp\\_max}_i\\, y_p \\qquad \\text{(Eq. 23)}

and likewise for :math:`K_d`.

The shipped rule bases ``paper_dkp`` and ``paper_dkd`` (``bimanual/data/fuzzy``) put both
inputs and the output on ``[0, 1]`` with four Gaussian sets (Eq. 18) of equal width
``sigma = 0.15`` (SPEC section 4) centred evenly at ZO = 0, S = 1/3, M = 2/3, L = 1: the even
spacing is the neutral choice the paper leaves open, and at this width neighbours cross at
membership 0.54, so every point of the universe is covered by at least one set above 0.5.
The rules are Tables III and IV as SPEC section 4 transcribes them.

References
----------
The paper, section III-B, Eqs. (18)-(23), Tables III and IV.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from bimanual._jit import inline_kernel, kernel
from bimanual.errors import InputError
from bimanual.fuzzy.fis_io import read_fis, resolve_fis
from bimanual.fuzzy.inference import CompiledFIS, fuzzify_pair, infer_output
from bimanual.fuzzy.system import DEFUZZ_METHODS, FuzzySystem

N_JOINTS = 7


@dataclass(frozen=True)
class SchedulerConfig:
    """Configuration of the gain scheduler; every field is validated.

    Parameters
    ----------
    dkp_fis, dkd_fis : str
        Shipped rule-base name (``"paper_dkp"``, ``"paper_dkd"``) or path to a ``.fis`` file.
    defuzz : str
        ``"centroid"``, ``"centre-of-sets"`` or ``"sampled-centroid"``; overrides the files'.
    e_scale : tuple of 7 float, rad
        The ``|e_i|`` that maps to the top of the input universe (larger values saturate).
    de_scale : tuple of 7 float, rad/s
        Same for ``|de_i|``.
    dkp_max : tuple of 7 float, N m/rad
        ``dKp_i = dkp_max_i * y`` with ``y`` the dKp system's output.
    dkd_max : tuple of 7 float, N m s/rad
        ``dKd_i = dkd_max_i * y``.
    """

    dkp_fis: str
    dkd_fis: str
    defuzz: str
    e_scale: tuple[float, ...]
    de_scale: tuple[float, ...]
    dkp_max: tuple[float, ...]
    dkd_max: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("dkp_fis", "dkd_fis", "defuzz"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise InputError(f"SchedulerConfig.{name} must be a non-empty string")
        if self.defuzz not in DEFUZZ_METHODS:
            raise InputError(
                f"SchedulerConfig.defuzz must be one of {', '.join(DEFUZZ_METHODS)}; "
                f"got {self.defuzz!r}"
            )
        for name, positive in (
            ("e_scale", True),
            ("de_scale", True),
            ("dkp_max", False),
            ("dkd_max", False),
        ):
            object.__setattr__(self, name, _joint_vector(name, getattr(self, name), positive))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> SchedulerConfig:
        """Build from a mapping (a scenario section); unknown or missing keys are refused."""
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise InputError(f"SchedulerConfig: unknown key(s) {', '.join(unknown)}")
        missing = [n for n in names if n not in data]
        if missing:
            raise InputError(f"SchedulerConfig: missing key(s) {', '.join(missing)}")
        return cls(**{n: data[n] for n in names})


def _joint_vector(name: str, value: Any, positive: bool) -> tuple[float, ...]:
    try:
        vec = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise InputError(f"SchedulerConfig.{name} must be {N_JOINTS} numbers") from None
    if len(vec) != N_JOINTS:
        raise InputError(f"SchedulerConfig.{name} must have {N_JOINTS} values, got {len(vec)}")
    if not all(math.isfinite(v) for v in vec):
        raise InputError(f"SchedulerConfig.{name} must be finite")
    if positive and min(vec) <= 0.0:
        raise InputError(f"SchedulerConfig.{name} must be > 0")
    if not positive and min(vec) < 0.0:
        raise InputError(f"SchedulerConfig.{name} must be >= 0")
    return vec


class Scheduler(NamedTuple):
    """The compiled scheduler (numba-passable): two rule bases and the per-joint scalings."""

    dkp: CompiledFIS
    dkd: CompiledFIS
    e_scale: NDArray[np.float64]
    de_scale: NDArray[np.float64]
    dkp_max: NDArray[np.float64]
    dkd_max: NDArray[np.float64]
    shared_inputs: bool


def load_rule_base(name_or_path: str, defuzz: str) -> FuzzySystem:
    """Read a shipped or user rule base, check it is 2-input 1-output, set its defuzzification."""
    system = read_fis(resolve_fis(name_or_path))
    if len(system.inputs) != 2 or len(system.outputs) != 1:
        raise InputError(
            f"{name_or_path}: a gain rule base needs 2 inputs (|e|, |de|) and 1 output, "
            f"got {len(system.inputs)} and {len(system.outputs)}"
        )
    return system.with_defuzz(defuzz)


def build_scheduler(config: SchedulerConfig) -> Scheduler:
    """Compile the scheduler of ``config`` (reads the two ``.fis`` rule bases)."""
    dkp = load_rule_base(config.dkp_fis, config.defuzz).compile()
    dkd = load_rule_base(config.dkd_fis, config.defuzz).compile()
    # The paper's two rule bases fuzzify |e|, |de| with the same sets: do it once per joint.
    shared = all(
        np.array_equal(getattr(dkp, name), getattr(dkd, name))
        for name in ("in_kind", "in_par", "in_start", "in_range")
    )
    return Scheduler(
        dkp=dkp,
        dkd=dkd,
        e_scale=np.array(config.e_scale),
        de_scale=np.array(config.de_scale),
        dkp_max=np.array(config.dkp_max),
        dkd_max=np.array(config.dkd_max),
        shared_inputs=shared,
    )


@inline_kernel
def _universe(f: CompiledFIS, i: int, value: float, scale: float) -> float:
    """``|value|`` scaled onto input ``i``'s range, saturated at its top."""
    lo, hi = f.in_range[i, 0], f.in_range[i, 1]
    return lo + (hi - lo) * min(abs(value) / scale, 1.0)


@kernel
def fuzzy_gains(
    scheduler: Scheduler,
    abs_e: NDArray[np.float64],
    abs_de: NDArray[np.float64],
    kp0: NDArray[np.float64],
    kd0: NDArray[np.float64],
    kp_out: NDArray[np.float64],
    kd_out: NDArray[np.float64],
) -> None:
    """Fill ``kp_out = kp0 + dKp`` and ``kd_out = kd0 + dKd`` for the joints (Eq. 22-23).

    Allocation-free; ``abs_e`` (rad) and ``abs_de`` (rad/s) may be signed (their magnitude
    is used).
    """
    dkp, dkd = scheduler.dkp, scheduler.dkd
    e_scale, de_scale = scheduler.e_scale, scheduler.de_scale
    dkp_max, dkd_max = scheduler.dkp_max, scheduler.dkd_max
    mu_p = dkp.mu_in
    mu_d = dkp.mu_in if scheduler.shared_inputs else dkd.mu_in
    for i in range(kp_out.shape[0]):
        fuzzify_pair(
            dkp, _universe(dkp, 0, abs_e[i], e_scale[i]), _universe(dkp, 1, abs_de[i], de_scale[i])
        )
        kp_out[i] = kp0[i] + dkp_max[i] * infer_output(dkp, mu_p)
        if not scheduler.shared_inputs:
            fuzzify_pair(
                dkd,
                _universe(dkd, 0, abs_e[i], e_scale[i]),
                _universe(dkd, 1, abs_de[i], de_scale[i]),
            )
        kd_out[i] = kd0[i] + dkd_max[i] * infer_output(dkd, mu_d)
