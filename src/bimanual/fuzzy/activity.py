r"""Post-hoc activity of the gain scheduler: where its inputs sit and which rules fire.

Everything here takes arrays (a run's scheduler inputs, per tick and joint) and the two rule
bases; nothing runs in the compiled tick. The inputs are normalised exactly as the
scheduler normalises them (:mod:`bimanual.fuzzy.scheduler`):

.. math:: x = lo + (hi - lo)\, \min(|v| / s, 1)

with :math:`[lo, hi]` the input's universe in the ``.fis`` file and :math:`s` the joint's
``e_scale`` (rad) or ``de_scale`` (rad/s).

Definitions
-----------
An input **leaves ZO** at a tick when its membership in ZO is *not the largest* of its sets:

.. math:: \mu_{ZO}(x) < \max_{k \ne ZO} \mu_k(x)

(a tie keeps it in ZO). For the shipped sets (Gaussians of one sigma at 0, 1/3, 2/3, 1) ZO
and S cross at :math:`x = 1/6`, so the input leaves ZO exactly when :math:`|v| > s / 6`.

The **firing strength** of rule :math:`r` (``IF |e| is A_a AND |de| is B_b``) at a tick is
its antecedent's degree, the value Mamdani inference clips the rule's consequent at (Eq. 20):

.. math:: w_r = \text{weight}_r \cdot \min\big(\mu_{A_a}(x_e), \mu_{B_b}(x_{de})\big)

(product for ``and_method = "prod"``; max or probabilistic OR for an OR rule; an antecedent
index 0 counts as "any", a negative one as NOT). The **rule-activity matrix** of an output
sums :math:`w_r` over the run's ticks into the cell (row :math:`a`, column :math:`b`) of
rule :math:`r`'s antecedent: rows are the |e| sets, columns the |de| sets, in the file's set
order (ZO, S, M, L for the shipped rule bases), as Tables III and IV lay them out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bimanual.errors import InputError
from bimanual.fuzzy.membership import MembershipFunction
from bimanual.fuzzy.system import FuzzySystem, Rule, Variable

#: The name of the "zero" set of an input (Tables III and IV).
ZERO_SET = "ZO"


def universe_inputs(
    values: ArrayLike, scale: ArrayLike, value_range: tuple[float, float]
) -> NDArray[np.float64]:
    r"""``|values|`` mapped onto an input universe as the scheduler maps them.

    .. math:: x = lo + (hi - lo)\, \min(|v| / s, 1)

    Parameters
    ----------
    values : array_like, shape (n_ticks, n_joints)
        Errors (rad) or error rates (rad/s); the sign is ignored.
    scale : array_like, shape (n_joints,)
        The joints' scales, in the unit of ``values``; > 0.
    value_range : (float, float)
        The input's universe ``(lo, hi)``.

    Returns
    -------
    ndarray, shape of ``values``
    """
    s = np.asarray(scale, dtype=np.float64)
    if np.any(s <= 0.0):
        raise InputError("input scales must be > 0")
    lo, hi = value_range
    ratio = np.minimum(np.abs(np.asarray(values, dtype=np.float64)) / s, 1.0)
    out: NDArray[np.float64] = lo + (hi - lo) * ratio
    return out


def membership_values(mf: MembershipFunction, x: ArrayLike) -> NDArray[np.float64]:
    """Membership of ``x`` in the set ``mf`` (numpy, any shape; MATLAB's formulas)."""
    xa = np.asarray(x, dtype=np.float64)
    p = mf.params
    if mf.kind == "gaussmf":
        sigma, c = p
        return np.exp(-((xa - c) ** 2) / (2.0 * sigma * sigma))
    a, b, c, d = (p[0], p[1], p[1], p[2]) if mf.kind == "trimf" else p
    rise = (xa - a) / (b - a) if b > a else np.ones_like(xa)  # a vertical edge: 1 from a on
    fall = (d - xa) / (d - c) if d > c else np.ones_like(xa)
    inside = (xa >= a) & (xa <= d)
    return np.where(inside, np.clip(np.minimum(rise, fall), 0.0, 1.0), 0.0)


def memberships(variable: Variable, x: ArrayLike) -> NDArray[np.float64]:
    """Memberships of ``x`` (saturated to the variable's range) in every set, on a last axis."""
    xa = np.clip(np.asarray(x, dtype=np.float64), *variable.range)
    return np.stack([membership_values(mf, xa) for mf in variable.sets], axis=-1)


def leaves_zero(variable: Variable, x: ArrayLike, zero: str = ZERO_SET) -> NDArray[np.bool_]:
    r"""Whether ``x`` has left the zero set: :math:`\mu_{ZO}(x) < \max_{k \ne ZO} \mu_k(x)`."""
    xa = np.clip(np.asarray(x, dtype=np.float64), *variable.range)
    k = variable.index(zero) - 1
    # The other sets' running maximum, one set at a time: the same values as the maximum
    # over :func:`memberships`' last axis without stacking every set (a 20,001 x 7 run's
    # errors: 2.4 ms against 14.0 ms).
    top = np.full(xa.shape, -np.inf)
    for i, mf in enumerate(variable.sets):
        if i != k:
            np.maximum(top, membership_values(mf, xa), out=top)
    out: NDArray[np.bool_] = membership_values(variable.sets[k], xa) < top
    return out


def rule_firing(system: FuzzySystem, x: ArrayLike) -> NDArray[np.float64]:
    """Firing strength of every rule, shape ``x.shape[:-1] + (n_rules,)``.

    Parameters
    ----------
    system : FuzzySystem
    x : array_like, shape (..., n_inputs)
        Inputs already on the universes (saturated to the ranges here).
    """
    xa = np.asarray(x, dtype=np.float64)
    if xa.shape[-1] != len(system.inputs):
        raise InputError(f"rule_firing: last axis must be {len(system.inputs)} inputs")
    mu = [memberships(v, xa[..., i]) for i, v in enumerate(system.inputs)]
    return np.stack([_fire(system, rule, mu) for rule in system.rules], axis=-1)


def _fire(system: FuzzySystem, rule: Rule, mu: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """One rule's antecedent degree from the inputs' memberships ``mu[i][..., set]``."""
    is_and = rule.connection == "and"
    w: NDArray[np.float64] | None = None
    for i, a in enumerate(rule.antecedent):
        if a == 0:
            continue  # "any": neutral for AND and for OR
        m = mu[i][..., abs(a) - 1]
        m = 1.0 - m if a < 0 else m
        if w is None:
            w = m
        elif is_and:
            w = w * m if system.and_method == "prod" else np.minimum(w, m)
        else:
            w = w + m - w * m if system.or_method == "probor" else np.maximum(w, m)
    shape = mu[0].shape[:-1]
    neutral = np.ones(shape) if is_and else np.zeros(shape)
    return rule.weight * (neutral if w is None else w)


def rule_matrix(system: FuzzySystem, firing: ArrayLike) -> NDArray[np.float64]:
    """Per-rule totals ``firing[..., r]`` laid out by antecedent: rows |e| sets, cols |de| sets.

    A rule whose antecedent is "any" or NOT on an input has no cell and is left out.
    """
    f = np.asarray(firing, dtype=np.float64)
    n_e, n_de = (len(v.sets) for v in system.inputs[:2])
    out = np.zeros((*f.shape[:-1], n_e, n_de))
    for r, rule in enumerate(system.rules):
        a, b = rule.antecedent[:2]
        if a > 0 and b > 0:
            out[..., a - 1, b - 1] += f[..., r]
    return out


@dataclass(frozen=True)
class Activity:
    """How a run used the scheduler's inputs and rules, per joint.

    Attributes
    ----------
    n_ticks : int
        Ticks judged.
    e_leaves_zero, de_leaves_zero : ndarray (n_joints,)
        Share of ticks in which |e|, |de| left ZO (module docstring), in [0, 1].
    firing : dict of str to ndarray (n_joints, n_e_sets, n_de_sets)
        By output name (``"dkp"``, ``"dkd"``): each rule's firing strength summed over the
        ticks (:func:`rule_matrix` layout); divide by ``n_ticks`` for the mean per tick.
    set_labels : tuple of tuple of str
        The |e| and the |de| sets' names (the matrices' row and column labels).
    consequents : dict of str to list of list of str
        By output: the set each cell's rule concludes ("" for no rule), Tables III/IV.
    """

    n_ticks: int
    e_leaves_zero: NDArray[np.float64]
    de_leaves_zero: NDArray[np.float64]
    firing: dict[str, NDArray[np.float64]]
    set_labels: tuple[tuple[str, ...], tuple[str, ...]]
    consequents: dict[str, list[list[str]]]


def activity(
    systems: dict[str, FuzzySystem],
    abs_e_rad: ArrayLike,
    abs_de_rad_s: ArrayLike,
    e_scale_rad: ArrayLike,
    de_scale_rad_s: ArrayLike,
) -> Activity:
    """The :class:`Activity` of scheduler inputs ``(n_ticks, n_joints)`` under given scales.

    ``systems`` maps output names to the rule bases (their first input is |e|, the second
    |de|); the ZO test uses the first system's input sets.
    """
    first = next(iter(systems.values()))
    e_var, de_var = first.inputs[0], first.inputs[1]
    x_e = universe_inputs(abs_e_rad, e_scale_rad, e_var.range)
    x_de = universe_inputs(abs_de_rad_s, de_scale_rad_s, de_var.range)
    firing = {}
    for name, system in systems.items():
        xs = np.stack(
            [
                universe_inputs(abs_e_rad, e_scale_rad, system.inputs[0].range),
                universe_inputs(abs_de_rad_s, de_scale_rad_s, system.inputs[1].range),
            ],
            axis=-1,
        )
        firing[name] = rule_matrix(system, rule_firing(system, xs).sum(axis=0))
    return Activity(
        n_ticks=int(x_e.shape[0]),
        e_leaves_zero=np.mean(leaves_zero(e_var, x_e), axis=0),
        de_leaves_zero=np.mean(leaves_zero(de_var, x_de), axis=0),
        firing=firing,
        set_labels=(tuple(mf.name for mf in e_var.sets), tuple(mf.name for mf in de_var.sets)),
        consequents={name: _consequents(s) for name, s in systems.items()},
    )


def _consequents(system: FuzzySystem) -> list[list[str]]:
    """The output set each (|e| set, |de| set) cell's rule concludes, "" where none."""
    n_e, n_de = (len(v.sets) for v in system.inputs[:2])
    out = [["" for _ in range(n_de)] for _ in range(n_e)]
    sets = system.outputs[0].sets
    for rule in system.rules:
        (a, b), c = rule.antecedent[:2], rule.consequent[0]
        if a > 0 and b > 0 and c > 0:
            out[a - 1][b - 1] = sets[c - 1].name
    return out
