"""Experiments (SPEC §7): each thesis figure as one command, ``frugalrl run NAME``.

Importing this package registers the built-in experiments; :func:`list_experiments` and
:func:`get_experiment` look them up. See :mod:`frugalrl.experiments.base` for what an experiment
is and :mod:`frugalrl.runner` for how it runs.
"""

from frugalrl.experiments import lqg_basics as _lqg_basics  # noqa: F401
from frugalrl.experiments import selftest as _selftest  # noqa: F401
from frugalrl.experiments.base import (
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    get_experiment,
    list_experiments,
    register,
)
from frugalrl.experiments.config import config_hash, config_to_dict, resolve_config

__all__ = [
    "Experiment",
    "Outcome",
    "Unit",
    "UnitContext",
    "UnitResult",
    "config_hash",
    "config_to_dict",
    "get_experiment",
    "list_experiments",
    "register",
    "resolve_config",
]
