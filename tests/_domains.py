"""Small synthetic domains with known linear dynamics, tiny training configs and the fixtures
built on them, shared by the model tests and the transfer tests (``tests/models/conftest.py``
and ``tests/transfer/conftest.py`` import the fixtures; test modules import the helpers)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import torch

from frugalrl.data.types import Triplets
from frugalrl.models import TrainSettings, TransitionModelConfig

__all__ = [
    "TINY_TRANSITION",
    "LinearDomains",
    "domains",
    "one_torch_thread",
    "random_triplets",
    "source",
    "target",
    "tiny_transition",
]


class LinearDomains:
    """Target dynamics ``s' = A s + B a`` on U[-1, 1] states and actions, and a source domain
    that is a known linear change of variables of it (``s_S = P s``, ``a_S = c a``)."""

    A = np.array([[0.9, 0.2], [-0.1, 0.8]])
    B = np.array([[0.1], [0.3]])
    P = np.array([[0.6, -0.5], [0.4, 0.7]])
    c = -0.8

    def target(self, n: int, rng: np.random.Generator) -> Triplets:
        s = rng.uniform(-1, 1, (n, 2))
        a = rng.uniform(-1, 1, (n, 1))
        return Triplets(s, a, s @ self.A.T + a @ self.B.T)

    def source(self, n: int, rng: np.random.Generator) -> Triplets:
        tr = self.target(n, rng)
        return Triplets(tr.obs @ self.P.T, self.c * tr.acts, tr.next_obs @ self.P.T)

    def residual(self, tr: Triplets) -> np.ndarray:
        """Per-row squared error of ``s'`` against the true target dynamics."""
        pred = tr.obs @ self.A.T + tr.acts @ self.B.T
        out: np.ndarray = np.sum((pred - tr.next_obs) ** 2, axis=1)
        return out


def random_triplets(n: int, obs_dim: int, act_dim: int, rng: np.random.Generator) -> Triplets:
    return Triplets(
        rng.uniform(-1, 1, (n, obs_dim)),
        rng.uniform(-1, 1, (n, act_dim)),
        rng.uniform(-1, 1, (n, obs_dim)),
    )


TINY_TRANSITION = TransitionModelConfig(train=TrainSettings(lr=0.003, batch_size=50, epochs=3))


@pytest.fixture(autouse=True, name="_one_torch_thread")
def one_torch_thread() -> Iterator[None]:
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture
def tiny_transition() -> TransitionModelConfig:
    return TINY_TRANSITION


@pytest.fixture
def domains() -> LinearDomains:
    return LinearDomains()


@pytest.fixture
def source(rng: np.random.Generator) -> Triplets:
    return random_triplets(120, 3, 1, rng)


@pytest.fixture
def target(rng: np.random.Generator) -> Triplets:
    return random_triplets(40, 2, 1, rng)
