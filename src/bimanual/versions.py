"""The software a result was computed with, for reports and run summaries."""

from __future__ import annotations

import platform
from functools import cache
from importlib.metadata import PackageNotFoundError, version

from bimanual import __version__

#: The libraries whose versions can change a number in a report.
_LIBRARIES = ("numpy", "scipy", "numba", "llvmlite")


def software_versions() -> dict[str, str]:
    """``bimanual``, Python, the platform and each numerical library's version."""
    return dict(_versions())  # a copy: callers may add to it


@cache
def _versions() -> dict[str, str]:
    """Looked up once per process: every run's summary carries them, and a lookup in the
    installed packages' metadata costs ~2 ms."""
    out = {"bimanual": __version__, "python": platform.python_version()}
    for name in _LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:  # not installed: say so rather than fail a report
            out[name] = "not installed"
    out["platform"] = platform.platform()
    return out
