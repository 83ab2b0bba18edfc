"""Batched basis functions ``(n, ·) → (n, d)`` (SPEC §3).

Feature maps are callables ``f(*parts) -> (n, d)`` with ``out_dim(*part_dims)`` (protocol
:class:`Features`): quadratic in ``[s; a]`` (scalar case exactly ``ψ = [s², a², sa]``, thesis
§3.4.3.1) with optional linear and constant terms, polynomial, Gaussian RBF grids, identity
(linear state features for policies), per-action blocks for discrete actions, concatenations and
checked user callables (e.g. learned or closed-form Q-functions used as reward features ``φ``,
§3.4.3). :func:`make_features` builds them by name for configuration files.
"""

from __future__ import annotations

from frugalrl.features.base import (
    CallableFeatures,
    ConcatFeatures,
    Features,
    LinearFeatures,
    as_parts,
    stack_parts,
)
from frugalrl.features.discrete import ActionBlockFeatures
from frugalrl.features.polynomial import (
    PolynomialFeatures,
    QuadraticFeatures,
    polynomial_feature_dim,
    polynomial_features,
)
from frugalrl.features.quadratic import quadratic_feature_dim, quadratic_features
from frugalrl.features.rbf import RBFFeatures, rbf_features
from frugalrl.features.registry import FEATURE_NAMES, make_features

__all__ = [
    "FEATURE_NAMES",
    "ActionBlockFeatures",
    "CallableFeatures",
    "ConcatFeatures",
    "Features",
    "LinearFeatures",
    "PolynomialFeatures",
    "QuadraticFeatures",
    "RBFFeatures",
    "as_parts",
    "make_features",
    "polynomial_feature_dim",
    "polynomial_features",
    "quadratic_feature_dim",
    "quadratic_features",
    "rbf_features",
    "stack_parts",
]
