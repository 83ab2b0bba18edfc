"""Polynomial basis functions (SPEC §3): quadratic Q-features ``ψ`` of the LQG experiments (thesis
§3.4.3) and general monomials up to a degree.

- :class:`QuadraticFeatures`: the feature-map form of
  :func:`frugalrl.features.quadratic.quadratic_features` (for the scalar LQG, exactly
  ``ψ(s, a) = [s², a², sa]``, §3.4.3.1), whose column order matches
  :meth:`frugalrl.envs.QuadraticForm.feature_coefficients`.
- :class:`PolynomialFeatures`: all monomials of ``y = [parts...]`` of degree 1..``degree``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import lru_cache
from math import comb

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frugalrl._validation import FloatArray
from frugalrl.errors import ParameterError
from frugalrl.features.base import _check_dims, _with_constant, stack_parts
from frugalrl.features.quadratic import quadratic_feature_dim, quadratic_features

__all__ = [
    "MAX_FEATURES",
    "PolynomialFeatures",
    "QuadraticFeatures",
    "polynomial_feature_dim",
    "polynomial_features",
]

#: Largest number of polynomial features built before :class:`ParameterError` is raised.
MAX_FEATURES = 100_000


@dataclass(frozen=True)
class QuadraticFeatures:
    """Quadratic basis of ``y = [parts...]``: squares, cross terms ``y_i y_j`` (i < j, row-major),
    then optionally the linear terms and a constant (see :func:`quadratic_features`)."""

    linear: bool = False
    """Append the linear terms ``y_i``."""
    constant: bool = False
    """Append a constant column of ones."""

    def out_dim(self, *part_dims: int) -> int:
        """``D(D+1)/2`` (+D with ``linear``, +1 with ``constant``) for ``D = Σ d_i``."""
        return quadratic_feature_dim(
            _check_dims(part_dims), linear=self.linear, constant=self.constant
        )

    def __call__(self, *parts: ArrayLike) -> FloatArray:
        """(n, out_dim) quadratic features."""
        return quadratic_features(stack_parts(*parts), linear=self.linear, constant=self.constant)


def polynomial_feature_dim(d: int, degree: int, *, constant: bool = False) -> int:
    """Number of monomials of degree 1..``degree`` in ``d`` variables, ``C(d+degree, degree) - 1``
    (+1 with ``constant``)."""
    return comb(d + degree, degree) - 1 + int(constant)


@lru_cache(maxsize=64)
def _monomials(d: int, degree: int) -> tuple[NDArray[np.intp], ...]:
    """Per degree k, the (m_k, k) column indices of each monomial, lexicographic."""
    return tuple(
        np.array(list(itertools.combinations_with_replacement(range(d), k)), dtype=np.intp).reshape(
            -1, k
        )
        for k in range(1, degree + 1)
    )


def _check_degree(degree: int) -> int:
    if isinstance(degree, bool) or not isinstance(degree, int | np.integer) or degree < 1:
        raise ParameterError(f"degree must be an integer >= 1, got {degree!r}")
    return int(degree)


def polynomial_features(*parts: ArrayLike, degree: int, constant: bool = False) -> FloatArray:
    """All monomials of ``y = [parts...]`` of degree 1..``degree``, shape (n, D).

    Column order: by increasing degree; within a degree, the index tuples ``i_1 <= ... <= i_k`` of
    ``y_{i_1} ⋯ y_{i_k}`` in lexicographic order (``itertools.combinations_with_replacement``);
    then, with ``constant``, a column of ones. For two variables and degree 2:
    ``[y0, y1, y0², y0·y1, y1²]``.
    """
    k = _check_degree(degree)
    y = stack_parts(*parts)
    n_out = polynomial_feature_dim(y.shape[1], k, constant=constant)
    if n_out > MAX_FEATURES:
        raise ParameterError(
            f"degree {k} in {y.shape[1]} variables gives {n_out} features (> {MAX_FEATURES}); "
            "lower the degree or use fewer inputs"
        )
    blocks = [np.prod(y[:, idx], axis=2) for idx in _monomials(y.shape[1], k)]
    return _with_constant(np.hstack(blocks).astype(np.float64), constant)


@dataclass(frozen=True)
class PolynomialFeatures:
    """All monomials of ``y = [parts...]`` up to ``degree`` (order: see
    :func:`polynomial_features`)."""

    degree: int
    """Highest total degree (>= 1)."""
    constant: bool = False
    """Append a constant column of ones (the degree-0 monomial), last."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "degree", _check_degree(self.degree))

    def out_dim(self, *part_dims: int) -> int:
        """``C(D+degree, degree) - 1`` (+1 with ``constant``) for ``D = Σ d_i``."""
        return polynomial_feature_dim(_check_dims(part_dims), self.degree, constant=self.constant)

    def __call__(self, *parts: ArrayLike) -> FloatArray:
        """(n, out_dim) polynomial features."""
        return polynomial_features(*parts, degree=self.degree, constant=self.constant)
