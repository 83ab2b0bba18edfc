"""Exact dynamic programming on finite MDPs (thesis §2.2.1, Algorithms 1-2).

A :class:`FiniteMDP` holds the transition tensor ``P[s, a, s'] = P(s' | s, a)``, the rewards
``R[s, a]`` and the discount γ. On it:

- :func:`policy_evaluation`: ``V^π = (I - γ P_π)⁻¹ R_π`` by one linear solve (the fixed point of
  ``T^π``, eqs. 2.21-2.23, computed exactly instead of by iterating the operator).
- :func:`q_from_v`: ``Q(s, a) = R(s, a) + γ Σ_s' P(s'|s, a) V(s')``.
- :func:`policy_iteration` (Algorithm 1): exact evaluation, then greedy improvement (2.24), until
  the policy no longer changes.
- :func:`value_iteration` (Algorithm 2, in its state-value form): ``V ← max_a Q(V)`` until the
  Bellman optimality residual ``‖T*V - V‖_∞`` is below a tolerance.
- :func:`sample_transitions`: exploratory samples of a finite MDP as :class:`Transitions`, the input
  of LSTDQ/LSPI (:mod:`frugalrl.rl.lspi`), with states and actions stored as index columns.

Everything is vectorized over states and actions; the only Python loops are over iterations.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from frugalrl._validation import FloatArray, as_float_array, check_discount, check_positive
from frugalrl.data.types import Transitions
from frugalrl.errors import EmptyDataError, ParameterError, ShapeError

__all__ = [
    "FiniteMDP",
    "MDPSolution",
    "bellman_residual",
    "greedy_policy",
    "policy_evaluation",
    "policy_iteration",
    "q_from_v",
    "random_finite_mdp",
    "sample_transitions",
    "value_iteration",
]

IntArray = NDArray[np.int64]

#: Tolerance on ``Σ_s' P(s'|s, a) = 1``.
STOCHASTIC_ATOL = 1e-8


@dataclass(frozen=True, eq=False)
class FiniteMDP:
    """A finite discounted MDP ``(S, A, P, R, γ)`` (thesis §2.1). Arrays are stored read-only."""

    P: FloatArray
    """(S, A, S) transition probabilities ``P[s, a, s'] = P(s' | s, a)``: non-negative, each
    ``P[s, a, :]`` sums to 1."""
    R: FloatArray
    """(S, A) expected reward ``r(s, a)``."""
    gamma: float
    """Discount factor in [0, 1)."""

    def __post_init__(self) -> None:
        P = np.array(as_float_array("P", self.P, ndim=3), dtype=np.float64)
        R = np.array(as_float_array("R", self.R, ndim=2), dtype=np.float64)
        S, A, S2 = P.shape
        if S == 0 or A == 0:
            raise EmptyDataError(f"an MDP needs at least one state and one action, got P {P.shape}")
        if S2 != S:
            raise ShapeError(f"P must have shape (S, A, S), got {P.shape}")
        if R.shape != (S, A):
            raise ShapeError(f"R must have shape (S, A) = ({S}, {A}) to match P, got {R.shape}")
        if np.any(P < 0):
            s, a, t = np.argwhere(P < 0)[0]
            raise ParameterError(
                f"transition probabilities must be >= 0, got P[{s}, {a}, {t}] = {P[s, a, t]:.3g}"
            )
        sums = P.sum(axis=2)
        bad = np.abs(sums - 1.0) > STOCHASTIC_ATOL
        if np.any(bad):
            s, a = np.argwhere(bad)[0]
            raise ParameterError(
                f"P[{s}, {a}, :] sums to {sums[s, a]:.10g}, not 1 ({int(bad.sum())} bad row(s)); "
                "each P[s, a, :] must be a probability distribution over next states"
            )
        gamma = check_discount(self.gamma)
        P.setflags(write=False)
        R.setflags(write=False)
        object.__setattr__(self, "P", P)
        object.__setattr__(self, "R", R)
        object.__setattr__(self, "gamma", gamma)

    @property
    def n_states(self) -> int:
        """Number of states S."""
        return int(self.P.shape[0])

    @property
    def n_actions(self) -> int:
        """Number of actions A."""
        return int(self.P.shape[1])


class MDPSolution(NamedTuple):
    """Result of :func:`policy_iteration` / :func:`value_iteration`; unpacks as a 3-tuple."""

    policy: IntArray
    """(S,) greedy deterministic policy, an action index per state."""
    V: FloatArray
    """(S,) its state values (exact for policy iteration, within tolerance for value iteration)."""
    iterations: int
    """Number of improvement (policy iteration) or Bellman (value iteration) steps taken."""


def _deterministic_policy(mdp: FiniteMDP, policy: Any) -> IntArray:
    """Validate (S,) action indices."""
    arr = np.asarray(policy)
    S, A = mdp.n_states, mdp.n_actions
    if arr.shape != (S,):
        raise ShapeError(f"a deterministic policy must have shape ({S},), got {arr.shape}")
    if arr.dtype.kind not in "iu" and not (
        arr.dtype.kind == "f" and np.all(np.isfinite(arr)) and np.all(arr == np.round(arr))
    ):
        raise ShapeError("a deterministic policy must hold integer action indices")
    idx = arr.astype(np.int64)
    if np.any((idx < 0) | (idx >= A)):
        raise ShapeError(
            f"policy action indices must lie in [0, {A}), got {idx.min()}..{idx.max()}"
        )
    return idx


def _policy_matrix(mdp: FiniteMDP, policy: Any) -> FloatArray:
    """(S, A) action probabilities of a deterministic (S,) or stochastic (S, A) policy."""
    S, A = mdp.n_states, mdp.n_actions
    if np.ndim(policy) == 1:
        pi = np.zeros((S, A))
        pi[np.arange(S), _deterministic_policy(mdp, policy)] = 1.0
        return pi
    if np.ndim(policy) != 2:
        raise ShapeError(
            f"policy must be (S,) action indices or an (S, A) matrix, got {np.shape(policy)}"
        )
    pi = as_float_array("policy", policy, ndim=2)
    if pi.shape != (S, A):
        raise ShapeError(f"a stochastic policy must have shape ({S}, {A}), got {pi.shape}")
    if np.any(pi < 0) or np.any(np.abs(pi.sum(axis=1) - 1.0) > STOCHASTIC_ATOL):
        raise ParameterError("each row of a stochastic policy must be a distribution over actions")
    return pi


def policy_evaluation(mdp: FiniteMDP, policy: Any) -> FloatArray:
    """Exact ``V^π = (I - γ P_π)⁻¹ R_π``, the fixed point of ``T^π`` (2.21-2.23).

    Args:
        mdp: the finite MDP.
        policy: (S,) action indices (deterministic) or (S, A) action probabilities.

    Returns:
        (S,) state values of the policy.
    """
    S = mdp.n_states
    if np.ndim(policy) == 1:
        rows = np.arange(S)
        det = _deterministic_policy(mdp, policy)
        P_pi, R_pi = mdp.P[rows, det], mdp.R[rows, det]
    else:
        pi = _policy_matrix(mdp, policy)
        P_pi = np.einsum("sa,sat->st", pi, mdp.P)
        R_pi = np.einsum("sa,sa->s", pi, mdp.R)
    # γ < 1 and P_π stochastic: I - γP_π is strictly diagonally dominant, hence invertible.
    V = np.linalg.solve(np.eye(S) - mdp.gamma * P_pi, R_pi)
    return np.asarray(V, dtype=np.float64)


def q_from_v(mdp: FiniteMDP, V: Any) -> FloatArray:
    """``Q(s, a) = R(s, a) + γ Σ_s' P(s'|s, a) V(s')`` for values ``V`` (S,); returns (S, A)."""
    v = as_float_array("V", V, ndim=1)
    if v.shape != (mdp.n_states,):
        raise ShapeError(f"V must have shape ({mdp.n_states},), got {v.shape}")
    return np.asarray(mdp.R + mdp.gamma * (mdp.P @ v), dtype=np.float64)


def greedy_policy(Q: Any) -> IntArray:
    """``π(s) ∈ argmax_a Q(s, a)`` (2.24), ties broken towards the lowest action index."""
    q = as_float_array("Q", Q, ndim=2)
    return np.asarray(np.argmax(q, axis=1), dtype=np.int64)


def bellman_residual(mdp: FiniteMDP, V: Any) -> float:
    """Bellman optimality residual ``‖T*V - V‖_∞`` with ``(T*V)(s) = max_a Q_V(s, a)``."""
    v = as_float_array("V", V, ndim=1)
    return float(np.max(np.abs(q_from_v(mdp, v).max(axis=1) - v)))


def _tie_tolerance(V: FloatArray) -> float:
    return 1e-12 * max(1.0, float(np.max(np.abs(V))))


def policy_iteration(
    mdp: FiniteMDP, *, initial_policy: Any | None = None, max_iter: int = 1000
) -> MDPSolution:
    """Policy iteration (Algorithm 1): exact evaluation, greedy improvement, until stable.

    The current action of a state is kept unless another action improves its Q-value by more
    than a relative 1e-12, so the loop stops even when several actions are optimal (with plain
    argmax, ties under round-off can make it cycle). Terminates in at most ``A^S`` improvements,
    usually a handful.

    Args:
        mdp: the finite MDP.
        initial_policy: (S,) action indices ``π_0``; action 0 everywhere when omitted.
        max_iter: maximum number of improvement steps.

    Returns:
        ``(policy, V, iterations)``; ``iterations`` counts evaluations performed.

    Raises:
        ParameterError: the policy still changed after ``max_iter`` improvements.
    """
    if max_iter < 1:
        raise ParameterError(f"max_iter must be >= 1, got {max_iter}")
    S = mdp.n_states
    if initial_policy is None:
        policy = np.zeros(S, dtype=np.int64)
    else:
        policy = _deterministic_policy(mdp, initial_policy)
    rows = np.arange(S)
    for it in range(1, max_iter + 1):
        V = policy_evaluation(mdp, policy)
        Q = q_from_v(mdp, V)
        best = np.argmax(Q, axis=1)
        improves = Q[rows, best] > Q[rows, policy] + _tie_tolerance(V)
        if not np.any(improves):
            return MDPSolution(policy, V, it)
        policy = np.where(improves, best, policy)
    raise ParameterError(
        f"policy iteration did not stabilize within max_iter={max_iter} improvements; "
        "raise max_iter"
    )


def value_iteration(
    mdp: FiniteMDP, tol: float = 1e-8, *, V0: Any | None = None, max_iter: int | None = None
) -> MDPSolution:
    """Value iteration (Algorithm 2, state-value form): ``V_{k+1} = T* V_k``.

    Stops at the first ``k`` with ``‖V_{k+1} - V_k‖_∞ ≤ tol`` and returns ``V_{k+1}`` and its greedy
    policy. By the γ-contraction (2.20, 2.27) the returned values then satisfy
    ``‖T*V - V‖_∞ ≤ γ·tol`` and ``‖V - V*‖_∞ ≤ γ·tol / (1 - γ)``.

    Args:
        mdp: the finite MDP.
        tol: stopping tolerance on the sup-norm change of ``V``.
        V0: (S,) initial values; zeros when omitted.
        max_iter: maximum number of Bellman steps; by default the contraction bound
            ``⌈log(tol / ‖T*V_0 - V_0‖_∞) / log γ⌉`` plus a margin for round-off.

    Returns:
        ``(policy, V, iterations)``.

    Raises:
        ParameterError: ``tol`` was not reached within ``max_iter`` steps (typically a ``tol``
            below the floating-point resolution of the values).
    """
    tol = check_positive("tol", tol)
    S = mdp.n_states
    if V0 is None:
        V = np.zeros(S)
    else:
        V = as_float_array("V0", V0, ndim=1)
        if V.shape != (S,):
            raise ShapeError(f"V0 must have shape ({S},), got {V.shape}")
    gamma = mdp.gamma
    if max_iter is None:
        first = float(np.max(np.abs(q_from_v(mdp, V).max(axis=1) - V)))
        if first <= tol or gamma == 0.0:
            max_iter = 2
        else:
            max_iter = math.ceil(math.log(tol / first) / math.log(gamma)) + 10
    if max_iter < 1:
        raise ParameterError(f"max_iter must be >= 1, got {max_iter}")
    for it in range(1, max_iter + 1):
        Q = q_from_v(mdp, V)
        V_next = Q.max(axis=1)
        change = float(np.max(np.abs(V_next - V)))
        V = V_next
        if change <= tol:
            return MDPSolution(greedy_policy(q_from_v(mdp, V)), V, it)
    raise ParameterError(
        f"value iteration did not reach tol={tol:.3g} within {max_iter} steps (last change "
        f"{change:.3g}, |V| up to {float(np.max(np.abs(V))):.3g}); raise tol or max_iter"
    )


def random_finite_mdp(
    n_states: int,
    n_actions: int,
    rng: np.random.Generator,
    *,
    gamma: float = 0.9,
    concentration: float = 1.0,
) -> FiniteMDP:
    """A random MDP: ``P[s, a, :] ~ Dirichlet(concentration)``, ``R ~ N(0, 1)``."""
    if n_states < 1 or n_actions < 1:
        raise ParameterError(f"need n_states, n_actions >= 1, got {n_states}, {n_actions}")
    concentration = check_positive("concentration", concentration)
    P = rng.dirichlet(np.full(n_states, concentration), size=(n_states, n_actions))
    # Dirichlet draws sum to 1 only up to round-off; renormalize before validation.
    P = P / P.sum(axis=2, keepdims=True)
    R = rng.standard_normal((n_states, n_actions))
    return FiniteMDP(P, R, gamma)


def sample_transitions(
    mdp: FiniteMDP, n: int, rng: np.random.Generator, *, policy: Any | None = None
) -> Transitions:
    """``n`` exploratory transitions ``(s, a, R[s, a], s')`` of ``mdp``.

    States are drawn uniformly; actions uniformly, or from ``policy`` ((S,) indices or (S, A)
    probabilities) when given; ``s' ~ P(·|s, a)``. States and actions are stored as single float
    index columns of a :class:`Transitions` (``obs[:, 0]``, ``acts[:, 0]``), never terminated.
    """
    if n < 1:
        raise ParameterError(f"the number of transitions must be >= 1, got {n}")
    S, A = mdp.n_states, mdp.n_actions
    s = rng.integers(0, S, size=n)
    if policy is None:
        a = rng.integers(0, A, size=n)
    else:
        a = _sample_rows(_policy_matrix(mdp, policy)[s], rng)
    s_next = _sample_rows(mdp.P[s, a], rng)
    zeros = np.zeros(n, dtype=bool)
    return Transitions(
        s[:, None].astype(np.float64),
        a[:, None].astype(np.float64),
        mdp.R[s, a],
        s_next[:, None].astype(np.float64),
        zeros,
        zeros,
    )


def _sample_rows(probs: FloatArray, rng: np.random.Generator) -> IntArray:
    """One categorical draw per row of ``probs`` (n, k), by inverting the row-wise CDF."""
    cdf = np.cumsum(probs, axis=1)
    u = rng.random(probs.shape[0]) * cdf[:, -1]
    idx = (cdf <= u[:, None]).sum(axis=1)
    return np.asarray(np.minimum(idx, probs.shape[1] - 1), dtype=np.int64)
