"""Fixtures for the transfer tests: small synthetic domains with known linear dynamics
(shared with the model tests, in ``tests/_domains.py``), and tiny training configs so the whole
suite stays fast."""

from __future__ import annotations

import pytest

from frugalrl.models import TrainSettings
from frugalrl.transfer import GAANConfig

from .._domains import (
    TINY_TRANSITION,
    LinearDomains,
    domains,
    one_torch_thread,
    random_triplets,
    source,
    target,
    tiny_transition,
)

__all__ = [
    "TINY",
    "TINY_TRANSITION",
    "LinearDomains",
    "domains",
    "one_torch_thread",
    "random_triplets",
    "source",
    "target",
    "tiny",
    "tiny_transition",
]

TINY = GAANConfig(
    transition=TINY_TRANSITION,
    discriminator_pretrain=TrainSettings(lr=0.00256, batch_size=64, epochs=2),
    discriminator_adversarial=TrainSettings(lr=0.00256, batch_size=64, epochs=2),
    autoencoder=TrainSettings(lr=0.00256, batch_size=64, epochs=2),
    adversarial_iterations=2,
)


@pytest.fixture
def tiny() -> GAANConfig:
    return TINY
