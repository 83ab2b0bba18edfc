"""Behavioural cloning: supervised regression of the expert's actions on its states (thesis §3.2.1).

The simplest imitation baseline uses no environment samples at all. For a linear-Gaussian policy
``a = W x(s) + ε``, ``ε ~ N(0, diag(σ²))`` with state features ``x`` (``s``, ``[s; 1]``, or any
features, e.g. Mountain Car's normalized ``[p, v, 1]``), the maximum-likelihood fit is ordinary
least squares (optionally ridge-regularized; Pomerleau 1991 for BC, Bain & Sammut 1995):

    Ŵ = argmin_W Σ_i ‖a_i - W x(s_i)‖² + λ‖W‖²  = (XᵀX + λI)⁻¹ XᵀA,
    σ̂_j² = Σ_i (a_ij - Ŵ_j x(s_i))² / (n - d_x).

:func:`behavioural_cloning` returns the fit as a :class:`BCPolicy` that converts to the forward
learner's :class:`~frugalrl.rl.LinearGaussianPolicy`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import EmptyDataError, IllConditionedError, ParameterError, ShapeError
from frugalrl.rl.policies import LinearGaussianPolicy

__all__ = ["BCPolicy", "behavioural_cloning"]


def _rows(name: str, x: ArrayLike) -> FloatArray:
    a = as_float_array(name, x, ndim=(1, 2))
    return a.reshape(-1, 1) if a.ndim == 1 else a


@dataclass(frozen=True, eq=False)
class BCPolicy:
    """A behavioural-cloning fit ``a ~ N(W x(s), diag(σ²))``."""

    weights: FloatArray
    """(d_a, d_x) weights ``W`` (for ``x(s) = [s; 1]`` the last column is the offset)."""
    std: FloatArray
    """(d_a,) residual standard deviation ``σ̂`` (the expert's action noise)."""
    features: Callable[[FloatArray], Any] | None = None
    """State features ``x``: (n, d_s) → (n, d_x); None is the identity."""
    offset: bool = False
    """Whether a constant column was appended to ``x(s)``."""

    def state_features(self, states: ArrayLike) -> FloatArray:
        """``x(s)`` (n, d_x) as used by the fit."""
        s = _rows("states", states)
        x = s if self.features is None else _rows("features(states)", self.features(s))
        return np.hstack([x, np.ones((x.shape[0], 1))]) if self.offset else x

    def __call__(self, states: ArrayLike) -> FloatArray:
        """Mean actions (n, d_a)."""
        return self.state_features(states) @ self.weights.T

    @property
    def gain(self) -> FloatArray:
        """Weights without the offset column: the gain on the state features."""
        return self.weights[:, :-1] if self.offset else self.weights

    def to_policy(self) -> LinearGaussianPolicy:
        """The same policy as a :class:`~frugalrl.rl.LinearGaussianPolicy` (fixed std)."""
        d_a, d_x = self.weights.shape
        return LinearGaussianPolicy(
            d_x,
            d_a,
            params=self.weights.reshape(-1),
            std=np.maximum(self.std, 1e-12),
            features=None if self.features is None and not self.offset else self.state_features,
        )


def behavioural_cloning(
    states: ArrayLike,
    actions: ArrayLike,
    *,
    features: Callable[[FloatArray], Any] | None = None,
    offset: bool = False,
    ridge: float = 0.0,
) -> BCPolicy:
    """Least-squares behavioural cloning of a linear-Gaussian policy (module docstring).

    Args:
        states: (n, d_s) demonstrated states (1-D: one column).
        actions: (n, d_a) expert actions.
        features: state features ``x(s)``; the identity when omitted.
        offset: append a constant to ``x(s)`` (an affine policy).
        ridge: ``λ ≥ 0`` of the ridge penalty (not applied to the offset).

    Raises:
        EmptyDataError, ShapeError, NonFiniteError: bad demonstrations.
        IllConditionedError: the features have rank < d_x and ``ridge`` is 0.
    """
    s = _rows("states", states)
    a = _rows("actions", actions)
    if s.shape[0] == 0:
        raise EmptyDataError("behavioural_cloning needs at least one demonstrated state")
    if a.shape[0] != s.shape[0]:
        raise ShapeError(f"actions has {a.shape[0]} rows but states has {s.shape[0]}")
    lam = float(ridge)
    if not (np.isfinite(lam) and lam >= 0):
        raise ParameterError(f"ridge must be a finite number >= 0, got {ridge!r}")
    fit = BCPolicy(np.zeros((a.shape[1], 1)), np.ones(a.shape[1]), features, offset)
    X = fit.state_features(s)
    n, d = X.shape
    if lam == 0:
        rank = int(np.linalg.matrix_rank(X))
        if rank < d:
            raise IllConditionedError(
                f"the demonstrations' features have rank {rank} < {d}: the fit is not unique; "
                "add demonstrations in more varied states or pass ridge > 0"
            )
        W, *_ = np.linalg.lstsq(X, a, rcond=None)
    else:
        pen = lam * np.eye(d)
        if offset:
            pen[-1, -1] = 0.0
        W = np.linalg.solve(X.T @ X + pen, X.T @ a)
    resid = a - X @ W
    dof = max(n - d, 1)
    std = np.sqrt(np.sum(resid * resid, axis=0) / dof)
    return BCPolicy(np.ascontiguousarray(W.T), np.asarray(std), features, offset)
