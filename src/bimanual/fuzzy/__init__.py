"""Mamdani fuzzy inference for a 1 kHz loop, the paper's gain scheduler and MATLAB ``.fis`` I/O.

Build a :class:`FuzzySystem` in Python or read one with :func:`read_fis`; ``evaluate`` runs a
batch in one compiled call, and :meth:`FuzzySystem.compile` gives the record that njit code
evaluates with :func:`evaluate_into` / :func:`evaluate_output`.
"""

from bimanual.fuzzy.fis_io import read_fis, resolve_fis, shipped_fis, write_fis
from bimanual.fuzzy.inference import (
    CompiledFIS,
    evaluate_batch,
    evaluate_into,
    evaluate_output,
    fuzzify_pair,
    infer_output,
)
from bimanual.fuzzy.membership import MembershipFunction
from bimanual.fuzzy.system import FuzzySystem, Rule, Variable

__all__ = [
    "CompiledFIS",
    "FuzzySystem",
    "MembershipFunction",
    "Rule",
    "Variable",
    "evaluate_batch",
    "evaluate_into",
    "evaluate_output",
    "fuzzify_pair",
    "infer_output",
    "read_fis",
    "resolve_fis",
    "shipped_fis",
    "write_fis",
]
