"""Learner policy classes ``π_η`` and deterministic expert policies for sample-aware IRL (§3.4).

The inner problem of (3.55) maximizes over the parameters ``η`` of a differentiable deterministic
policy class. Any class following the small :class:`ParametricPolicy` protocol (``action`` and
``jacobian`` on a batch of states) can be used; the default is :class:`LinearPolicyClass`,
``π_η(s) = η x(s)`` with state features ``x`` (identity by default, ``[s, 1]`` with an offset;
§3.4.3.1 uses ``π_η(s) = η s``). A linear class lets the inner problem be solved in closed form
(:mod:`frugalrl.irl.inner`).

The expert ``π^E`` is any batched callable ``states (n, d_s) → actions (n, d_a)``; when only
demonstrations exist, :func:`fit_expert_policy` fits a :class:`LinearPolicy` by least squares on
the learner's state features.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import EmptyDataError, IllConditionedError, ParameterError, ShapeError

__all__ = [
    "ExpertPolicy",
    "LinearPolicy",
    "LinearPolicyClass",
    "ParametricPolicy",
    "StateFeatureFn",
    "fit_expert_policy",
]

ExpertPolicy = Callable[[FloatArray], Any]
"""A deterministic batched policy: states (n, d_s) → actions (n, d_a) (array-like)."""

StateFeatureFn = Callable[[FloatArray], Any]
"""Batched state features ``x``: states (n, d_s) → (n, d_x) (array-like)."""


@runtime_checkable
class ParametricPolicy(Protocol):
    """A deterministic policy class ``π_η`` differentiable in its parameters ``η`` (a flat vector).

    Implementations must be pure functions of ``(eta, states)``.
    """

    @property
    def n_params(self) -> int:
        """Number of parameters ``d_η``."""
        ...

    @property
    def action_dim(self) -> int:
        """Action dimension ``d_a``."""
        ...

    def action(self, eta: FloatArray, states: FloatArray) -> FloatArray:
        """Actions ``π_η(s)`` for states (n, d_s): (n, d_a)."""
        ...

    def jacobian(self, eta: FloatArray, states: FloatArray) -> FloatArray:
        """``∂π_η(s)/∂η`` for states (n, d_s): (n, d_a, d_η)."""
        ...


def _identity(states: FloatArray) -> FloatArray:
    return states


def _with_offset(states: FloatArray) -> FloatArray:
    return np.hstack([states, np.ones((states.shape[0], 1))])


@dataclass(frozen=True)
class LinearPolicyClass:
    """The linear class ``π_η(s) = η x(s)`` with ``η`` a (d_a, d_x) matrix, flattened row-major.

    Build the usual classes with :meth:`identity` (``x(s) = s``, or ``[s, 1]`` with
    ``offset=True``); pass ``features`` and ``feature_dim`` for any other state features.
    """

    action_dim: int
    """Action dimension ``d_a``."""
    feature_dim: int
    """Dimension ``d_x`` of the state features."""
    features: StateFeatureFn = _identity
    """Batched state features ``x``: (n, d_s) → (n, d_x)."""
    name: str = "custom"
    """Short description used in result summaries."""

    def __post_init__(self) -> None:
        if int(self.action_dim) < 1 or int(self.feature_dim) < 1:
            raise ParameterError(
                f"action_dim and feature_dim must be >= 1, got {self.action_dim}, "
                f"{self.feature_dim}"
            )
        if not callable(self.features):
            raise ParameterError("features must be a callable states (n, d_s) -> (n, d_x)")

    @classmethod
    def identity(
        cls, state_dim: int, action_dim: int, *, offset: bool = False
    ) -> LinearPolicyClass:
        """``π_η(s) = η s`` (§3.4.3.1), or ``π_η(s) = η [s; 1]`` with ``offset=True``."""
        if int(state_dim) < 1:
            raise ParameterError(f"state_dim must be >= 1, got {state_dim}")
        if offset:
            return cls(action_dim, state_dim + 1, _with_offset, name="linear+offset")
        return cls(action_dim, state_dim, _identity, name="linear")

    @property
    def n_params(self) -> int:
        """``d_η = d_a · d_x``."""
        return int(self.action_dim * self.feature_dim)

    def state_features(self, states: Any) -> FloatArray:
        """``x(s)`` for a batch of states, validated: (n, d_x)."""
        s = as_float_array("states", states, ndim=2)
        x = as_float_array("policy state features", self.features(s), ndim=(1, 2))
        x = x.reshape(-1, 1) if x.ndim == 1 else x
        if x.shape != (s.shape[0], self.feature_dim):
            raise ShapeError(
                f"the policy state features returned shape {x.shape}, expected "
                f"({s.shape[0]}, {self.feature_dim})"
            )
        return x

    def matrix(self, eta: Any) -> FloatArray:
        """``η`` as the (d_a, d_x) matrix."""
        e = as_float_array("eta", eta)
        if e.size != self.n_params:
            raise ShapeError(f"eta has {e.size} entries, expected {self.n_params}")
        return e.reshape(self.action_dim, self.feature_dim)

    def action(self, eta: FloatArray, states: FloatArray) -> FloatArray:
        """``π_η(s) = x(s) ηᵀ``: (n, d_a)."""
        return self.state_features(states) @ self.matrix(eta).T

    def jacobian(self, eta: FloatArray, states: FloatArray) -> FloatArray:
        """``∂π_η(s)_i/∂η_{ij} = x_j(s)``: (n, d_a, d_a·d_x), independent of ``η``."""
        x = self.state_features(states)
        eye = np.eye(self.action_dim)
        # J[n, i, (k, j)] = δ_ik x[n, j]
        J = np.einsum("ik,nj->nikj", eye, x).reshape(x.shape[0], self.action_dim, -1)
        return np.asarray(J, dtype=np.float64)


@dataclass(frozen=True)
class LinearPolicy:
    """A fixed member ``π_η`` of a :class:`LinearPolicyClass`; callable on a batch of states."""

    policy_class: LinearPolicyClass
    """The class the policy belongs to."""
    eta: FloatArray = field(default_factory=lambda: np.zeros(0))
    """Flat parameters ``η`` (d_a·d_x,), row-major over the (d_a, d_x) matrix."""

    def __post_init__(self) -> None:
        eta = self.policy_class.matrix(self.eta).reshape(-1).copy()
        eta.setflags(write=False)
        object.__setattr__(self, "eta", eta)

    def __call__(self, states: Any) -> FloatArray:
        """Actions for states (n, d_s): (n, d_a)."""
        return self.policy_class.action(self.eta, as_float_array("states", states, ndim=2))


def fit_expert_policy(
    states: Any, actions: Any, policy_features: LinearPolicyClass | None = None
) -> LinearPolicy:
    """Least-squares fit of a deterministic linear expert ``π^E(s) = η x(s)`` to demonstrations.

    Args:
        states: (n, d_s) demonstrated states (1-D is read as one column).
        actions: (n, d_a) expert actions in those states.
        policy_features: the learner's class (its state features ``x`` are used); the identity
            class ``π(s) = η s`` when omitted.

    Raises:
        EmptyDataError: no demonstrations.
        IllConditionedError: the state features of the demonstrations do not have full column
            rank, so the fit is not unique.
    """
    s = as_float_array("states", states, ndim=(1, 2))
    s = s.reshape(-1, 1) if s.ndim == 1 else s
    a = as_float_array("actions", actions, ndim=(1, 2))
    a = a.reshape(-1, 1) if a.ndim == 1 else a
    if s.shape[0] == 0:
        raise EmptyDataError("fit_expert_policy needs at least one demonstrated state")
    if a.shape[0] != s.shape[0]:
        raise ShapeError(f"actions has {a.shape[0]} rows but states has {s.shape[0]}")
    cls = policy_features or LinearPolicyClass.identity(s.shape[1], a.shape[1])
    if cls.action_dim != a.shape[1]:
        raise ShapeError(
            f"the policy class has action_dim {cls.action_dim} but actions have "
            f"{a.shape[1]} columns"
        )
    x = cls.state_features(s)
    rank = int(np.linalg.matrix_rank(x))
    if rank < x.shape[1]:
        raise IllConditionedError(
            f"the demonstrations' state features have rank {rank} < {x.shape[1]}: the expert "
            "fit is not unique; add demonstrations in more varied states or reduce the features"
        )
    coef, *_ = np.linalg.lstsq(x, a, rcond=None)  # (d_x, d_a)
    return LinearPolicy(cls, np.asarray(coef.T, dtype=np.float64).reshape(-1))
