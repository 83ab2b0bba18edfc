"""State-action features for finite action sets (SPEC §3): one block of state features per action.

``ψ(s, a) = e_a ⊗ φ(s)``: the ``|A| · k`` columns are zero except block ``a``, which holds the
``k`` state features ``φ(s)``. This is the usual basis of LSPI with discrete actions (thesis §2;
SPEC §4), e.g. for CartPole, whose action is stored as one column holding the index (see
:mod:`frugalrl.data.collect`). With it, ``Q(s, ·) = ωᵀ ψ(s, ·)`` has a separate linear model per
action, and ``argmax_a`` is a loop over ``|A|`` blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray
from frugalrl.errors import ParameterError, ShapeError
from frugalrl.features.base import Features, as_parts

__all__ = ["ActionBlockFeatures"]


@dataclass(frozen=True)
class ActionBlockFeatures:
    """``ψ(s, a) = e_a ⊗ φ(s)`` for actions ``a ∈ {0, …, n_actions-1}`` given as one column."""

    state_features: Features
    """The state features ``φ`` (called on ``s`` alone)."""
    n_actions: int
    """Number of actions ``|A|``."""

    def __post_init__(self) -> None:
        if not isinstance(self.state_features, Features):
            raise ParameterError(
                f"state_features must be a feature map, got {type(self.state_features).__name__}"
            )
        n = self.n_actions
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise ParameterError(f"n_actions must be an integer >= 1, got {n!r}")
        object.__setattr__(self, "n_actions", int(n))

    def out_dim(self, *part_dims: int) -> int:
        """``n_actions · φ.out_dim(d_s)`` for inputs of ``(d_s, 1)`` columns."""
        if len(part_dims) != 2 or part_dims[1] != 1:
            raise ShapeError(
                f"ActionBlockFeatures takes (obs, act) with a 1-column action, got dims {part_dims}"
            )
        return self.n_actions * self.state_features.out_dim(part_dims[0])

    def __call__(self, *parts: ArrayLike) -> FloatArray:
        """(n, n_actions · k) block features of ``(obs, act)``."""
        if len(parts) != 2:
            raise ShapeError(f"ActionBlockFeatures takes (obs, act), got {len(parts)} input(s)")
        obs, act = as_parts(*parts)
        if act.shape[1] != 1:
            raise ShapeError(f"actions must be one column of indices, got shape {act.shape}")
        a = act[:, 0]
        if not np.all((a == np.round(a)) & (a >= 0) & (a < self.n_actions)):
            raise ParameterError(
                f"actions must be integers in [0, {self.n_actions}), got values "
                f"{np.unique(a)[:10].tolist()}"
            )
        phi = self.state_features(obs)
        n, k = phi.shape
        out = np.zeros((n, self.n_actions, k))
        out[np.arange(n), a.astype(np.intp)] = phi
        return out.reshape(n, self.n_actions * k)
