"""The compile-mode audit: every kernel the runs reach, compiled in a fresh process, with its flags.

numba shows the flags a function was compiled with (its runtime mode) only when it compiles
it; a load from the disk cache shows none. So the audit compiles: in a process of its own,
with an empty cache, it runs every controller, both servos and both IK modes for a few ticks
(and the MuJoCo backend's step of the same controller, which needs no MuJoCo to compile) and
records each compiled function, its runtime mode and its return type.

It runs into the suite's own cache when that is empty (a fresh clone, CI: the suite's first
compilation, ``tests/conftest.py`` runs it first), otherwise into an empty folder of its own at
``NUMBA_OPT=0``: LLVM's optimisation level changes the machine code, not the typing nor the
runtime mode the audit reads, and halves the compile time; that code is thrown away.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
PAPER = HERE.parent / "configs" / "paper.toml"

#: What the audit compiles: every controller, both servos, both IK modes.
RUNS: tuple[dict[str, Any], ...] = (
    {"controller.name": "pd-ff"},
    {"controller.name": "fuzzy-pd-ff"},
    # the baselines: every torque structure's model terms and each law's own kernels
    {"controller.name": "computed-torque"},
    {"controller.name": "slotine-li"},
    {"controller.name": "sliding-mode"},
    {"controller.name": "impedance"},
    {"controller.name": "grasp-impedance"},
    {"controller.name": "fuzzy-grasp"},
    {"controller.name": "gain-schedule"},
    {"follower.servo": "implicit"},
    {"leader.ik": "clik"},
)

_SCRIPT = """
import json, sys
from numba.core import compiler
seen = []
_compile_extra = compiler.compile_extra


def recording(typingctx, targetctx, func, args, return_type, flags, locals, **kw):
    cres = _compile_extra(typingctx, targetctx, func, args, return_type, flags, locals, **kw)
    seen.append((func, flags.nrt, cres.signature.return_type))
    return cres


compiler.compile_extra = recording
import numpy as np
from bimanual.robot import icub_arm
from bimanual.scenario import load_scenario
from bimanual.sim.run import simulate
from jit_audit import RUNS, dispatchers, holds_array

paper = load_scenario(sys.argv[1])
for overrides in RUNS:
    run = paper.with_overrides({"time.duration_s": 0.005, **overrides})
    simulate(run)
    # the MuJoCo backend's step of the same controller (no mujoco needed to compile it)
    from bimanual.backends.mujoco.controllers import EngineController
    control = EngineController(run)
    st = control.state
    x = st.hand_l.copy()
    control.torque(x, x, st.q_f.copy(), st.dq_f.copy(), np.zeros(3), st.hand_l.copy())
try:  # the MuJoCo backend's compiled loop (the [mujoco] extra, installed in CI)
    import mujoco  # noqa: F401
except ImportError:
    pass
else:
    from bimanual.backends.mujoco import load_engine_config, simulate_engine
    simulate_engine(paper.with_overrides({"time.duration_s": 0.005}), load_engine_config())
arm = icub_arm("right")
q = 0.5 * (arm.q_min + arm.q_max)
for call in (arm.fk, arm.jacobian, arm.mass_matrix, arm.gravity):
    call(q)
options = {d.py_func: (name, d.targetoptions) for name, d in dispatchers().items()}
inherited, returning = set(), set()
for func, nrt, ret in seen:
    if not (func.__module__ or "").startswith("bimanual."):
        continue  # numba's own implementations (min, max, int...) take the caller's mode
    name, opts = options.get(func, (f"{func.__module__}.{func.__qualname__}", {}))
    if not nrt and "_nrt" not in opts:
        inherited.add(name)
    if not nrt and opts.get("inline") != "always" and holds_array(ret):
        returning.add(name)
print(json.dumps({"compiled": len(seen), "inherited": sorted(inherited),
                  "returning": sorted(returning)}))
"""


def dispatchers() -> dict[str, Any]:
    """Every compiled function defined at module level in the package, by qualified name."""
    import importlib
    import pkgutil

    from numba.core.registry import CPUDispatcher

    import bimanual

    found: dict[str, Any] = {}
    for info in pkgutil.walk_packages(bimanual.__path__, "bimanual."):
        module = importlib.import_module(info.name)
        for value in vars(module).values():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == info.name:
                found[f"{info.name}.{value.py_func.__name__}"] = value
    return found


def holds_array(t: Any) -> bool:
    """Whether numba type ``t`` is an array or a tuple holding one."""
    from numba.core import types

    if isinstance(t, types.Array):
        return True
    return isinstance(t, types.BaseTuple) and any(holds_array(x) for x in t.types)


def run(cache: Path, opt: str | None = None) -> dict[str, Any]:
    """Audit every run of :data:`RUNS` in one fresh process compiling into ``cache``.

    ``opt`` sets ``NUMBA_OPT``. Returns the record: functions compiled, those compiled in an
    inherited mode or returning an array without the runtime, and the process's error
    output if it failed (``errors``, empty when it did not).
    """
    path = os.pathsep.join([str(HERE), *filter(None, [os.environ.get("PYTHONPATH")])])
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": path}
    if opt is not None:
        env["NUMBA_OPT"] = opt
    out = subprocess.run(
        [sys.executable, "-c", _SCRIPT, str(PAPER)], env=env, capture_output=True, text=True
    )
    if out.returncode != 0:
        return {"compiled": 0, "inherited": [], "returning": [], "errors": [out.stderr[-2000:]]}
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "errors": []}
