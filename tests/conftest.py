"""Shared pytest fixtures."""

from __future__ import annotations

import os
from collections.abc import Iterator

import numpy as np
import pytest

# Small models on a 2-core machine: one intra-op thread avoids heavy oversubscription.
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh, fixed-seed generator for each test."""
    return np.random.default_rng(12345)


@pytest.fixture(autouse=True, scope="session")
def _dataset_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Generated datasets go to a temporary cache, never to the user's ~/.cache."""
    os.environ["FRUGALRL_CACHE"] = str(tmp_path_factory.mktemp("frugalrl-cache"))


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    """Close the figures a test left open (experiments' ``render`` returns open figures that
    the runner closes after saving; a test calling ``render`` directly does not)."""
    yield
    import sys

    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].close("all")
