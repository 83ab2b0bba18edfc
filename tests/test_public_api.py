"""What every curated package API promises (issue 20): a name outside it is a plain
``AttributeError``, and ``import *`` gives exactly ``__all__``. The packages' own curated lists
are tested beside them (``tests/irl/test_public_api.py``, ``tests/transfer/test_public_api.py``)."""

from __future__ import annotations

import importlib

import pytest

CURATED = ("frugalrl.irl", "frugalrl.transfer")


@pytest.mark.parametrize("package", CURATED)
def test_unknown_name_is_an_attribute_error(package: str) -> None:
    module = importlib.import_module(package)
    with pytest.raises(AttributeError, match="no_such_name"):
        module.no_such_name  # noqa: B018


@pytest.mark.parametrize("package", CURATED)
def test_star_import_gives_only_all(package: str) -> None:
    space: dict[str, object] = {}
    exec(f"from {package} import *", space)
    assert set(space) - {"__builtins__"} == set(importlib.import_module(package).__all__)
