"""A Mamdani fuzzy system built in Python: variables, sets, rules, methods.

>>> from bimanual.fuzzy import FuzzySystem, MembershipFunction as MF, Rule, Variable
>>> lo_hi = [MF("lo", "trimf", (0, 0, 1)), MF("hi", "trimf", (0, 1, 1))]
>>> sys = FuzzySystem(
...     inputs=(Variable("x", (0.0, 1.0), tuple(lo_hi)),),
...     outputs=(Variable("y", (0.0, 1.0), tuple(lo_hi)),),
...     rules=(Rule((1,), (2,)), Rule((2,), (1,))),
...     defuzz="centre-of-sets",
... )
>>> float(sys.evaluate([[0.25]])[0, 0])
0.25

Rules follow MATLAB's ``.fis`` conventions so files map one to one: ``antecedent[i]`` is the
1-based index of a set of input ``i`` (0: any, negative: NOT), ``consequent[o]`` a 1-based set
of output ``o`` (0: no conclusion for that output).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bimanual.errors import InputError
from bimanual.fuzzy.defuzz import work_size
from bimanual.fuzzy.inference import (
    CONNECT_AND,
    CONNECT_OR,
    DEFUZZ_CODES,
    CompiledFIS,
    evaluate_batch,
)
from bimanual.fuzzy.membership import MembershipFunction

AND_METHODS = ("min", "prod")
OR_METHODS = ("max", "probor")
DEFUZZ_METHODS = tuple(DEFUZZ_CODES)
# MATLAB's evalfis samples the output range at 101 points by default.
MATLAB_SAMPLE_POINTS = 101


@dataclass(frozen=True)
class Variable:
    """An input or output variable: a name, a range ``(lo, hi)`` and its sets."""

    name: str
    range: tuple[float, float]
    sets: tuple[MembershipFunction, ...]

    def __post_init__(self) -> None:
        lo, hi = (float(v) for v in self.range)
        object.__setattr__(self, "range", (lo, hi))
        object.__setattr__(self, "sets", tuple(self.sets))
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"variable {self.name!r}: range must be finite with lo < hi")
        if not math.isfinite(hi - lo):
            raise InputError(
                f"variable {self.name!r}: range [{lo:g} {hi:g}]: its width overflows float64"
            )
        if not self.sets:
            raise InputError(f"variable {self.name!r}: needs at least one membership function")

    def index(self, set_name: str) -> int:
        """1-based index of the set named ``set_name`` (the ``.fis`` rule convention)."""
        for i, mf in enumerate(self.sets):
            if mf.name == set_name:
                return i + 1
        raise InputError(f"variable {self.name!r} has no set named {set_name!r}")


def check_sampled_range(var: Variable, n_samples: int = MATLAB_SAMPLE_POINTS) -> None:
    r"""Refuse an output range whose sampled universe would not stay finite.

    The sampled centroid sums :math:`y_i \mu(y_i)` over ``n_samples`` even points of the
    range, so every partial sum is bounded by ``n_samples * max(|lo|, |hi|)``; when that
    overflows float64 (a range of +-1e307, say) the centroid would be inf or NaN.

    Raises
    ------
    InputError
        Naming the variable, its range and the sample count.
    """
    lo, hi = var.range
    if not math.isfinite(n_samples * max(abs(lo), abs(hi))):
        raise InputError(
            f"variable {var.name!r}: range [{lo:g} {hi:g}]: its {n_samples} sampled points "
            "sum beyond float64 (the sampled centroid would not be finite); use a narrower range"
        )


@dataclass(frozen=True)
class Rule:
    """``IF in_1 is A_1 AND/OR ... THEN out_1 is B_1, ...`` in ``.fis`` index form."""

    antecedent: tuple[int, ...]
    consequent: tuple[int, ...]
    weight: float = 1.0
    connection: str = "and"

    def __post_init__(self) -> None:
        object.__setattr__(self, "antecedent", tuple(int(a) for a in self.antecedent))
        object.__setattr__(self, "consequent", tuple(int(c) for c in self.consequent))
        object.__setattr__(self, "weight", float(self.weight))
        if self.connection not in ("and", "or"):
            raise InputError(f"rule connection must be 'and' or 'or', got {self.connection!r}")
        if not 0.0 <= self.weight <= 1.0:
            raise InputError(f"rule weight must be in [0, 1], got {self.weight}")


@dataclass(frozen=True)
class FuzzySystem:
    """A Mamdani system: min implication, max aggregation (the only ones supported).

    Parameters
    ----------
    inputs, outputs : tuple of Variable
    rules : tuple of Rule
    and_method : {"min", "prod"}
    or_method : {"max", "probor"}
    defuzz : {"centroid", "centre-of-sets", "sampled-centroid"}
        ``centroid`` is the exact continuous centroid, ``centre-of-sets`` the paper's Eq. (21),
        ``sampled-centroid`` MATLAB's centroid over ``n_samples`` points.
    name : str
    n_samples : int
        Sample count of ``sampled-centroid`` (MATLAB's default, 101).
    """

    inputs: tuple[Variable, ...]
    outputs: tuple[Variable, ...]
    rules: tuple[Rule, ...]
    and_method: str = "min"
    or_method: str = "max"
    defuzz: str = "centroid"
    name: str = "fis"
    n_samples: int = MATLAB_SAMPLE_POINTS

    def __post_init__(self) -> None:
        for field in ("inputs", "outputs", "rules"):
            object.__setattr__(self, field, tuple(getattr(self, field)))
        _check_choice("and_method", self.and_method, AND_METHODS)
        _check_choice("or_method", self.or_method, OR_METHODS)
        _check_choice("defuzz", self.defuzz, DEFUZZ_METHODS)
        if not self.inputs or not self.outputs or not self.rules:
            raise InputError("a fuzzy system needs at least one input, one output and one rule")
        if self.n_samples < 2:
            raise InputError(f"n_samples must be >= 2, got {self.n_samples}")
        for k, rule in enumerate(self.rules, start=1):
            _check_rule(k, rule, self.inputs, self.outputs)
        for var in self.outputs:
            check_sampled_range(var, self.n_samples)

    def with_defuzz(self, method: str) -> FuzzySystem:
        """The same system with another defuzzification method."""
        return dataclasses.replace(self, defuzz=method)

    def compile(self) -> CompiledFIS:
        """A fresh :class:`CompiledFIS` (its own scratch buffers) for njit callers."""
        in_kind, in_par, in_start = _stack(self.inputs)
        out_kind, out_par, out_start = _stack(self.outputs)
        n_out_sets = out_kind.shape[0]
        options = [
            AND_METHODS.index(self.and_method),
            OR_METHODS.index(self.or_method),
            DEFUZZ_CODES[self.defuzz],
            self.n_samples,
            int(all(r.connection == "and" for r in self.rules)),
            int(all(r.weight == 1.0 for r in self.rules)),
        ]
        n_work = max(work_size(len(v.sets)) for v in self.outputs)
        return CompiledFIS(
            in_kind=in_kind,
            in_par=in_par,
            in_start=in_start,
            in_range=np.array([v.range for v in self.inputs], dtype=np.float64),
            in_regular=np.array([_regular_row(v) for v in self.inputs], dtype=np.float64),
            in_ratio=np.concatenate([_ratios(v) for v in self.inputs]),
            out_kind=out_kind,
            out_par=out_par,
            out_start=out_start,
            out_range=np.array([v.range for v in self.outputs], dtype=np.float64),
            out_centre=np.array([mf.centre for v in self.outputs for mf in v.sets]),
            ante_idx=_antecedent_index(self.rules, in_start),
            cons_idx=_consequent_index(self.rules, out_start, spare=n_out_sets),
            weight=np.array([r.weight for r in self.rules], dtype=np.float64),
            connect=np.array(
                [CONNECT_AND if r.connection == "and" else CONNECT_OR for r in self.rules],
                dtype=np.int64,
            ),
            options=np.array(options, dtype=np.int64),
            mu_in=np.concatenate([np.zeros(2 * in_kind.shape[0]), [1.0, 0.0]]),
            level=np.zeros(n_out_sets + 1),  # + the spare row of cons_idx
            logh=np.zeros(n_out_sets),
            half=np.zeros(n_out_sets),
            act=np.zeros(n_out_sets, dtype=np.int64),
            buf=np.zeros(n_work),
            own=np.zeros(n_work, dtype=np.int64),
        )

    @cached_property
    def _compiled(self) -> CompiledFIS:
        return self.compile()

    def evaluate(self, x: ArrayLike) -> NDArray[np.float64]:
        """Crisp outputs, shape (n, n_outputs), for inputs ``x`` of shape (n, n_inputs).

        Inputs outside an input's range are saturated to it. The batch runs in one compiled
        call (no Python per row).
        """
        xa = np.ascontiguousarray(x, dtype=np.float64)
        if xa.ndim != 2 or xa.shape[1] != len(self.inputs):
            raise InputError(
                f"evaluate expects an array of shape (n, {len(self.inputs)}), got {xa.shape}"
            )
        if not np.all(np.isfinite(xa)):
            raise InputError("evaluate: inputs must be finite")
        out = np.empty((xa.shape[0], len(self.outputs)))
        evaluate_batch(self._compiled, xa, out)
        return out


def _check_choice(field: str, value: str, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise InputError(f"{field} must be one of {', '.join(allowed)}; got {value!r}")


def _check_rule(
    k: int, rule: Rule, inputs: Sequence[Variable], outputs: Sequence[Variable]
) -> None:
    """Refuse a rule that names an input, output or set that does not exist."""
    if len(rule.antecedent) != len(inputs):
        raise InputError(f"rule {k}: {len(rule.antecedent)} antecedents for {len(inputs)} inputs")
    if len(rule.consequent) != len(outputs):
        raise InputError(f"rule {k}: {len(rule.consequent)} consequents for {len(outputs)} outputs")
    for var, idx in zip(inputs, rule.antecedent, strict=True):
        if abs(idx) > len(var.sets):
            raise InputError(f"rule {k}: input {var.name!r} has no set number {abs(idx)}")
    for var, idx in zip(outputs, rule.consequent, strict=True):
        if idx < 0:
            raise InputError(f"rule {k}: negated consequents (NOT in THEN) are not supported")
        if idx > len(var.sets):
            raise InputError(f"rule {k}: output {var.name!r} has no set number {idx}")
    if all(idx == 0 for idx in rule.consequent):
        raise InputError(f"rule {k}: concludes nothing")


# Largest exponent the recurrence may meet (exp overflows past ~709): beyond it, one exp a set.
_MAX_EXPONENT = 600.0
# Relative tolerance on equal sigmas and equal centre spacing (files round 1/3 to 17 digits).
_REGULAR_RTOL = 1e-12


def regular_partition(var: Variable) -> tuple[float, float, float] | None:
    """``(c_0, Delta, K)`` if ``var``'s sets are Gaussians of one sigma at evenly spaced
    centres (the paper's), so that fuzzification can use the two-``exp`` recurrence; else None.
    """
    sets = var.sets
    if len(sets) < 2 or any(mf.kind != "gaussmf" for mf in sets):
        return None
    sigma = sets[0].params[0]
    centres = np.array([mf.params[1] for mf in sets])
    steps = np.diff(centres)
    if not all(abs(mf.params[0] - sigma) <= _REGULAR_RTOL * sigma for mf in sets):
        return None
    delta = float(np.mean(steps))
    if delta <= 0 or np.max(np.abs(steps - delta)) > _REGULAR_RTOL * delta:
        return None
    k = 1.0 / (2.0 * sigma * sigma)
    lo, hi = var.range
    reach = max(abs(lo - centres[0]), abs(hi - centres[0]))
    if k * reach * reach > _MAX_EXPONENT or 2.0 * k * delta * reach > _MAX_EXPONENT:
        return None
    return float(centres[0]), delta, k


def _regular_row(var: Variable) -> tuple[float, float, float]:
    reg = regular_partition(var)
    return (0.0, 0.0, 0.0) if reg is None else (1.0, reg[0], 2.0 * reg[2] * reg[1])


def _ratios(var: Variable) -> NDArray[np.float64]:
    reg = regular_partition(var)
    if reg is None:
        return np.ones(len(var.sets))
    _, delta, k = reg
    return np.array(
        [1.0] + [math.exp(-k * delta * delta * (2 * j - 1)) for j in range(1, len(var.sets))]
    )


def _antecedent_index(rules: Sequence[Rule], in_start: NDArray[np.int64]) -> NDArray[np.int64]:
    """Rows of ``CompiledFIS.mu_in`` each antecedent reads (see :class:`CompiledFIS`)."""
    n = int(in_start[-1])
    idx = np.empty((len(rules), len(in_start) - 1), dtype=np.int64)
    for r, rule in enumerate(rules):
        neutral = 2 * n if rule.connection == "and" else 2 * n + 1  # 1 for AND, 0 for OR
        for i, a in enumerate(rule.antecedent):
            row = int(in_start[i]) + abs(a) - 1
            idx[r, i] = neutral if a == 0 else (row if a > 0 else n + row)
    return idx


def _consequent_index(
    rules: Sequence[Rule], out_start: NDArray[np.int64], spare: int
) -> NDArray[np.int64]:
    """Row of ``CompiledFIS.level`` each rule concludes per output, ``spare`` for none."""
    idx = np.full((len(rules), len(out_start) - 1), spare, dtype=np.int64)
    for r, rule in enumerate(rules):
        for o, c in enumerate(rule.consequent):
            if c > 0:
                idx[r, o] = int(out_start[o]) + c - 1
    return idx


def _stack(
    variables: Sequence[Variable],
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    """Kind codes, parameter rows and start offsets of all variables' sets, stacked."""
    rows = [mf.compiled_row() for v in variables for mf in v.sets]
    kinds = np.array([k for k, _ in rows], dtype=np.int64)
    pars = np.array([p for _, p in rows], dtype=np.float64)
    start = np.cumsum([0] + [len(v.sets) for v in variables]).astype(np.int64)
    return kinds, pars, start
