"""``frugalrl.transfer``'s curated API (issue 20 item 4): its ``__all__`` is the mappings and
the source corrections; the learned-model names it exported before still resolve, with a
warning that names their home in ``frugalrl.models``."""

from __future__ import annotations

import subprocess
import sys

import pytest

import frugalrl.models as models
import frugalrl.transfer as transfer


def test_all_is_the_packages_own_subject() -> None:
    assert len(transfer.__all__) == len(set(transfer.__all__)) == 30
    assert not set(transfer.__all__) & transfer.MOVED_TO_MODELS
    for name in transfer.__all__:
        obj = getattr(transfer, name)
        home = getattr(obj, "__module__", "frugalrl.transfer")
        assert home.startswith("frugalrl.transfer"), (name, home)


@pytest.mark.parametrize("name", sorted(transfer.MOVED_TO_MODELS))
def test_moved_names_resolve_to_the_models_object_with_a_warning(name: str) -> None:
    assert name in models.__all__
    with pytest.warns(DeprecationWarning, match=rf"frugalrl\.transfer\.{name} .*frugalrl\.models"):
        obj = getattr(transfer, name)
    assert obj is getattr(models, name)


def test_importing_transfer_alone_registers_the_model_env() -> None:
    code = (
        "import gymnasium as gym; import frugalrl.transfer; "
        f"print({models.MODEL_ENV_ID!r} in gym.registry)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"
