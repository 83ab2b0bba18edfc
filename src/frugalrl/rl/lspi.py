"""Least-squares policy iteration, LSPI (Lagoudakis & Parr 2003; thesis §2.2.2.1).

LSPI alternates LSTDQ evaluation of the current greedy policy on a fixed batch of transitions
(eqs. 2.31-2.34, :func:`frugalrl.rl.lstdq.lstdq_factorize`) with greedy improvement (2.24)
``π_{k+1}(s) ∈ argmax_a ψ(s, a)ᵀ ω_k``, until the weights change by less than ``tol``
(the stopping rule of §2.2.2.1 and of Lagoudakis & Parr). Only the successor features
``ψ(s', π(s'))`` change between iterations, so ``Ψ`` is built once.

Two action spaces:

- :func:`lspi_discrete`: a finite action set ``{0, ..., A-1}`` and any feature map
  ``features(obs, actions) -> ψ``; the greedy action is an argmax over the actions, evaluated for
  all successor states at once. :func:`stacked_action_features` builds the classic LSPI basis
  ``ψ(s, a) = φ(s) ⊗ e_a``; :func:`tabular_features` is its one-hot (exact tabular) case.
- :func:`lspi_quadratic`: continuous actions with the quadratic Q-features of
  :func:`frugalrl.features.quadratic.quadratic_features` over ``[s; a]``. Then
  ``Q(s, a) = [s; a; 1]ᵀ H [s; a; 1]`` and, when ``H_aa ≺ 0``, the greedy action is affine in the
  state, ``a = -K s + k`` with ``K = H_aa⁻¹ H_as``, ``k = -H_aa⁻¹ h_a``
  (:func:`greedy_affine_policy`).
  On an LQG problem with exploratory data this is exact policy iteration on the Riccati equation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from frugalrl._validation import FloatArray, as_float_array, check_discount, check_positive
from frugalrl.data.types import Transitions
from frugalrl.envs.lqg import QuadraticForm
from frugalrl.errors import InfeasibleError, ParameterError, ShapeError
from frugalrl.features.quadratic import quadratic_feature_dim, quadratic_features
from frugalrl.rl.lstdq import lstdq_factorize

__all__ = [
    "DiscreteFeatures",
    "DiscreteLSPIResult",
    "QuadraticLSPIResult",
    "greedy_affine_policy",
    "lspi_discrete",
    "lspi_quadratic",
    "quadratic_q_form",
    "stacked_action_features",
    "tabular_features",
]

IntArray = NDArray[np.int64]

#: A discrete-action feature map: ``features(obs (n, d_s), actions (n,) ints) -> ψ (n, d)``.
DiscreteFeatures = Callable[[FloatArray, IntArray], FloatArray]


# ----------------------------------------------------------------------------- feature maps


def stacked_action_features(
    state_features: Callable[[FloatArray], FloatArray], n_actions: int
) -> DiscreteFeatures:
    """The LSPI basis ``ψ(s, a) = φ(s) ⊗ e_a``: ``φ(s)`` in the slots of action ``a``, else zero.

    ``state_features`` maps obs (n, d_s) to (n, k); the result has ``k · n_actions`` columns and
    ``ψ(s, a)[i·A + a] = φ_i(s)`` (Kronecker order), so weights reshape to a (k, A) table.
    """
    if n_actions < 1:
        raise ParameterError(f"n_actions must be >= 1, got {n_actions}")

    def features(obs: FloatArray, actions: IntArray) -> FloatArray:
        phi = as_float_array("state features", state_features(obs), ndim=2)
        acts = _action_indices(actions, n_actions, phi.shape[0])
        n, k = phi.shape
        out = np.zeros((n, k, n_actions))
        out[np.arange(n), :, acts] = phi
        return out.reshape(n, k * n_actions)

    return features


def tabular_features(n_states: int, n_actions: int) -> DiscreteFeatures:
    """One-hot features ``ψ(s, a) = e_{s·A + a}`` for state indices in ``obs[:, 0]``; the LSPI
    weights reshape to the (S, A) Q-table.

    With these, LSTDQ is the exact policy evaluation of the empirical MDP of the data, and LSPI is
    policy iteration on it.
    """
    if n_states < 1:
        raise ParameterError(f"n_states must be >= 1, got {n_states}")

    def one_hot_states(obs: FloatArray) -> FloatArray:
        s = _state_indices(obs, n_states)
        out = np.zeros((s.shape[0], n_states))
        out[np.arange(s.shape[0]), s] = 1.0
        return out

    return stacked_action_features(one_hot_states, n_actions)


def _state_indices(obs: Any, n_states: int) -> IntArray:
    o = np.asarray(obs, dtype=np.float64)
    o = o.reshape(-1) if o.ndim == 1 or (o.ndim == 2 and o.shape[1] == 1) else o
    if o.ndim != 1:
        raise ShapeError(f"tabular features take one state-index column, got shape {o.shape}")
    idx = np.round(o)
    if not np.all(np.isfinite(o)) or np.any(np.abs(o - idx) > 1e-9):
        raise ShapeError("tabular features need integer state indices")
    s = idx.astype(np.int64)
    if np.any((s < 0) | (s >= n_states)):
        raise ShapeError(f"state indices must lie in [0, {n_states}), got {s.min()}..{s.max()}")
    return s


def _action_indices(actions: Any, n_actions: int, n: int) -> IntArray:
    a = np.asarray(actions)
    a = a.reshape(-1) if a.ndim == 2 and a.shape[1] == 1 else a
    if a.ndim != 1 or a.shape[0] != n:
        raise ShapeError(f"actions must be ({n},) indices, got shape {a.shape}")
    idx = np.round(a.astype(np.float64))
    if not np.all(np.isfinite(idx)) or np.any(np.abs(a - idx) > 1e-9):
        raise ShapeError("discrete actions must be integer indices")
    out = idx.astype(np.int64)
    if np.any((out < 0) | (out >= n_actions)):
        raise ShapeError(
            f"action indices must lie in [0, {n_actions}), got {out.min()}..{out.max()}"
        )
    return out


# ----------------------------------------------------------------------------- discrete LSPI


@dataclass(frozen=True, eq=False)
class DiscreteLSPIResult:
    """Outcome of :func:`lspi_discrete`: the last LSTDQ weights and their greedy policy."""

    weights: FloatArray
    """(d,) Q-weights ``ω`` of the last iteration: ``Q̂(s, a) = ψ(s, a)ᵀ ω``."""
    iterations: int
    """Number of LSTDQ evaluations performed."""
    converged: bool
    """True if the last weight change was below ``tol``, False if ``max_iter`` stopped LSPI."""
    weight_changes: FloatArray
    """(iterations,) ``‖ω_k - ω_{k-1}‖₂`` after each iteration (the first against the initial
    weights)."""
    features: DiscreteFeatures
    """The feature map the weights belong to."""
    n_actions: int
    """Number of discrete actions."""

    def q_values(self, obs: Any) -> FloatArray:
        """(n, A) ``Q̂(s, a)`` for every action."""
        o = np.asarray(obs, dtype=np.float64)
        feats = _all_action_features(self.features, o, self.n_actions, o.shape[0])
        return np.asarray((feats @ self.weights).T, dtype=np.float64)

    def policy(self, obs: Any) -> IntArray:
        """Batched greedy policy: (n,) action indices ``argmax_a Q̂(s, a)`` (ties → lowest)."""
        return np.asarray(np.argmax(self.q_values(obs), axis=1), dtype=np.int64)


def _all_action_features(
    features: DiscreteFeatures, obs: FloatArray, n_actions: int, n: int
) -> FloatArray:
    """(A, n, d) features ``ψ(obs, a)`` for every action ``a``."""
    cols = []
    for a in range(n_actions):
        psi = as_float_array(
            f"features(obs, action {a})", features(obs, np.full(n, a, dtype=np.int64)), ndim=2
        )
        if psi.shape[0] != n:
            raise ShapeError(f"features returned {psi.shape[0]} rows for {n} states")
        cols.append(psi)
    return np.stack(cols)


def lspi_discrete(
    data: Transitions,
    features: DiscreteFeatures,
    n_actions: int,
    gamma: float,
    *,
    initial_weights: Any | None = None,
    tol: float = 1e-6,
    max_iter: int = 50,
    ridge: float = 0.0,
) -> DiscreteLSPIResult:
    """LSPI over a finite action set (thesis §2.2.2.1; Lagoudakis & Parr 2003, Fig. 8).

    Each iteration: ``a'_i = argmax_a ψ(s'_i, a)ᵀ ω_k`` for every successor state, then
    ``ω_{k+1} = LSTDQ(Ψ, Ψ'(a'), r, γ)`` (2.32-2.34). ``ψ(s'_i, a)`` is computed once for all
    actions, an (A, n, d) array.

    Args:
        data: transitions; ``acts[:, 0]`` holds the action indices, ``terminated`` masks
            bootstrapping (``truncated`` does not).
        features: ``features(obs, actions) -> (n, d)``, e.g. :func:`stacked_action_features`.
        n_actions: number of actions A.
        gamma: discount in [0, 1).
        initial_weights: (d,) ``ω_0``; zeros (greedy policy = action 0 everywhere) when omitted.
        tol: stop when ``‖ω_{k+1} - ω_k‖₂ < tol``.
        max_iter: maximum number of iterations; LSPI may oscillate, then ``converged`` is False.
        ridge: ridge term of LSTDQ.

    Raises:
        IllConditionedError: the LSTDQ system is singular (e.g. an action never taken in the data
            with tabular features); add exploration or a ridge term.
    """
    gamma = check_discount(gamma)
    tol = check_positive("tol", tol)
    if max_iter < 1:
        raise ParameterError(f"max_iter must be >= 1, got {max_iter}")
    if n_actions < 1:
        raise ParameterError(f"n_actions must be >= 1, got {n_actions}")
    data = data.require_nonempty()
    if data.act_dim != 1:
        raise ShapeError(f"discrete LSPI needs one action-index column, got {data.act_dim}")
    n = len(data)
    acts = _action_indices(data.acts[:, 0], n_actions, n)
    psi = as_float_array("features(obs, acts)", features(data.obs, acts), ndim=2)
    if psi.shape[0] != n:
        raise ShapeError(f"features returned {psi.shape[0]} rows for {n} transitions")
    d = psi.shape[1]
    next_all = _all_action_features(features, data.next_obs, n_actions, n)  # (A, n, d)
    if next_all.shape[2] != d:
        raise ShapeError(f"features returned {next_all.shape[2]} columns, expected {d}")
    w = _initial_weights(initial_weights, d)
    rows = np.arange(n)
    changes: list[float] = []
    converged = False
    for _ in range(max_iter):
        greedy = np.argmax(next_all @ w, axis=0)
        fac = lstdq_factorize(
            psi, next_all[greedy, rows], gamma, terminated=data.terminated, ridge=ridge
        )
        w_new = fac.solve(data.rews)
        changes.append(float(np.linalg.norm(w_new - w)))
        w = w_new
        if changes[-1] < tol:
            converged = True
            break
    return DiscreteLSPIResult(
        weights=w,
        iterations=len(changes),
        converged=converged,
        weight_changes=np.asarray(changes),
        features=features,
        n_actions=int(n_actions),
    )


def _initial_weights(initial: Any | None, d: int) -> FloatArray:
    if initial is None:
        return np.zeros(d)
    w = as_float_array("initial_weights", initial, ndim=1)
    if w.shape != (d,):
        raise ShapeError(f"initial_weights must have shape ({d},), got {w.shape}")
    return np.array(w, dtype=np.float64)


# ----------------------------------------------------------------------------- quadratic LSPI


def quadratic_q_form(
    weights: Any, dim: int, *, linear: bool = True, constant: bool = True
) -> QuadraticForm:
    """The :class:`QuadraticForm` ``[y; 1]ᵀ H [y; 1] = quadratic_features(y, ...) @ ω``.

    Inverse of :meth:`QuadraticForm.feature_coefficients`: squares go on the diagonal of ``H``,
    cross terms are halved into the two off-diagonal entries, linear terms halved into the last
    column, the constant into the corner.
    """
    w = as_float_array("weights", weights, ndim=1)
    expected = quadratic_feature_dim(dim, linear=linear, constant=constant)
    if w.shape != (expected,):
        raise ShapeError(
            f"quadratic weights over {dim} inputs (linear={linear}, constant={constant}) must "
            f"have shape ({expected},), got {w.shape}"
        )
    H = np.zeros((dim + 1, dim + 1))
    H[np.arange(dim), np.arange(dim)] = w[:dim]
    iu, ju = np.triu_indices(dim, k=1)
    n_cross = iu.shape[0]
    H[iu, ju] = H[ju, iu] = 0.5 * w[dim : dim + n_cross]
    pos = dim + n_cross
    if linear:
        H[:dim, dim] = H[dim, :dim] = 0.5 * w[pos : pos + dim]
        pos += dim
    if constant:
        H[dim, dim] = w[pos]
    return QuadraticForm(H)


def greedy_affine_policy(
    weights: Any,
    state_dim: int,
    action_dim: int,
    *,
    linear: bool = True,
    constant: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Closed-form greedy policy of a quadratic Q-function: ``argmax_a Q(s, a) = -K s + k``.

    With ``Q(s, a) = [s; a; 1]ᵀ H [s; a; 1]`` (weights over ``quadratic_features(s, a, ...)``),
    ``∂Q/∂a = 2 (H_aa a + H_as s + h_a) = 0`` gives ``K = H_aa⁻¹ H_as`` (m, n) and
    ``k = -H_aa⁻¹ h_a`` (m,). This is the maximizer only if ``H_aa`` is negative definite.

    Raises:
        InfeasibleError: ``H_aa`` is not negative definite, so ``Q(s, ·)`` has no maximum
            (unbounded or flat in some action direction).
    """
    n, m = int(state_dim), int(action_dim)
    if n < 1 or m < 1:
        raise ParameterError(f"state_dim and action_dim must be >= 1, got {n}, {m}")
    H = quadratic_q_form(weights, n + m, linear=linear, constant=constant).H
    H_aa = H[n : n + m, n : n + m]
    H_as = H[n : n + m, :n]
    h_a = H[n : n + m, n + m]
    eig = np.linalg.eigvalsh(H_aa)
    scale = max(1.0, float(np.max(np.abs(H))))
    if eig[-1] >= -1e-10 * scale:
        raise InfeasibleError(
            f"the action block H_aa of the quadratic Q-function is not negative definite "
            f"(largest eigenvalue {eig[-1]:.3g}), so Q(s, ·) has no maximum over actions; "
            "explore actions more widely in the data, start from a stabilizing policy, or add a "
            "ridge term"
        )
    K = np.linalg.solve(H_aa, H_as)
    k = -np.linalg.solve(H_aa, h_a)
    return np.asarray(K, dtype=np.float64), np.asarray(k, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class QuadraticLSPIResult:
    """Outcome of :func:`lspi_quadratic`: quadratic Q-weights and their affine greedy policy."""

    weights: FloatArray
    """(d,) weights of ``quadratic_features(s, a, linear=..., constant=...)`` of the last
    iteration."""
    iterations: int
    """Number of LSTDQ evaluations performed."""
    converged: bool
    """True if the last weight change was below ``tol``, False if ``max_iter`` stopped LSPI."""
    weight_changes: FloatArray
    """(iterations,) ``‖ω_k - ω_{k-1}‖₂``; the first entry is ``‖ω_1‖₂``."""
    gain: FloatArray
    """(m, n) ``K`` of the greedy policy ``a = -K s + k`` of ``weights``."""
    offset: FloatArray
    """(m,) ``k`` of the greedy policy."""
    linear: bool
    """Whether the features include the linear terms."""
    constant: bool
    """Whether the features include the constant."""
    action_low: FloatArray | None
    """(m,) lower action bound applied by clipping, or None."""
    action_high: FloatArray | None
    """(m,) upper action bound applied by clipping, or None."""

    @property
    def state_dim(self) -> int:
        """State dimension n."""
        return int(self.gain.shape[1])

    @property
    def action_dim(self) -> int:
        """Action dimension m."""
        return int(self.gain.shape[0])

    def q_form(self) -> QuadraticForm:
        """The learned ``Q̂`` as a :class:`QuadraticForm` over ``[s; a]``."""
        return quadratic_q_form(
            self.weights,
            self.state_dim + self.action_dim,
            linear=self.linear,
            constant=self.constant,
        )

    def policy(self, obs: Any) -> FloatArray:
        """Batched greedy policy: obs (N, n) → actions (N, m), ``clip(-K s + k)``."""
        s = as_float_array("obs", obs, ndim=(1, 2))
        s = s.reshape(-1, self.state_dim) if s.ndim == 1 else s
        if s.shape[1] != self.state_dim:
            raise ShapeError(f"obs must have {self.state_dim} columns, got {s.shape[1]}")
        return _affine_actions(s, self.gain, self.offset, self.action_low, self.action_high)


def _affine_actions(
    s: FloatArray,
    K: FloatArray,
    k: FloatArray,
    low: FloatArray | None,
    high: FloatArray | None,
) -> FloatArray:
    a = k - s @ K.T
    if low is not None or high is not None:
        a = np.clip(a, low, high)
    return np.asarray(a, dtype=np.float64)


def _bound(name: str, value: Any | None, m: int) -> FloatArray | None:
    if value is None:
        return None
    b = as_float_array(name, value, ndim=(0, 1), finite=False)
    if np.any(np.isnan(b)):
        raise ParameterError(f"{name} must not hold NaN")
    if b.size not in (1, m):
        raise ShapeError(f"{name} must be a scalar or have {m} entries, got {b.size}")
    return np.broadcast_to(b.reshape(-1), (m,)).astype(np.float64)


def lspi_quadratic(
    data: Transitions,
    gamma: float,
    *,
    linear: bool = True,
    constant: bool = True,
    initial_gain: Any | None = None,
    initial_offset: Any | None = None,
    action_low: Any | None = None,
    action_high: Any | None = None,
    tol: float = 1e-8,
    max_iter: int = 50,
    ridge: float = 0.0,
) -> QuadraticLSPIResult:
    """LSPI with continuous actions and quadratic Q-features ``quadratic_features(s, a, ...)``.

    Each iteration evaluates the affine policy ``a = clip(-K_k s + k_k)`` with LSTDQ (2.32-2.34)
    and improves it in closed form, ``(K_{k+1}, k_{k+1}) = greedy_affine_policy(ω_{k+1})``. On a
    noise-free LQG problem with exploratory ``(s, a)`` this is exact policy iteration and converges
    (quadratically) to the discounted optimal policy ``optimal_policy(system, γ)``.

    Use ``linear=True, constant=True`` (default) when the goal or equilibrium action is not the
    origin or the dynamics are noisy; ``linear=False, constant=False`` gives the pure quadratic
    basis (scalar case ``ψ = [s², a², sa]``, thesis §3.4.3.1).

    Action bounds: the greedy action is clipped to ``[action_low, action_high]``, both in
    evaluation (``ψ(s', π(s'))``) and in :meth:`QuadraticLSPIResult.policy`. For one action
    dimension (or a diagonal ``H_aa``) clipping the unconstrained maximizer is the exact
    constrained argmax of the concave quadratic; otherwise it is an approximation. With clipping
    the policy's Q-function is no longer exactly quadratic, so the result is approximate.

    Args:
        data: transitions with obs (n, d_s), acts (n, d_a); ``terminated`` masks bootstrapping.
        gamma: discount in [0, 1).
        linear: include linear terms in the features.
        constant: include a constant feature.
        initial_gain: (m, n) ``K_0`` of the first evaluated policy; zeros when omitted. It must make
            the policy's discounted Q-function finite (``√γ ρ(A - B K_0) < 1`` on an LQG).
        initial_offset: (m,) ``k_0``; zeros when omitted.
        action_low, action_high: optional bounds (scalars or (m,)), applied by clipping.
        tol: stop when ``‖ω_{k+1} - ω_k‖₂ < tol``.
        max_iter: maximum number of iterations.
        ridge: ridge term of LSTDQ.

    Raises:
        InfeasibleError: at some iteration ``H_aa`` is not negative definite (no greedy action).
        IllConditionedError: the LSTDQ system is singular (too little exploration of actions).
    """
    gamma = check_discount(gamma)
    tol = check_positive("tol", tol)
    if max_iter < 1:
        raise ParameterError(f"max_iter must be >= 1, got {max_iter}")
    data = data.require_nonempty()
    n_s, m = data.obs_dim, data.act_dim
    K = np.zeros((m, n_s)) if initial_gain is None else as_float_array("initial_gain", initial_gain)
    if K.size != m * n_s:
        raise ShapeError(f"initial_gain must have shape ({m}, {n_s}), got {K.shape}")
    K = K.reshape(m, n_s)
    k = np.zeros(m) if initial_offset is None else as_float_array("initial_offset", initial_offset)
    if k.size != m:
        raise ShapeError(f"initial_offset must have {m} entries, got {k.size}")
    k = k.reshape(m)
    if not linear and np.any(k != 0):
        raise ParameterError("a non-zero initial_offset needs linear=True features")
    low = _bound("action_low", action_low, m)
    high = _bound("action_high", action_high, m)
    if low is not None and high is not None and np.any(low > high):
        raise ParameterError("action_low must be <= action_high")

    psi = quadratic_features(data.obs, data.acts, linear=linear, constant=constant)
    w = np.zeros(psi.shape[1])
    changes: list[float] = []
    converged = False
    for it in range(1, max_iter + 1):
        a_next = _affine_actions(data.next_obs, K, k, low, high)
        psi_next = quadratic_features(data.next_obs, a_next, linear=linear, constant=constant)
        fac = lstdq_factorize(psi, psi_next, gamma, terminated=data.terminated, ridge=ridge)
        w_new = fac.solve(data.rews)
        changes.append(float(np.linalg.norm(w_new - w)))
        w = w_new
        try:
            K, k = greedy_affine_policy(w, n_s, m, linear=linear, constant=constant)
        except InfeasibleError as exc:
            raise InfeasibleError(f"LSPI iteration {it}: {exc}") from None
        if changes[-1] < tol:
            converged = True
            break
    return QuadraticLSPIResult(
        weights=w,
        iterations=len(changes),
        converged=converged,
        weight_changes=np.asarray(changes),
        gain=K,
        offset=k,
        linear=linear,
        constant=constant,
        action_low=low,
        action_high=high,
    )
