"""Linear-quadratic-Gaussian systems and their closed forms (thesis Appendix A.1, eqs. A.1-A.11).

An :class:`LQGSystem` is ``x' = A x + B u + v`` with ``v ~ N(0, V)`` and reward
``r(x, u) = -(x - x̄)ᵀ Q (x - x̄) - (u - ū)ᵀ R (u - ū)``, where the goal ``x̄`` is an equilibrium
reached with action ``ū`` (``x̄ = A x̄ + B ū``).

Closed forms, all pure functions of the system and a discount ``γ ∈ [0, 1)``:

- :func:`optimal_gain`: the discounted optimal feedback ``u = ū - K (x - x̄)``, from the discounted
  Riccati equation, solved as ``scipy.linalg.solve_discrete_are`` on ``(√γ A, √γ B)``. (A.5)-(A.7)
  print the undiscounted case ``γ = 1``.
- :func:`affine_policy_q` / :func:`affine_policy_value`: the exact Q-function and value function
  of any affine policy ``u = -K x + k`` under Gaussian noise, from
  ``scipy.linalg.solve_discrete_lyapunov`` on the augmented state ``[x; 1]``. They are
  :class:`QuadraticForm` objects that evaluate on batches and convert to coefficients of
  :func:`frugalrl.features.quadratic_features`.
- :func:`lqg_step` and :class:`BatchedLQG`: a vectorized simulator of many rollouts at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array, check_discount, check_positive
from frugalrl.errors import NotStabilizableError, ParameterError, ShapeError

__all__ = [
    "BatchedLQG",
    "LQGSystem",
    "QuadraticForm",
    "affine_policy_q",
    "affine_policy_value",
    "equilibrium_action",
    "lqg_reward",
    "lqg_step",
    "optimal_gain",
    "optimal_policy",
    "riccati_solution",
]


def _square(name: str, x: Any, n: int | None = None) -> FloatArray:
    arr = np.atleast_2d(as_float_array(name, x, ndim=(0, 1, 2)))
    if arr.shape[0] != arr.shape[1] or (n is not None and arr.shape[0] != n):
        want = f"({n}, {n})" if n is not None else "square"
        raise ShapeError(f"{name} must be {want}, got shape {arr.shape}")
    if not np.allclose(arr, arr.T, atol=1e-10):
        raise ShapeError(f"{name} must be symmetric")
    return arr


def equilibrium_action(A: Any, B: Any, goal: Any) -> FloatArray:
    """Action ``ū`` that keeps the noise-free system at ``goal``: solves ``x̄ = A x̄ + B ū``.

    Raises :class:`ParameterError` if no action holds ``goal`` still (``(I - A) x̄`` is not in the
    range of ``B``); with several, the minimum-norm one is returned.
    """
    A = np.atleast_2d(np.asarray(A, dtype=np.float64))
    B = np.atleast_2d(np.asarray(B, dtype=np.float64))
    goal = np.atleast_1d(np.asarray(goal, dtype=np.float64))
    rhs = goal - A @ goal
    u_bar, *_ = np.linalg.lstsq(B, rhs, rcond=None)
    residual = float(np.linalg.norm(B @ u_bar - rhs))
    if residual > 1e-8 * max(1.0, float(np.linalg.norm(rhs))):
        raise ParameterError(
            f"goal {goal.tolist()} is not an equilibrium of the system for any action "
            f"(residual {residual:.3g}); choose a goal with (I - A) x̄ in the range of B"
        )
    return np.asarray(u_bar, dtype=np.float64)


@dataclass(frozen=True, init=False)
class LQGSystem:
    """A discrete-time LQG problem ``x' = A x + B u + v``, ``v ~ N(0, V)`` (A.1, A.10, A.11).

    Scalars are accepted for one-dimensional systems; every matrix is stored as a 2-D float array.
    """

    A: FloatArray
    """(n, n) state-transition matrix."""
    B: FloatArray
    """(n, m) input matrix."""
    Q: FloatArray
    """(n, n) symmetric positive semi-definite state-cost matrix."""
    R: FloatArray
    """(m, m) symmetric positive-definite action-cost matrix."""
    V: FloatArray
    """(n, n) process-noise covariance (zero noise when omitted)."""
    goal: FloatArray
    """(n,) goal state ``x̄``; the origin when omitted."""
    u_bar: FloatArray = field(init=False)
    """(m,) equilibrium action ``ū`` of the goal, derived."""

    def __init__(
        self,
        A: ArrayLike,
        B: ArrayLike,
        Q: ArrayLike,
        R: ArrayLike,
        V: ArrayLike | None = None,
        goal: ArrayLike | None = None,
    ) -> None:
        for name, value in (("A", A), ("B", B), ("Q", Q), ("R", R)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "V", np.zeros((0, 0)) if V is None else V)
        object.__setattr__(self, "goal", np.zeros(0) if goal is None else goal)
        self._validate()

    def _validate(self) -> None:
        A = np.atleast_2d(as_float_array("A", self.A, ndim=(0, 1, 2)))
        n = A.shape[0]
        if A.shape != (n, n):
            raise ShapeError(f"A must be square, got shape {A.shape}")
        B = as_float_array("B", self.B, ndim=(0, 1, 2))
        if B.ndim < 2:
            if B.size == 0 or B.size % n:
                raise ShapeError(f"B must have shape ({n}, m) to match A, got {np.shape(self.B)}")
            B = B.reshape(n, -1)
        if B.shape[0] != n or B.shape[1] == 0:
            raise ShapeError(f"B must have shape ({n}, m) to match A, got {np.shape(self.B)}")
        m = B.shape[1]
        Q = _square("Q", self.Q, n)
        R = _square("R", self.R, m)
        if np.min(np.linalg.eigvalsh(Q)) < -1e-10:
            raise ParameterError("Q must be positive semi-definite")
        if np.min(np.linalg.eigvalsh(R)) <= 0:
            raise ParameterError("R must be positive definite")
        V = np.zeros((n, n)) if np.size(self.V) == 0 else _square("V", self.V, n)
        if np.min(np.linalg.eigvalsh(V)) < -1e-10:
            raise ParameterError("the noise covariance V must be positive semi-definite")
        goal = np.zeros(n) if np.size(self.goal) == 0 else as_float_array("goal", self.goal)
        goal = np.atleast_1d(goal)
        if goal.shape != (n,):
            raise ShapeError(f"goal must have shape ({n},), got {goal.shape}")
        for name, value in (("A", A), ("B", B), ("Q", Q), ("R", R), ("V", V), ("goal", goal)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        u_bar = equilibrium_action(A, B, goal)
        u_bar.setflags(write=False)
        object.__setattr__(self, "u_bar", u_bar)

    @property
    def state_dim(self) -> int:
        """Dimension n of the state."""
        return int(self.A.shape[0])

    @property
    def action_dim(self) -> int:
        """Dimension m of the action."""
        return int(self.B.shape[1])

    def with_goal(self, goal: Any) -> LQGSystem:
        """The same system with another goal ``x̄`` (and its equilibrium action)."""
        return LQGSystem(self.A, self.B, self.Q, self.R, self.V, np.atleast_1d(goal))

    def with_dynamics(self, A: Any | None = None, B: Any | None = None) -> LQGSystem:
        """The same costs, noise and goal with other dynamics (the perturbed LQG of Fig 3.2)."""
        return LQGSystem(
            self.A if A is None else A,
            self.B if B is None else B,
            self.Q,
            self.R,
            self.V,
            self.goal,
        )

    def reward_matrix(self) -> FloatArray:
        """(n+m+1, n+m+1) matrix ``W`` with ``r(x, u) = -zᵀ W z`` for ``z = [x; u; 1]``."""
        n, m = self.state_dim, self.action_dim
        c = np.concatenate([self.goal, self.u_bar])
        cost = scipy.linalg.block_diag(self.Q, self.R)
        W = np.zeros((n + m + 1, n + m + 1))
        W[: n + m, : n + m] = cost
        W[: n + m, -1] = -cost @ c
        W[-1, : n + m] = -cost @ c
        W[-1, -1] = c @ cost @ c
        return W


def _rows(name: str, x: Any, d: int) -> FloatArray:
    """``x`` as an (N, d) float array; a 1-D input of length d is one row, for d == 1 a batch."""
    arr = as_float_array(name, x, ndim=(0, 1, 2))
    if arr.ndim == 2:
        if arr.shape[1] != d:
            raise ShapeError(f"{name} must have {d} columns, got shape {arr.shape}")
        return arr
    if arr.size % d:
        raise ShapeError(f"{name} must have {d} columns, got shape {arr.shape}")
    return arr.reshape(-1, d)


def lqg_reward(system: LQGSystem, x: Any, u: Any) -> FloatArray:
    """Batched reward ``-(x-x̄)ᵀQ(x-x̄) - (u-ū)ᵀR(u-ū)`` (A.10) for ``x`` (N, n), ``u`` (N, m)."""
    x = _rows("x", x, system.state_dim)
    u = _rows("u", u, system.action_dim)
    if x.shape[0] != u.shape[0]:
        raise ShapeError(f"x has {x.shape[0]} rows but u has {u.shape[0]}")
    dx = x - system.goal
    du = u - system.u_bar
    cost = np.einsum("ni,ij,nj->n", dx, system.Q, dx) + np.einsum("ni,ij,nj->n", du, system.R, du)
    return np.asarray(-cost, dtype=np.float64)


def lqg_step(system: LQGSystem, x: FloatArray, u: FloatArray, noise: FloatArray) -> FloatArray:
    """Batched dynamics ``x' = A x + B u + v`` for rows of ``x`` (N, n), ``u`` (N, m) and
    pre-drawn noise ``v`` (N, n). The single source of truth for both simulators."""
    return x @ system.A.T + u @ system.B.T + noise


def _check_stabilizable(system: LQGSystem, gamma: float) -> None:
    n, m = system.state_dim, system.action_dim
    sa = np.sqrt(gamma) * system.A
    sb = np.sqrt(gamma) * system.B
    eig = np.linalg.eigvals(sa)
    for lam in eig[np.abs(eig) >= 1.0 - 1e-12]:
        pbh = np.hstack([sa - lam * np.eye(n), sb.reshape(n, m).astype(complex)])
        if np.linalg.matrix_rank(pbh, tol=1e-9) < n:
            raise NotStabilizableError(
                f"(√γA, √γB) with γ={gamma} is not stabilizable (mode with eigenvalue "
                f"{lam:.4g} is uncontrollable): the discounted LQG cost is infinite for every "
                "policy; lower γ or change A/B"
            )


def riccati_solution(system: LQGSystem, gamma: float) -> FloatArray:
    """Stabilizing solution ``P`` of the discounted Riccati equation
    ``P = Q + γAᵀPA - γ²AᵀPB (R + γBᵀPB)⁻¹ BᵀPA`` (A.7 with ``(A, B) → (√γA, √γB)``)."""
    gamma = check_discount(gamma)
    _check_stabilizable(system, gamma)
    sg = np.sqrt(gamma)
    try:
        P = scipy.linalg.solve_discrete_are(sg * system.A, sg * system.B, system.Q, system.R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise NotStabilizableError(
            f"the discounted Riccati equation with γ={gamma} has no stabilizing solution ({exc}); "
            "check that (√γA, √γB) is stabilizable and (√γA, Q) detectable"
        ) from None
    return np.asarray(0.5 * (P + P.T), dtype=np.float64)


def optimal_gain(system: LQGSystem, gamma: float) -> FloatArray:
    """Discounted optimal gain ``K`` (m, n): the optimal policy is ``u = ū - K (x - x̄)`` (A.5).

    Scalar ``A = B = Q = R = 1``, ``γ = 0.9`` gives ``K ≈ 0.588``: ``π^E(s) ≈ -0.588 s`` (3.58).
    """
    gamma = check_discount(gamma)
    P = riccati_solution(system, gamma)
    B, A, R = system.B, system.A, system.R
    K = np.linalg.solve(R + gamma * B.T @ P @ B, gamma * B.T @ P @ A)
    return np.asarray(K, dtype=np.float64)


def optimal_policy(system: LQGSystem, gamma: float) -> tuple[FloatArray, FloatArray]:
    """Optimal affine policy ``u = -K x + k`` as ``(K, k)`` with ``k = ū + K x̄``."""
    K = optimal_gain(system, gamma)
    return K, system.u_bar + K @ system.goal


@dataclass(frozen=True)
class QuadraticForm:
    """A quadratic function ``f(y) = [y; 1]ᵀ H [y; 1]`` of a batch of vectors ``y``.

    ``H`` is symmetric and includes the linear and constant parts in its last row/column. For a
    Q-function ``y = [x; u]``; for a value function ``y = x``.
    """

    H: FloatArray
    """(d+1, d+1) symmetric matrix over ``[y; 1]``."""

    def __post_init__(self) -> None:
        H = np.asarray(self.H, dtype=np.float64)
        if H.ndim != 2 or H.shape[0] != H.shape[1] or H.shape[0] < 2:
            raise ShapeError(f"H must be a square matrix of size >= 2, got shape {H.shape}")
        H = 0.5 * (H + H.T)
        H.setflags(write=False)
        object.__setattr__(self, "H", H)

    @property
    def dim(self) -> int:
        """Dimension d of the input ``y``."""
        return int(self.H.shape[0] - 1)

    def __call__(self, *parts: Any) -> FloatArray:
        """Evaluate on a batch: ``f(y)`` with ``y`` (N, d), or ``f(x, u)`` with the parts
        concatenated column-wise. Returns (N,)."""
        cols = [as_float_array(f"input {i}", p, ndim=(0, 1, 2)) for i, p in enumerate(parts)]
        cols = [c.reshape(-1, 1) if c.ndim < 2 else c for c in cols]
        if len({c.shape[0] for c in cols}) > 1:
            raise ShapeError(f"inputs have different numbers of rows {[c.shape for c in cols]}")
        y = np.hstack(cols)
        if y.shape[1] != self.dim:
            raise ShapeError(f"quadratic form takes {self.dim} input columns, got {y.shape[1]}")
        Hyy, hy, c = self.H[:-1, :-1], self.H[:-1, -1], self.H[-1, -1]
        return np.asarray(
            np.einsum("ni,ij,nj->n", y, Hyy, y) + 2.0 * (y @ hy) + c, dtype=np.float64
        )

    def feature_coefficients(self, *, linear: bool = True, constant: bool = True) -> FloatArray:
        """Coefficients ``ω`` with ``f(y) = quadratic_features(y, linear=..., constant=...) @ ω``.

        The ordering is that of :func:`frugalrl.features.quadratic_features`: squares ``y_i²``,
        cross terms ``y_i y_j`` (i < j, row-major), then linear terms ``y_i``, then the constant.
        Raises :class:`ParameterError` if the form has a linear or constant part that the
        requested basis cannot represent.
        """
        d = self.dim
        Hyy, hy, c = self.H[:-1, :-1], self.H[:-1, -1], self.H[-1, -1]
        iu, ju = np.triu_indices(d, k=1)
        coef = [np.diag(Hyy), 2.0 * Hyy[iu, ju]]
        scale = max(1.0, float(np.max(np.abs(self.H))))
        if linear:
            coef.append(2.0 * hy)
        elif np.max(np.abs(hy), initial=0.0) > 1e-10 * scale:
            raise ParameterError("the form has linear terms; use a basis with linear=True")
        if constant:
            coef.append(np.array([c]))
        elif abs(c) > 1e-10 * scale:
            raise ParameterError("the form has a constant term; use a basis with constant=True")
        return np.concatenate(coef)


def _affine_policy_matrix(system: LQGSystem, K: Any, k: Any | None) -> FloatArray:
    n, m = system.state_dim, system.action_dim
    K_arr = as_float_array("K", K, ndim=(0, 1, 2))
    if K_arr.size != m * n:
        raise ShapeError(f"the policy gain K must have shape ({m}, {n}), got {K_arr.shape}")
    K = K_arr.reshape(m, n)
    k = np.zeros(m) if k is None else np.atleast_1d(as_float_array("k", k))
    if k.size != m:
        raise ShapeError(f"the policy offset k must have {m} entries, got shape {k.shape}")
    k = k.reshape(m)
    # Π maps [x; 1] to [x; u; 1] under u = -K x + k.
    Pi = np.zeros((n + m + 1, n + 1))
    Pi[:n, :n] = np.eye(n)
    Pi[n : n + m, :n] = -K
    Pi[n : n + m, n] = k
    Pi[-1, -1] = 1.0
    return Pi


def _value_matrix(
    system: LQGSystem, K: Any, k: Any | None, gamma: float
) -> tuple[FloatArray, FloatArray, float]:
    """Return ``(S, G, s0)``: value ``V(x) = [x;1]ᵀS[x;1] + s0`` and augmented dynamics ``G``."""
    gamma = check_discount(gamma)
    n, m = system.state_dim, system.action_dim
    Pi = _affine_policy_matrix(system, K, k)
    G = np.zeros((n + 1, n + m + 1))
    G[:n, :n] = system.A
    G[:n, n : n + m] = system.B
    G[-1, -1] = 1.0
    L = G @ Pi
    closed = L[:n, :n]
    rho = float(np.max(np.abs(np.linalg.eigvals(closed)))) if n else 0.0
    if gamma > 0 and np.sqrt(gamma) * rho >= 1.0:
        raise NotStabilizableError(
            f"the policy does not stabilize the discounted system: √γ·ρ(A - BK) = "
            f"{np.sqrt(gamma) * rho:.4g} >= 1, so its value is infinite"
        )
    W = system.reward_matrix()
    S = scipy.linalg.solve_discrete_lyapunov(np.sqrt(gamma) * L.T, -Pi.T @ W @ Pi)
    S = 0.5 * (S + S.T)
    s0 = gamma / (1.0 - gamma) * float(np.trace(S[:n, :n] @ system.V))
    return S, G, s0


def affine_policy_value(
    system: LQGSystem, K: Any, gamma: float, k: Any | None = None
) -> QuadraticForm:
    """Exact value function ``V^π(x)`` of ``u = -K x + k`` under noise ``N(0, V)``, discount γ.

    Solves the discrete Lyapunov equation ``S = -ΠᵀWΠ + γ LᵀSL`` on the augmented state ``[x; 1]``;
    the noise adds ``γ/(1-γ) tr(S_xx V)``. Raises :class:`NotStabilizableError` when
    ``√γ ρ(A - BK) ≥ 1`` (infinite value).
    """
    S, _, s0 = _value_matrix(system, K, k, gamma)
    H = S.copy()
    H[-1, -1] += s0
    return QuadraticForm(H)


def affine_policy_q(system: LQGSystem, K: Any, gamma: float, k: Any | None = None) -> QuadraticForm:
    """Exact Q-function ``Q^π(x, u) = r(x, u) + γ E[V^π(x')]`` of ``u = -K x + k`` (2.x, A.10).

    Returned as a :class:`QuadraticForm` over ``[x; u]``; evaluate it as ``q(x, u)``.
    """
    gamma = check_discount(gamma)
    S, G, s0 = _value_matrix(system, K, k, gamma)
    H = -system.reward_matrix() + gamma * G.T @ S @ G
    H[-1, -1] += s0
    return QuadraticForm(H)


class BatchedLQG:
    """Vectorized simulator of many independent rollouts of one :class:`LQGSystem`.

    Same dynamics as :class:`frugalrl.envs.LQGEnv` (both call :func:`lqg_step`); the state of
    each rollout is a row. Randomness comes only from the ``rng`` passed to each call.
    """

    def __init__(
        self,
        system: LQGSystem,
        *,
        init_low: Any = -1.0,
        init_high: Any = 1.0,
        state_bound: float | None = None,
    ) -> None:
        self.system = system
        n = system.state_dim
        bounds = []
        for name, value in (("init_low", init_low), ("init_high", init_high)):
            arr = as_float_array(name, value, ndim=(0, 1))
            if arr.size not in (1, n):
                raise ShapeError(f"{name} must be a scalar or have {n} entries, got {arr.shape}")
            bounds.append(np.broadcast_to(arr.reshape(-1), (n,)).copy())
        self.init_low, self.init_high = bounds
        if np.any(self.init_high < self.init_low):
            raise ParameterError("init_high must be >= init_low")
        self.state_bound = (
            None if state_bound is None else check_positive("state_bound", state_bound)
        )
        # A square root of V that also works when V is only semi-definite.
        w, U = np.linalg.eigh(system.V)
        self._noise_chol = U * np.sqrt(np.clip(w, 0.0, None)) if np.any(system.V) else None

    @property
    def state_dim(self) -> int:
        """Dimension of the state."""
        return self.system.state_dim

    @property
    def action_dim(self) -> int:
        """Dimension of the action."""
        return self.system.action_dim

    def reset(self, n: int, rng: np.random.Generator) -> FloatArray:
        """``n`` initial states, uniform on ``[init_low, init_high]``, shape (n, state_dim)."""
        if n <= 0:
            raise ParameterError(f"the number of rollouts must be >= 1, got {n}")
        return np.asarray(
            rng.uniform(self.init_low, self.init_high, size=(n, self.state_dim)), dtype=np.float64
        )

    def sample_noise(self, n: int, rng: np.random.Generator) -> FloatArray:
        """Process noise for ``n`` rollouts, shape (n, state_dim)."""
        if self._noise_chol is None:
            return np.zeros((n, self.state_dim))
        noise = rng.standard_normal((n, self.state_dim)) @ self._noise_chol.T
        return np.asarray(noise, dtype=np.float64)

    def step(
        self, x: FloatArray, u: FloatArray, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray]:
        """One step of every rollout: returns ``(x', r)`` with ``r = lqg_reward(x, u)``."""
        u = np.asarray(u, dtype=np.float64).reshape(x.shape[0], self.action_dim)
        r = lqg_reward(self.system, x, u)
        x_next = lqg_step(self.system, x, u, self.sample_noise(x.shape[0], rng))
        if self.state_bound is not None:
            x_next = np.clip(x_next, -self.state_bound, self.state_bound)
        return x_next, r
