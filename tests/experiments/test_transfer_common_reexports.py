"""The dataset cache, time to goal and the protocol tables live in the library
(:mod:`frugalrl.data.cache`, :mod:`frugalrl.evaluation.goal`, :mod:`frugalrl.evaluation.protocol`);
``frugalrl.experiments.transfer_common`` re-exports the very same objects under the old names."""

from __future__ import annotations

from types import ModuleType

import pytest

import frugalrl.data
import frugalrl.data.cache
import frugalrl.evaluation
import frugalrl.evaluation.goal
import frugalrl.evaluation.protocol
import frugalrl.models
import frugalrl.models.actions
from frugalrl.experiments import transfer_common

MOVED: dict[ModuleType, tuple[str, ...]] = {
    frugalrl.data.cache: (
        "CACHE_ENV_VAR",
        "DATASET_CACHE_VERSION",
        "CacheWarning",
        "cache_dir",
        "cache_path",
        "exploration_triplets",
    ),
    frugalrl.evaluation.goal: ("TimeToGoal", "evaluate_time_to_goal", "time_to_goal"),
    frugalrl.evaluation.protocol: (
        "PROTOCOL_HEADER",
        "error_summary",
        "protocol_table",
        "transfer_verdict",
    ),
}


@pytest.mark.parametrize("module", list(MOVED), ids=lambda m: m.__name__)
def test_old_names_are_the_library_objects(module: ModuleType) -> None:
    for name in MOVED[module]:
        assert getattr(transfer_common, name) is getattr(module, name), name
        assert name in transfer_common.__all__


def test_packages_export_the_moved_names() -> None:
    for name in ("exploration_triplets", "cache_dir", "CacheWarning", "encode_discrete_actions"):
        assert name in frugalrl.data.__all__
    for name in ("TimeToGoal", "evaluate_time_to_goal", "error_summary", "transfer_verdict"):
        assert name in frugalrl.evaluation.__all__
    for name in frugalrl.models.actions.__all__:
        assert getattr(frugalrl.models.actions, name) is getattr(frugalrl.data.actions, name)
    assert frugalrl.models.encode_discrete_actions is frugalrl.data.encode_discrete_actions
