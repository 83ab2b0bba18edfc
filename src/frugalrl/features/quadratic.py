"""Quadratic basis functions (SPEC §3): the Q-features ``ψ`` of the LQG experiments (§3.4.3)."""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import ShapeError

__all__ = ["quadratic_feature_dim", "quadratic_features"]


def quadratic_feature_dim(d: int, *, linear: bool = False, constant: bool = False) -> int:
    """Number of columns :func:`quadratic_features` returns for ``d`` input columns."""
    return d * (d + 1) // 2 + (d if linear else 0) + (1 if constant else 0)


def quadratic_features(*parts: Any, linear: bool = False, constant: bool = False) -> FloatArray:
    """Batched quadratic basis of ``y = [parts...]`` (columns concatenated), shape (n, D).

    Column order: squares ``y_i²`` (i = 0..d-1), cross terms ``y_i y_j`` for i < j in row-major
    order, then (optionally) the linear terms ``y_i`` and a constant 1. For the scalar LQG,
    ``quadratic_features(s, a)`` is exactly ``ψ = [s², a², s·a]`` (thesis §3.4.3.1). This is the
    ordering of :meth:`frugalrl.envs.QuadraticForm.feature_coefficients`.
    """
    if not parts:
        raise ShapeError("quadratic_features needs at least one input array")
    cols = [as_float_array(f"part {i}", p, ndim=(1, 2)) for i, p in enumerate(parts)]
    cols = [c.reshape(-1, 1) if c.ndim == 1 else c for c in cols]
    if len({c.shape[0] for c in cols}) > 1:
        raise ShapeError(f"inputs have different numbers of rows: {[c.shape for c in cols]}")
    y = np.hstack(cols)
    d = y.shape[1]
    iu, ju = np.triu_indices(d, k=1)
    out = [y * y, y[:, iu] * y[:, ju]]
    if linear:
        out.append(y)
    if constant:
        out.append(np.ones((y.shape[0], 1)))
    return np.hstack(out)
