"""``frugalrl.irl``'s curated API (issue 20): its ``__all__`` is the user path; the building
blocks it exported before resolve from their submodules, with a warning naming the submodule."""

from __future__ import annotations

import importlib
import inspect

import pytest

import frugalrl.irl as irl


def test_all_is_the_user_path() -> None:
    assert len(irl.__all__) == len(set(irl.__all__)) == 34
    assert not set(irl.__all__) & set(irl.MOVED_TO_SUBMODULES)
    for name in irl.__all__:
        obj = getattr(irl, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):  # not constants or type aliases
            assert obj.__module__.startswith("frugalrl."), (name, obj.__module__)


@pytest.mark.parametrize("name", sorted(irl.MOVED_TO_SUBMODULES))
def test_moved_names_resolve_to_the_submodule_object_with_a_warning(name: str) -> None:
    home = irl.MOVED_TO_SUBMODULES[name]
    with pytest.warns(DeprecationWarning, match=rf"frugalrl\.irl\.{name} .*{home}"):
        obj = getattr(irl, name)
    assert obj is getattr(importlib.import_module(home), name)
