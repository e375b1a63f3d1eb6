"""The two rules of :mod:`bimanual._jit` for compiled functions, checked on the whole package.

numba keys a function's compiled versions (in memory and in its disk cache) by argument
types, not by compiler flags. A function that inherits its caller's runtime mode therefore
runs in the mode of whichever caller compiled it first, and a runtime-free version that
returns an array to a caller with the runtime gets that array freed under it: heap
corruption (this happened, as ``malloc(): unaligned tcache chunk detected``, when the tick
compiled the mass-matrix helper before ``Arm.mass_matrix`` asked for it).
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path

import numpy as np
from numba.core import types
from numba.core.registry import CPUDispatcher

import bimanual
from bimanual.robot import icub_arm
from bimanual.sim.run import simulate
from bimanual.sim.scenario import load_scenario

PAPER = Path(__file__).resolve().parents[1] / "configs" / "paper.toml"


def _dispatchers() -> dict[str, CPUDispatcher]:
    """Every compiled function defined at module level in the package, by qualified name."""
    found: dict[str, CPUDispatcher] = {}
    for info in pkgutil.walk_packages(bimanual.__path__, "bimanual."):
        module = importlib.import_module(info.name)
        for value in vars(module).values():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == info.name:
                found[f"{info.name}.{value.py_func.__name__}"] = value
    return found


def _holds_array(t: types.Type) -> bool:
    if isinstance(t, types.Array):
        return True
    return isinstance(t, types.BaseTuple) and any(_holds_array(x) for x in t.types)


def test_every_compiled_function_states_its_runtime_mode() -> None:
    found = _dispatchers()
    assert len(found) > 80  # the walk reached the robot, IK, fuzzy, plant and tick kernels
    inherited = sorted(name for name, d in found.items() if "_nrt" not in d.targetoptions)
    assert not inherited, f"compiled functions that inherit their runtime mode: {inherited}"


def test_no_runtime_free_call_returns_an_array() -> None:
    # Compile (or load) what the package runs: both controllers, both servos, the arm's API.
    paper = load_scenario(PAPER)
    for overrides in (
        {"controller.name": "pd-ff"},
        {"controller.name": "fuzzy-pd-ff"},
        {"follower.servo": "implicit"},
        {"leader.ik": "clik"},
    ):
        simulate(paper.with_overrides({"time.duration_s": 0.005, **overrides}))
    arm = icub_arm("right")
    q = 0.5 * (arm.q_min + arm.q_max)
    for call in (arm.fk, arm.jacobian, arm.mass_matrix, arm.gravity):
        call(q)
    checked, offenders = 0, []
    for name, d in _dispatchers().items():
        inlined = d.targetoptions.get("inline") == "always"  # typed inside each caller
        if d.targetoptions.get("_nrt") is not False or inlined:
            continue
        for cres in d.overloads.values():
            checked += 1
            if _holds_array(cres.signature.return_type):
                offenders.append(f"{name}{cres.signature}")
    assert checked > 40
    assert not offenders, f"runtime-free functions returning arrays: {offenders}"


def test_the_arm_api_is_unchanged_after_the_tick_compiled_in_the_same_process() -> None:
    arm = icub_arm("right")
    rng = np.random.default_rng(3)
    qs = rng.uniform(arm.q_min, arm.q_max, size=(50, 7))
    before = [(arm.mass_matrix(q), arm.gravity(q)) for q in qs]
    simulate(load_scenario(PAPER).with_overrides({"time.duration_s": 0.005}))
    for _ in range(20):  # a freed result would be overwritten by later allocations
        for q, (m, g) in zip(qs, before, strict=True):
            np.testing.assert_array_equal(arm.mass_matrix(q), m)
            np.testing.assert_array_equal(arm.gravity(q), g)
