"""Experiment runner (SPEC §9): units on a serial, local-pool or Ray backend, crash-safe storage
with resume, and the outputs of each run.

The runner itself (:mod:`frugalrl.runner.core`, which registers every experiment) is imported on
first use, so the output-folder lock of :mod:`frugalrl.runner.store` is cheap to import from the
other commands.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from frugalrl.runner.store import RunStore, UnitFileWarning

if TYPE_CHECKING:
    from frugalrl.runner.core import Backend, RunSummary, run_experiment, run_unit_by_name

__all__ = [
    "Backend",
    "RunStore",
    "RunSummary",
    "UnitFileWarning",
    "run_experiment",
    "run_unit_by_name",
]

_CORE = frozenset({"Backend", "RunSummary", "run_experiment", "run_unit_by_name"})


def __getattr__(name: str) -> Any:
    """The names of :mod:`frugalrl.runner.core`, imported on first use."""
    if name in _CORE:
        from frugalrl.runner import core

        return getattr(core, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
