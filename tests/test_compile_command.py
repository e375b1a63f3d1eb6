"""``bimanual compile``: the kernels ahead of time, for the reproduction or every command."""

from __future__ import annotations

import re
from typing import Any

from bimanual.control import controller_names
from bimanual.experiments.ahead import extra_jobs
from jit_audit import RUNS  # the audit's list of what the runs reach


def test_the_all_set_runs_what_the_compile_audit_says_the_runs_reach() -> None:
    """Every controller, servo and IK mode that the audit compiles is in the ``all`` set
    (the reproduction's set holds pd-ff, fuzzy-pd-ff and gain-schedule), and the MuJoCo
    loop when the extra is there."""
    jobs = extra_jobs(with_mujoco=True)
    overrides = [o for _, o, on_mujoco in jobs if not on_mujoco]
    reproduce = [{"controller.name": n} for n in ("pd-ff", "fuzzy-pd-ff", "gain-schedule")]
    for run in RUNS:
        assert run in overrides or run in reproduce, run
    named = {o["controller.name"] for o in overrides if "controller.name" in o}
    assert named | {"pd-ff", "fuzzy-pd-ff", "gain-schedule"} == set(controller_names())
    assert jobs[0][2] and not any(m for _, _, m in extra_jobs(with_mujoco=False))


def test_a_bad_process_count_is_one_line_and_exit_2(cli: Any) -> None:
    done = cli("compile", "--processes", "0")
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and "--processes" in done.stderr


def test_the_reproductions_kernels_are_compiled_then_only_loaded(cli: Any) -> None:
    """The second run finds every kernel of the first in numba's cache: 0 compiled."""
    first = cli("compile", "--processes", "1")
    assert first.returncode == 0, first.stderr
    second = cli("compile", "--processes", "1")
    assert second.returncode == 0, second.stderr
    line = re.search(r"compile --set reproduce: (\d+) kernels compiled", second.stdout)
    assert line is not None and int(line[1]) == 0, second.stdout
