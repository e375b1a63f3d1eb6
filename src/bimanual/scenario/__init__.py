"""The scenario: the file that says what a run is, checked, merged and turned into objects.

- :mod:`~bimanual.scenario.tables`: the file's tables, their keys (units in the names), types
  and bounds, and their one-line errors.
- :mod:`~bimanual.scenario.loading`: reading a file (with the chain of files it ``extends``)
  into a :class:`~bimanual.scenario.loading.Scenario`, the objects a run is built from.
- :mod:`~bimanual.scenario.overrides`: the default file and ``KEY=VALUE`` overrides.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from bimanual.scenario.loading import (
        Scenario,
        load_scenario,
        merged,
        resolve_file,
        scenario_from_mapping,
    )

__all__ = ["Scenario", "load_scenario", "merged", "resolve_file", "scenario_from_mapping"]


def __getattr__(name: str) -> Any:
    """The loading names, imported on first use: :mod:`~bimanual.scenario.loading` imports
    the controllers, the operators and the arm's kernels, which a command line that only
    parses its options (``bimanual --help``, ``scenario list``) must not pay for."""
    if name in __all__:
        from bimanual.scenario import loading

        return getattr(loading, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
