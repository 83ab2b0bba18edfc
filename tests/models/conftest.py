"""Fixtures for the model tests: small synthetic domains with known linear dynamics, and
tiny training configs so the whole suite stays fast (shared with the transfer tests, in
``tests/_domains.py``)."""

from __future__ import annotations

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
    "TINY_TRANSITION",
    "LinearDomains",
    "domains",
    "one_torch_thread",
    "random_triplets",
    "source",
    "target",
    "tiny_transition",
]
