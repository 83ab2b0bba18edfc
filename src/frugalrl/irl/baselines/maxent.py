"""Maximum-entropy IRL (Ziebart, Maas, Bagnell & Dey 2008, AAAI), tabular and linear-quadratic.

The expert's trajectories are modelled as exponentially more likely the higher their reward,
``P(ζ | θ) ∝ exp(θᵀf_ζ)`` (eq. 1; with stochastic dynamics, the causal form of Ziebart 2010 whose
policy is the soft-optimal one). The log-likelihood is concave in θ and its gradient is the
difference of feature counts, ``∇L(θ) = f̃ - Σ_s D_s f_s`` (eq. 6), with the expected visitation
frequencies ``D`` of Algorithm 1 (backward pass: soft values; forward pass: visitation).

- :func:`maxent_irl_tabular`: finite MDP, finite horizon T, rewards ``r(s, a) = f(s, a)ᵀθ``;
  Algorithm 1 in log-space (``V_t = logsumexp_a Q_t``), maximized with L-BFGS (scipy).
- :func:`maxent_irl_lq`: the linear-quadratic case on an LQG. For a quadratic reward the soft
  Bellman recursion keeps the quadratic part of the hard one (the entropy adds constants only),
  so the MaxEnt policy is linear-Gaussian, ``π_w(a|s) = N(-K_w s + k_w, (-2 M_aa(w))⁻¹)``, with
  the Riccati policy of ``r_w`` (:func:`~.lq.lq_optimal_policy`); the trajectory log-likelihood is
  ``Σ log π_w(aₜ|sₜ)`` up to w-free dynamics terms. ``w ≥ 0`` carries both the reward's direction
  (``θ = w/Σw`` on the simplex) and its scale (the inverse temperature), fitted by Nelder-Mead
  on ``log w`` (a few parameters; the Riccati solve makes the likelihood cheap but not smooth
  where the reward stops being concave). With ``signed=True`` (generic features such as the
  quadratic monomials of ``[s; a]``, whose weights must take both signs for the reward to be
  concave) w is free instead: the scale of w is still the inverse temperature, and Nelder-Mead
  runs on w itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.special
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.errors import EmptyDataError, InfeasibleError, ParameterError, ShapeError
from frugalrl.irl.baselines.demos import Demonstrations
from frugalrl.irl.baselines.lq import lq_optimal_policy
from frugalrl.rl.tabular import FiniteMDP

__all__ = [
    "MaxEntResult",
    "maxent_irl_lq",
    "maxent_irl_tabular",
    "maxent_policy",
    "maxent_visitation",
]


@dataclass(frozen=True)
class MaxEntResult:
    """Reward weights of MaxEnt IRL."""

    weights: FloatArray
    """(k,) reward weights θ (LQ: ``w ≥ 0``, or signed with ``signed=True``; direction and
    inverse temperature)."""
    log_likelihood: float
    """Mean log-likelihood per trajectory at the optimum."""
    converged: bool
    """Whether the optimizer reported success."""
    iterations: int
    """Optimizer iterations."""


def _features(mdp: FiniteMDP, features: ArrayLike) -> FloatArray:
    f = as_float_array("features", features, ndim=(2, 3))
    S, A = mdp.n_states, mdp.n_actions
    if f.ndim == 2:
        if f.shape[0] != S:
            raise ShapeError(f"state features must have {S} rows, got {f.shape}")
        f = np.broadcast_to(f[:, None, :], (S, A, f.shape[1]))
    if f.shape[:2] != (S, A):
        raise ShapeError(f"features must be (S, k) or (S, A, k) = ({S}, {A}, k), got {f.shape}")
    return np.asarray(f, dtype=np.float64)


def maxent_policy(mdp: FiniteMDP, reward: ArrayLike, horizon: int) -> FloatArray:
    """Time-varying soft-optimal policy (T, S, A) of ``r(s, a)`` over T steps (Algorithm 1,
    backward pass in log-space; the MDP's discount weights the future)."""
    R = as_float_array("reward", reward, ndim=2)
    T = int(horizon)
    if T < 1:
        raise ParameterError(f"horizon must be >= 1, got {horizon}")
    pol = np.empty((T, mdp.n_states, mdp.n_actions))
    V = np.zeros(mdp.n_states)
    for t in range(T - 1, -1, -1):
        Q = R + mdp.gamma * mdp.P @ V
        V = scipy.special.logsumexp(Q, axis=1)
        pol[t] = np.exp(Q - V[:, None])
    return pol


def maxent_visitation(mdp: FiniteMDP, policy: ArrayLike, init_dist: ArrayLike) -> FloatArray:
    """State-action visitation ``D_t(s)π_t(a|s)`` (T, S, A) from ``init_dist`` (Algorithm 1,
    forward pass), discounted by ``γ^t``."""
    pol = as_float_array("policy", policy, ndim=3)
    d = as_float_array("init_dist", init_dist, ndim=1)
    out = np.empty_like(pol)
    for t in range(pol.shape[0]):
        out[t] = mdp.gamma**t * d[:, None] * pol[t]
        d = np.einsum("sa,sat->t", d[:, None] * pol[t], mdp.P)
    return out


def maxent_irl_tabular(
    mdp: FiniteMDP,
    features: ArrayLike,
    expert_counts: ArrayLike,
    init_dist: ArrayLike,
    horizon: int,
    *,
    l2: float = 0.0,
    theta0: ArrayLike | None = None,
) -> MaxEntResult:
    """Tabular MaxEnt IRL (Ziebart et al. 2008, Algorithm 1 and eq. 6).

    Args:
        mdp: the finite MDP (its reward is ignored; its γ discounts the soft values and counts).
        features: (S, k) state or (S, A, k) state-action reward features ``f``.
        expert_counts: (k,) the expert's mean (discounted) feature counts ``f̃`` over T steps.
        init_dist: (S,) initial-state distribution of the demonstrations.
        horizon: T.
        l2: Gaussian prior ``l2·‖θ‖²/2`` (0: none).
    """
    f = _features(mdp, features)
    k = f.shape[2]
    fe = as_float_array("expert_counts", expert_counts, ndim=1)
    if fe.shape != (k,):
        raise ShapeError(f"expert_counts must have {k} entries, got {fe.shape}")
    d0 = as_float_array("init_dist", init_dist, ndim=1)
    if d0.shape != (mdp.n_states,) or np.any(d0 < 0) or abs(d0.sum() - 1) > 1e-8:
        raise ParameterError("init_dist must be a probability vector over the MDP's states")
    T = int(horizon)

    def loss(theta: FloatArray) -> tuple[float, FloatArray]:
        R = f @ theta
        pol = maxent_policy(mdp, R, T)
        D = maxent_visitation(mdp, pol, d0)
        mu = np.einsum("tsa,sak->k", D, f)
        # Mean log-likelihood of the causal model: θᵀf̃ - E_{s0}[V_0(s0)] (dynamics terms dropped).
        Q0 = R + mdp.gamma * mdp.P @ _soft_v(mdp, R, T - 1)
        logz = float(d0 @ scipy.special.logsumexp(Q0, axis=1))
        ll = float(theta @ fe) - logz - 0.5 * l2 * float(theta @ theta)
        return -ll, -(fe - mu - l2 * theta)

    x0 = np.zeros(k) if theta0 is None else as_float_array("theta0", theta0, ndim=1)
    res = scipy.optimize.minimize(loss, x0, jac=True, method="L-BFGS-B")
    return MaxEntResult(np.asarray(res.x), -float(res.fun), bool(res.success), int(res.nit))


def _soft_v(mdp: FiniteMDP, R: FloatArray, steps: int) -> FloatArray:
    V = np.zeros(mdp.n_states)
    for _ in range(steps):
        V = scipy.special.logsumexp(R + mdp.gamma * mdp.P @ V, axis=1)
    return V


def maxent_irl_lq(
    demos: Demonstrations,
    A: ArrayLike,
    B: ArrayLike,
    forms: ArrayLike,
    gamma: float,
    *,
    w0: ArrayLike | None = None,
    signed: bool = False,
    c: ArrayLike | None = None,
    max_iter: int = 2000,
) -> MaxEntResult:
    """Linear-quadratic MaxEnt IRL on an LQG (module docstring).

    Args:
        demos: expert trajectories (all steps enter the likelihood).
        A, B: the LQG dynamics.
        forms: (k, n+m+1, n+m+1) reward features over ``[s; a; 1]`` (weights ``w ≥ 0``, or
            signed with ``signed``).
        gamma: discount of the soft-optimal expert.
        w0: starting weights (default: all ones and each feature alone, ``w ≥ 0``; with
            ``signed``, their negatives), scaled to the demonstrations' action noise.
        signed: fit free weights w (features whose concave combinations need both signs)
            instead of ``w ≥ 0``.
        c: (n,) constant term of the dynamics ``s' = As + Ba + c`` (zero when omitted).
        max_iter: Nelder-Mead iterations per start.

    Raises:
        InfeasibleError: no weights give a concave reward with an optimal policy.
    """
    g = check_discount(gamma)
    Hs = as_float_array("forms", forms, ndim=3)
    s, a = demos.flat()
    if s.shape[0] < 2:
        raise EmptyDataError("maxent_irl_lq needs at least two demonstrated steps")
    k = Hs.shape[0]
    m = a.shape[1]

    def nll(w: FloatArray) -> float:
        try:
            pol = lq_optimal_policy(A, B, np.tensordot(w, Hs, axes=1), g, c=c)
        except InfeasibleError:
            return 1e30
        prec = -2.0 * pol.M_aa
        r = a - pol.mean(s)
        sign, logdet = np.linalg.slogdet(prec)
        if sign <= 0:
            return 1e30
        quad = np.einsum("ni,ij,nj->n", r, prec, r)
        return float(np.mean(0.5 * quad) - 0.5 * logdet + 0.5 * m * np.log(2 * np.pi))

    if w0 is None:
        starts = [np.ones(k), *(np.eye(k) + 1e-3)]
        starts = [-x for x in starts] if signed else starts
    else:
        starts = [as_float_array("w0", w0, ndim=1)]
    if isinstance(max_iter, bool) or int(max_iter) < 1:
        raise ParameterError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    options = {"xatol": 1e-6, "fatol": 1e-10, "maxiter": int(max_iter)}
    best: scipy.optimize.OptimizeResult | None = None
    for x0 in starts:
        # Scale the start: a coarse 1-D search over the inverse temperature.
        scales = 10.0 ** np.arange(-2, 7)
        vals = [nll(s_ * x0) for s_ in scales]
        x = scales[int(np.argmin(vals))] * x0
        if signed:
            # Free weights: Nelder-Mead on w, its first simplex a step of 10 % of |w| along
            # every axis (the default step of 0.00025 on a zero weight would not move it).
            step = 0.1 * float(np.linalg.norm(x)) / np.sqrt(k)
            res = scipy.optimize.minimize(
                nll,
                x,
                method="Nelder-Mead",
                options={**options, "initial_simplex": np.vstack([x, x + step * np.eye(k)])},
            )
        else:
            logw = np.log(np.maximum(x, 1e-12))
            res = scipy.optimize.minimize(
                lambda lw: nll(np.exp(lw)), logw, method="Nelder-Mead", options=options
            )
        if best is None or res.fun < best.fun:
            best = res
    assert best is not None
    if best.fun >= 1e29:
        kind = "no" if signed else "no non-negative"
        raise InfeasibleError(f"{kind} weights give a reward with an optimal policy")
    h = demos.horizon
    w = np.asarray(best.x) if signed else np.exp(np.asarray(best.x))
    return MaxEntResult(w, -float(best.fun) * h, bool(best.success), int(best.nit))
