"""Experiments (SPEC §7): each thesis figure as one command, ``frugalrl run NAME``.

Importing this package registers the built-in experiments; :func:`list_experiments` and
:func:`get_experiment` look them up. See :mod:`frugalrl.experiments.base` for what an experiment
is and :mod:`frugalrl.runner` for how it runs.
"""

from frugalrl.experiments import control_budget as _control_budget  # noqa: F401
from frugalrl.experiments import irl_baselines as _irl_baselines  # noqa: F401
from frugalrl.experiments import irl_landscape as _irl_landscape  # noqa: F401
from frugalrl.experiments import irl_mountaincar as _irl_mountaincar  # noqa: F401
from frugalrl.experiments import irl_pitch as _irl_pitch  # noqa: F401
from frugalrl.experiments import irl_sample_efficiency as _irl_sample_efficiency  # noqa: F401
from frugalrl.experiments import irl_vs_real as _irl_vs_real  # noqa: F401
from frugalrl.experiments import lqg_basics as _lqg_basics  # noqa: F401
from frugalrl.experiments import selftest as _selftest  # noqa: F401
from frugalrl.experiments import transfer_control as _transfer_control  # noqa: F401
from frugalrl.experiments import transfer_mappings as _transfer_mappings  # noqa: F401
from frugalrl.experiments import transfer_physics_shift as _transfer_physics  # noqa: F401
from frugalrl.experiments import transfer_prediction as _transfer_prediction  # noqa: F401
from frugalrl.experiments import transfer_synthetic_budget as _transfer_synthetic  # noqa: F401
from frugalrl.experiments import transfer_target_budget as _transfer_target  # noqa: F401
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
