"""Gaussian policies linear in state features, for policy-gradient RL (thesis §2.2.2.1, §3.4.3).

The thesis's forward learner is ``π_η(s) = η s`` (§3.4.3.1); REINFORCE (2.38)-(2.43) needs a
stochastic version of it and the score ``∇_η log π_η(a|s)``. :class:`LinearGaussianPolicy` is

    π_η(a | s) = N(a; W φ(s), diag(σ²)),

with state features ``φ: (n, d) -> (n, k)`` (identity by default), gain ``W`` (m, k) and standard
deviations ``σ`` (m,) that are either fixed or learned (as ``log σ``). Everything is batched numpy
in closed form:

- ``log π(a|s) = -½ Σ_j ((a_j - μ_j)/σ_j)² - Σ_j log σ_j - (m/2) log 2π`` with ``μ = W φ(s)``;
- ``∂ log π / ∂W_jl = (a_j - μ_j) / σ_j² · φ_l(s)``;
- ``∂ log π / ∂ log σ_j = ((a_j - μ_j) / σ_j)² - 1``.

Parameter layout of the flat vector ``η`` (:attr:`LinearGaussianPolicy.params`):
``η[: m·k]`` is ``W`` in row-major order (``W = η[: m·k].reshape(m, k)``, row j = action j);
if ``learn_std``, ``η[m·k :]`` is ``log σ`` (m,). For the scalar thesis policy (``k = m = 1``,
identity features) ``η`` is the single gain, so ``π_η(s) = η s``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array, check_rows
from frugalrl.errors import ParameterError, ShapeError

__all__ = ["FeatureFn", "LinearGaussianPolicy"]

FeatureFn = Callable[[FloatArray], FloatArray]
"""Batched state features: observations (n, d) -> features (n, k)."""

_LOG_2PI = float(np.log(2.0 * np.pi))


def _rows(name: str, x: ArrayLike) -> FloatArray:
    """2-D float rows; a 1-D input is read as one column (n scalar states or actions)."""
    arr = as_float_array(name, x, ndim=(1, 2))
    return arr.reshape(-1, 1) if arr.ndim == 1 else arr


@dataclass(frozen=True, eq=False)
class LinearGaussianPolicy:
    """Gaussian policy ``N(W φ(s), diag(σ²))`` with mean linear in the features (module docstring).

    Immutable: :meth:`with_params` returns a new policy. Calling the policy, ``policy(obs)``,
    returns its mean (the deterministic policy used for evaluation).
    """

    n_features: int
    """Number k of state features (the state dimension d for identity features)."""
    action_dim: int
    """Action dimension m."""
    params: FloatArray = field(default_factory=lambda: np.zeros(0))
    """Flat parameters ``η``, layout in the module docstring. Empty (the default) means ``W = 0``
    and, if ``learn_std``, ``log σ = log std``."""
    std: FloatArray = field(default_factory=lambda: np.ones(1))
    """(m,) or scalar standard deviation: fixed when ``learn_std`` is False; the initial value when
    ``learn_std`` is True and ``params`` is empty (otherwise unused)."""
    learn_std: bool = False
    """Whether ``log σ`` is part of ``η`` and therefore learned."""
    features: FeatureFn | None = None
    """Batched state features ``(n, d) -> (n, k)``; None is the identity (then ``k = d``)."""

    def __post_init__(self) -> None:
        k, m = int(self.n_features), int(self.action_dim)
        if k < 1 or m < 1:
            raise ParameterError(
                f"n_features and action_dim must be >= 1, got {self.n_features}, {self.action_dim}"
            )
        std = np.broadcast_to(as_float_array("std", self.std, ndim=(0, 1)), (m,)).copy()
        if np.any(std <= 0):
            raise ParameterError(f"std must be > 0, got {std.tolist()}")
        n_params = m * k + (m if self.learn_std else 0)
        params = as_float_array("params", self.params, ndim=1)
        if params.size == 0:
            params = np.zeros(n_params)
            if self.learn_std:
                params[m * k :] = np.log(std)
        if params.shape != (n_params,):
            raise ShapeError(
                f"params must have {n_params} entries (m·k = {m * k}"
                f"{f' + m = {m} log-stds' if self.learn_std else ''}), got {params.shape[0]}"
            )
        for name, value in (("params", params), ("std", std)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "n_features", k)
        object.__setattr__(self, "action_dim", m)

    # -- parameters ---------------------------------------------------------------------------

    @property
    def n_params(self) -> int:
        """Length of ``η``."""
        return int(self.params.shape[0])

    @property
    def gain(self) -> FloatArray:
        """(m, k) gain ``W`` of the mean ``μ(s) = W φ(s)``."""
        m, k = self.action_dim, self.n_features
        return self.params[: m * k].reshape(m, k)

    @property
    def stds(self) -> FloatArray:
        """(m,) current standard deviations ``σ``."""
        if self.learn_std:
            return np.exp(self.params[self.action_dim * self.n_features :])
        return self.std

    def with_params(self, params: ArrayLike) -> LinearGaussianPolicy:
        """The same policy class with parameters ``η = params``."""
        return replace(self, params=np.array(params, dtype=np.float64))

    # -- batched evaluation -------------------------------------------------------------------

    def feature_matrix(self, obs: ArrayLike) -> FloatArray:
        """(n, k) features ``φ(obs)`` of a batch of observations (n, d); 1-D obs is one column."""
        x = _rows("obs", obs)
        phi = x if self.features is None else _rows("features(obs)", self.features(x))
        if phi.shape != (x.shape[0], self.n_features):
            raise ShapeError(
                f"features must map {x.shape[0]} observations to shape "
                f"({x.shape[0]}, {self.n_features}), got {phi.shape}"
            )
        return phi

    def mean(self, obs: ArrayLike) -> FloatArray:
        """(n, m) mean action ``W φ(s)`` (the deterministic policy)."""
        return self.feature_matrix(obs) @ self.gain.T

    def __call__(self, obs: ArrayLike) -> FloatArray:
        """Alias of :meth:`mean`: the policy as a deterministic controller."""
        return self.mean(obs)

    def sample(self, obs: ArrayLike, rng: np.random.Generator) -> FloatArray:
        """(n, m) actions ``a ~ N(W φ(s), diag(σ²))``, one per observation row."""
        mu = self.mean(obs)
        return mu + self.stds * rng.standard_normal(mu.shape)

    def _residual(self, obs: ArrayLike, act: ArrayLike) -> tuple[FloatArray, FloatArray]:
        phi = self.feature_matrix(obs)
        a = _rows("act", act)
        check_rows("act", a, phi.shape[0])
        if a.shape[1] != self.action_dim:
            raise ShapeError(f"act must have {self.action_dim} column(s), got {a.shape[1]}")
        return phi, (a - phi @ self.gain.T) / self.stds

    def log_prob(self, obs: ArrayLike, act: ArrayLike) -> FloatArray:
        """(n,) log-density ``log π_η(a|s)`` of each (obs, act) row."""
        _, z = self._residual(obs, act)
        return np.asarray(
            -0.5 * np.sum(z * z, axis=1)
            - float(np.sum(np.log(self.stds)))
            - 0.5 * self.action_dim * _LOG_2PI,
            dtype=np.float64,
        )

    def grad_log_prob(self, obs: ArrayLike, act: ArrayLike) -> FloatArray:
        """(n, |η|) score ``∇_η log π_η(a|s)`` of each row, in the layout of :attr:`params`."""
        phi, z = self._residual(obs, act)
        n = phi.shape[0]
        d_gain = ((z / self.stds)[:, :, None] * phi[:, None, :]).reshape(n, -1)
        if not self.learn_std:
            return d_gain
        return np.hstack([d_gain, z * z - 1.0])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (the feature callable is not serialized, only its size)."""
        return {
            "n_features": self.n_features,
            "action_dim": self.action_dim,
            "params": self.params.tolist(),
            "std": self.stds.tolist(),
            "learn_std": self.learn_std,
            "identity_features": self.features is None,
        }
