"""Experiment runner (SPEC §9): units on a serial, local-pool or Ray backend, crash-safe storage
with resume, and the outputs of each run."""

from frugalrl.runner.core import Backend, RunSummary, run_experiment, run_unit_by_name
from frugalrl.runner.store import RunStore, UnitFileWarning

__all__ = [
    "Backend",
    "RunStore",
    "RunSummary",
    "UnitFileWarning",
    "run_experiment",
    "run_unit_by_name",
]
