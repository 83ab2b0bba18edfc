"""The inner maximization of sample-aware IRL: the potential ``F(θ, γ)`` and its gradient
(thesis §3.4.2.5, eqs. 3.55-3.56).

``F(θ, γ) = max_{η : g(θ, γ, η) ≤ 0} f(η)`` with ``f`` and ``g`` of (3.55) (see
:mod:`frugalrl.irl.problem`). Two solvers, which agree where both apply (tested):

- ``"exact"``: when ``π_η`` is linear in ``η`` (:class:`~frugalrl.irl.policies.LinearPolicyClass`)
  and ``ψ`` is quadratic in the action, ``agg_s Q̂(s, π_η(s))`` is a quadratic ``ηᵀPη + pᵀη + c``
  and the feasible set ``{η : g ≤ 0}`` is the quadric ``{(η - m)ᵀE(η - m) ≤ ρ}`` with ``E = -P``. If
  ``E`` is not positive definite, ``Q̂`` is not concave along some policy direction and the set is
  unbounded: ``F = +∞``. If ``ρ < 0`` it is empty (possible only when the expert is not in the
  learner's class). Otherwise it is an ellipsoid and ``f``, a convex function of ``η``, is maximized
  on its boundary: for a scalar ``η`` at one of the two interval ends (any distance); for a vector
  ``η`` with the squared distance W₂², by the S-lemma / trust-region secular equation ``Σ β_i² / (μ
  - λ_i)² = 1`` (global, with the "hard case"), vectorized over a batch of ``(θ, γ)`` points; for a
  vector ``η`` with the printed W₂ (one action dimension, expert in the class, ``d_η ≤ 3``) by
  enumerating the cells of the sign arrangement (:mod:`frugalrl.irl.w2`: the maximum of a convex
  piecewise linear function on an ellipsoid).
- ``"ascent"``: W₂ with one action dimension where the enumeration does not apply (``d_η ≥ 4``):
  the monotone sign-fixing ascent of :func:`frugalrl.irl.w2.w2_ascent` from 64 boundary points
  (a local maximum per start, no certificate).
- ``"general"``: any :class:`~frugalrl.irl.policies.ParametricPolicy` and any ``ψ``: SLSQP from
  several starting points (the expert's ``η`` and random perturbations of it at three scales) inside
  a box around the expert's ``η``; an optimum on the box boundary is reported as unbounded. This
  reaches an ε'-approximate maximum (§3.4.2.5) when one of the starts lies in its basin.

Gradient (3.56) by the envelope theorem at the active constraint (SPEC §5): with ``λ*`` the KKT
multiplier (``∇f = λ* ∇_η g`` at ``η*``),

    dF/dθ = -λ* ∂g/∂θ = λ* W(γ)ᵀ Δψ̄,     dF/dγ = -λ* ∂g/∂γ = λ* (Δψ̄ᵀ (dW/dγ) θ + κ·2(ε₁' + ε₂')),

where ``Δψ̄ = agg_s ψ(s, π_η*(s)) - agg_s ψ(s, π^E(s))``; for a scalar ``η`` this is exactly
``(∂f/∂η)(-∂g/∂θ)/(∂g/∂η)`` of (3.56).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.optimize

from frugalrl._validation import FloatArray, check_discount
from frugalrl.errors import ParameterError
from frugalrl.irl.problem import ExpertQ, IRLProblem, _call_features, expert_q
from frugalrl.irl.w2 import w2_ascent, w2_max_on_ellipsoid

__all__ = [
    "STATUS_CODES",
    "InnerOptions",
    "InnerSolution",
    "InnerStatus",
    "PotentialGradient",
    "SolverName",
    "ascent_solver_available",
    "exact_solver_available",
    "potential",
    "potential_gradient",
    "resolve_solver",
]

InnerStatus = Literal["optimal", "unbounded", "infeasible"]
SolverName = Literal["auto", "exact", "ascent", "general"]
ResolvedSolver = Literal["exact", "ascent", "general"]

STATUS_CODES: dict[str, int] = {"optimal": 0, "unbounded": 1, "infeasible": 2}
"""Integer codes of the inner status in grids (:class:`~frugalrl.irl.PotentialGrid`)."""

_UNBOUNDED_REASON = (
    "Q̂ is not strictly concave in the policy parameters on D_IRL, so the feasible set "
    "{η : g ≤ 0} is unbounded and F = +∞ (policies arbitrarily far from the expert look at least "
    "as good as the expert under r_θ with this γ)"
)
_INFEASIBLE_REASON = (
    "no η satisfies g ≤ 0: every policy of the learner's class is worse than the expert under Q̂ "
    "by more than the slack κ·2(ε₁+ε₂) (the expert is not in the learner's class); sup ∅ = -∞"
)


@dataclass(frozen=True)
class InnerOptions:
    """Settings of the general (SLSQP multi-start) inner solver."""

    n_restarts: int = 8
    """Number of SLSQP runs: the expert's ``η`` plus ``n_restarts - 1`` random perturbations."""
    seed: int = 0
    """Seed of the perturbations (the solver is deterministic for a fixed seed)."""
    eta_bound: float = 1e3
    """Half-width of the search box around the expert's ``η``, in units of
    ``1 + max|η^E|``; an optimum on the box boundary is reported as unbounded."""
    maxiter: int = 500
    """Iteration cap of each SLSQP run."""
    ftol: float = 1e-13
    """SLSQP's ``ftol``."""
    feasibility_tol: float = 1e-9
    """Relative tolerance on ``g ≤ 0`` when accepting an SLSQP result."""

    def __post_init__(self) -> None:
        if self.n_restarts < 1 or self.maxiter < 1:
            raise ParameterError("n_restarts and maxiter must be >= 1")
        if not (self.eta_bound > 0 and self.ftol > 0 and self.feasibility_tol > 0):
            raise ParameterError("eta_bound, ftol and feasibility_tol must be > 0")


@dataclass(frozen=True, eq=False)
class InnerSolution:
    """Solution of the inner problem at one ``(θ, γ)``: ``F(θ, γ)`` and its maximizer."""

    theta: FloatArray
    """(d_θ,) reward weights."""
    gamma: float
    """Discount factor."""
    value: float
    """``F(θ, γ)``; ``+∞`` if unbounded; ``+∞`` or ``-∞`` if infeasible (``infeasible_as``).
    Never NaN."""
    eta: FloatArray | None
    """(d_η,) maximizer ``η*``; ``None`` unless ``status == "optimal"``."""
    status: InnerStatus
    """``"optimal"``, ``"unbounded"`` or ``"infeasible"``."""
    reason: str
    """Why the status is not optimal (empty when optimal, or a note on degeneracy)."""
    multiplier: float
    """KKT multiplier ``λ*`` of ``g ≤ 0`` (``∇f = λ*∇_η g``); ``inf`` when the feasible set is a
    single point (no constraint qualification; F is not differentiable there); 0 if not
    optimal."""
    constraint: float
    """``g(θ, γ, η*)`` (≈ 0: the constraint is active at the maximum); 0 if not optimal."""
    solver: str
    """``"exact"`` or ``"general"``."""

    @property
    def finite(self) -> bool:
        """Whether ``F`` is finite (status optimal)."""
        return self.status == "optimal"


@dataclass(frozen=True, eq=False)
class PotentialGradient:
    """Envelope-theorem gradient of ``F`` at one point (3.56, SPEC §5)."""

    solution: InnerSolution
    """The inner solution the gradient is taken at."""
    dtheta: FloatArray
    """(d_θ,) ``dF/dθ`` (zeros when not differentiable)."""
    dgamma: float
    """``dF/dγ`` (0 when not differentiable)."""
    differentiable: bool
    """False when ``F`` is infinite or the feasible set is a single point (``λ* = ∞``)."""


def exact_solver_available(problem: IRLProblem) -> bool:
    """Whether the closed-form inner solver applies: linear ``π_η``, ``ψ`` quadratic in the action,
    and a scalar ``η``, the squared distance, or the W₂ cell enumeration
    (:func:`frugalrl.irl.w2.w2_vertices`: one action dimension, ``d_η ≤ 3``, expert in the
    class)."""
    return problem.quadratic is not None and (
        problem.n_params == 1
        or problem.distance == "w2_squared"
        or problem.w2_candidates is not None
    )


def ascent_solver_available(problem: IRLProblem) -> bool:
    """Whether the W₂ sign-fixing ascent applies (:func:`frugalrl.irl.w2.w2_ascent`): linear
    ``π_η``, ``ψ`` quadratic in the action, one action dimension, ``distance="w2"``."""
    return problem.quadratic is not None and problem.action_dim == 1 and problem.distance == "w2"


def resolve_solver(problem: IRLProblem, solver: SolverName) -> ResolvedSolver:
    """``"auto"`` → ``"exact"`` when available, else ``"ascent"`` when available, else
    ``"general"``; checks an explicit choice."""
    if solver == "auto":
        if exact_solver_available(problem):
            return "exact"
        return "ascent" if ascent_solver_available(problem) else "general"
    if solver == "exact":
        if not exact_solver_available(problem):
            why = (
                "the learner policy is not a LinearPolicyClass or ψ is not quadratic in the action"
                if problem.quadratic is None
                else "a vector η with distance='w2' has a closed form only for one action "
                "dimension, d_η ≤ 3 and the expert in the learner's class; use "
                "distance='w2_squared' or solver='ascent'"
            )
            raise ParameterError(f"the exact inner solver does not apply: {why}; use 'general'")
        return "exact"
    if solver == "ascent":
        if not ascent_solver_available(problem):
            raise ParameterError(
                "the W₂ ascent inner solver needs a LinearPolicyClass, ψ quadratic in the action, "
                "one action dimension and distance='w2'; use 'general'"
            )
        return "ascent"
    if solver == "general":
        return "general"
    raise ParameterError(f"solver must be 'auto', 'exact', 'ascent' or 'general', got {solver!r}")


def _infeasible_value(problem: IRLProblem) -> float:
    return math.inf if problem.infeasible_as == "exclude" else -math.inf


# --------------------------------------------------------------------------------------------
# Closed-form solver, batched over K points (ω_k, slack_k).
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Batch:
    values: FloatArray  # (K,)
    etas: FloatArray  # (K, p), zeros where not optimal
    status: Any  # (K,) int8 codes
    multipliers: FloatArray  # (K,)
    constraint: FloatArray  # (K,)
    max_curvature: FloatArray  # (K,) largest eigenvalue of P (≥ 0 ⇒ unbounded)


def _linear_diffs(problem: IRLProblem, etas: FloatArray) -> FloatArray:
    """``π_η(s) - π^E(s)`` for a batch (K, p) of linear-policy parameters: (K, d_a, n_IRL)."""
    x = problem.policy_state_features
    assert x is not None
    k, d_a = etas.shape[0], problem.action_dim
    acts = (etas.reshape(k * d_a, -1) @ x.T).reshape(k, d_a, -1)  # one 2-D product (BLAS)
    return np.asarray(acts - problem.expert_actions.T[None], dtype=np.float64)


def _f_linear(problem: IRLProblem, etas: FloatArray) -> FloatArray:
    """``f(η)`` for a batch (K, p) of linear-policy parameters: (K,)."""
    diff = _linear_diffs(problem, etas)
    if problem.action_dim == 1:
        d = diff[:, 0, :]
        per_state = d * d if problem.distance == "w2_squared" else np.abs(d)
    else:
        sq = np.sum(diff**2, axis=1)
        per_state = sq if problem.distance == "w2_squared" else np.sqrt(sq)
    return np.asarray(problem.weight * per_state.sum(axis=1), dtype=np.float64)


def _f_grad_linear(problem: IRLProblem, etas: FloatArray) -> FloatArray:
    """``∇f(η)`` for a batch (K, p) of linear-policy parameters: (K, p)."""
    x = problem.policy_state_features
    assert x is not None
    diff = _linear_diffs(problem, etas)
    if problem.distance == "w2_squared":
        coef = 2.0 * diff
    else:
        norm = np.sqrt(np.sum(diff**2, axis=1, keepdims=True))
        coef = np.divide(diff, norm, out=np.zeros_like(diff), where=norm > 0)
    g = problem.weight * (coef @ x)  # (K, d_a, d_x)
    return np.asarray(g.reshape(etas.shape[0], -1), dtype=np.float64)


def _max_convex_on_ellipsoid(
    E: FloatArray, m: FloatArray, rho: FloatArray, G: FloatArray, center: FloatArray
) -> FloatArray:
    """Global maximizers of ``(η - center)ᵀ G (η - center)`` over ``(η - m)ᵀ E (η - m) ≤ ρ``.

    Batched over K problems (E (K, p, p) ≻ 0, m (K, p), ρ (K,) ≥ 0; G (p, p) ≻ 0 shared). With
    ``η = m + √ρ L⁻ᵀ u`` (``E = L Lᵀ``) it is the maximization of the convex
    ``uᵀG̃u + 2bᵀu`` over ``‖u‖ ≤ 1``, attained on ``‖u‖ = 1`` where ``(μI - G̃)u = b`` with
    ``μ ≥ λ_max(G̃)`` (S-lemma: this is necessary and sufficient for the global maximum). ``μ``
    solves the secular equation ``Σ β_i²/(μ - λ_i)² = 1`` (bisection); when ``b`` has no component
    on the top eigenspace and the rest has norm ≤ 1 (the hard case), ``μ = λ_max`` and the
    remaining norm goes along the top eigenvector.
    """
    L = np.linalg.cholesky(E)
    Linv = np.linalg.inv(L)
    sr = np.sqrt(rho)
    Gt = rho[:, None, None] * np.einsum("kij,jl,kml->kim", Linv, G, Linv)
    Gt = 0.5 * (Gt + np.transpose(Gt, (0, 2, 1)))
    b = sr[:, None] * np.einsum("kij,kj->ki", Linv, (m - center[None]) @ G)
    lam, V = np.linalg.eigh(Gt)
    beta = np.einsum("kji,kj->ki", V, b)
    lmax = lam[:, -1]
    top = lam >= (lmax - 1e-10 * np.maximum(lmax, 1e-300))[:, None]
    beta2 = beta**2
    bt2 = np.sum(np.where(top, beta2, 0.0), axis=1)
    gap = lmax[:, None] - lam
    with np.errstate(divide="ignore", invalid="ignore"):
        rest_u = np.where(top, 0.0, beta / np.where(top, 1.0, gap))
    s_rest = np.sum(rest_u**2, axis=1)
    bnorm = np.sqrt(np.sum(beta2, axis=1))
    hard = (np.sqrt(bt2) <= 1e-13 * (bnorm + lmax + 1e-300)) & (s_rest <= 1.0)
    lo = lmax + np.sqrt(bt2)
    hi = lmax + bnorm
    hi = np.maximum(hi, lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        den = mid[:, None] - lam
        with np.errstate(divide="ignore", invalid="ignore"):
            terms = np.where(beta2 > 0, beta2 / np.where(den > 0, den, 1e-300) ** 2, 0.0)
        phi = np.sum(terms, axis=1)
        big = phi > 1.0
        lo = np.where(big, mid, lo)
        hi = np.where(big, hi, mid)
        if np.all(hi - lo <= 4e-16 * np.abs(hi)):
            break
    mu = 0.5 * (lo + hi)
    den = mu[:, None] - lam
    with np.errstate(divide="ignore", invalid="ignore"):
        u_eig = np.where(beta2 > 0, beta / np.where(den > 0, den, 1e-300), 0.0)
    # Hard case: μ = λ_max, fill the unit norm along the (first) top eigenvector.
    tau = np.sqrt(np.clip(1.0 - s_rest, 0.0, None))
    hard_u = rest_u.copy()
    hard_u[:, -1] += tau
    u_eig = np.where(hard[:, None], hard_u, u_eig)
    # The maximum lies on ‖u‖ = 1. Near the hard case μ - λ_i is at the rounding level of λ and
    # ‖u‖ can miss 1 by ~1e-3: renormalizing keeps η* exactly on the ellipsoid (feasible).
    norm = np.linalg.norm(u_eig, axis=1, keepdims=True)
    u_eig = np.divide(u_eig, norm, out=u_eig.copy(), where=norm > 0)
    u = np.einsum("kij,kj->ki", V, u_eig)
    eta = m + sr[:, None] * np.einsum("kji,kj->ki", Linv, u)  # L⁻ᵀ u
    return np.asarray(eta, dtype=np.float64)


def _exact_batch(
    problem: IRLProblem, omegas: FloatArray, slacks: FloatArray, *, ascent: bool = False
) -> _Batch:
    """Closed-form inner solutions for K points given their Q-weights ω (K, d_ω) and slacks
    (``ascent``: the W₂ sign-fixing ascent on the ellipsoid instead of a closed form)."""
    qd = problem.quadratic
    assert qd is not None
    K = omegas.shape[0]
    p = problem.n_params
    P = np.einsum("kw,wij->kij", omegas, qd.quad)
    E = -0.5 * (P + np.transpose(P, (0, 2, 1)))
    pl = omegas @ qd.lin
    c = omegas @ (qd.const - problem.expert_q_features) + slacks
    eig = np.linalg.eigvalsh(E)
    mag = np.abs(omegas) @ np.abs(qd.quad).reshape(qd.quad.shape[0], -1).max(axis=1)
    bounded = eig[:, 0] > 1e-12 * np.maximum(mag, 1e-300)

    values = np.full(K, math.inf)
    etas = np.zeros((K, p))
    status = np.full(K, STATUS_CODES["unbounded"], dtype=np.int8)
    multipliers = np.zeros(K)
    constraint = np.zeros(K)

    idx = np.flatnonzero(bounded)
    if idx.size:
        Eb = E[idx]
        m = 0.5 * np.linalg.solve(Eb, pl[idx][..., None])[..., 0]
        quad_m = np.einsum("ki,kij,kj->k", m, Eb, m)
        rho = quad_m + c[idx]
        qscale = (
            np.abs(omegas[idx]) @ (np.abs(qd.const) + np.abs(problem.expert_q_features))
            + np.abs(slacks[idx])
            + np.abs(quad_m)
        )
        infeasible = rho < -1e-10 * qscale
        rho = np.maximum(rho, 0.0)
        inf_idx = idx[infeasible]
        status[inf_idx] = STATUS_CODES["infeasible"]
        values[inf_idx] = _infeasible_value(problem)
        ok = ~infeasible
        fidx = idx[ok]
        if fidx.size:
            Ef, mf, rf = Eb[ok], m[ok], rho[ok]
            fval_known: FloatArray | None = None
            if p == 1:
                width = np.sqrt(rf / Ef[:, 0, 0])
                cand = np.stack([mf[:, 0] - width, mf[:, 0] + width], axis=1)  # (F, 2)
                fv = _f_linear(problem, cand.reshape(-1, 1)).reshape(-1, 2)
                pick = np.argmax(fv, axis=1)
                eta_star = cand[np.arange(cand.shape[0]), pick][:, None]
                fval_known = fv[np.arange(cand.shape[0]), pick]  # f at η*, already computed
            elif ascent:
                x = problem.policy_state_features
                assert x is not None
                eta_star = w2_ascent(x, problem.expert_actions[:, 0], problem.weight, Ef, mf, rf)
            elif problem.distance == "w2":
                assert problem.w2_candidates is not None
                eta_star = w2_max_on_ellipsoid(
                    problem.w2_candidates, Ef, mf, rf, problem.fitted_expert_eta
                )
            else:
                center = np.asarray(np.linalg.solve(qd.G, qd.h), dtype=np.float64)
                eta_star = _max_convex_on_ellipsoid(Ef, mf, rf, qd.G, center)
            fval = fval_known if fval_known is not None else _f_linear(problem, eta_star)
            dm = eta_star - mf
            grad_g = 2.0 * np.einsum("kij,kj->ki", Ef, dm)
            grad_f = _f_grad_linear(problem, eta_star)
            gg = np.sum(grad_g**2, axis=1)
            degenerate = rf <= 1e-14 * qscale[ok]
            with np.errstate(divide="ignore", invalid="ignore"):
                lam = np.where(
                    degenerate | (gg <= 0), math.inf, np.sum(grad_f * grad_g, axis=1) / gg
                )
            values[fidx] = fval
            etas[fidx] = eta_star
            status[fidx] = STATUS_CODES["optimal"]
            multipliers[fidx] = np.maximum(lam, 0.0)
            constraint[fidx] = np.einsum("ki,kij,kj->k", dm, Ef, dm) - rf
    return _Batch(values, etas, status, multipliers, constraint, -eig[:, 0])


# --------------------------------------------------------------------------------------------
# General solver: SLSQP with restarts.
# --------------------------------------------------------------------------------------------


def _q_action_gradient(problem: IRLProblem, actions: FloatArray, omega: FloatArray) -> FloatArray:
    """``∂(ψ(s, a)ᵀω)/∂a`` on D_IRL by central differences (one batched call of ψ): (n, d_a)."""
    n, d_a = actions.shape
    h = 1e-6 * (1.0 + np.abs(actions))
    blocks = []
    for i in range(d_a):
        e = np.zeros(d_a)
        e[i] = 1.0
        blocks.append(actions + h * e)
        blocks.append(actions - h * e)
    acts = np.vstack(blocks)
    states = np.tile(problem.irl_states, (2 * d_a, 1))
    q = (np.asarray(problem.q_features(states, acts), dtype=np.float64) @ omega).reshape(2 * d_a, n)
    return np.asarray((q[0::2] - q[1::2]).T / (2.0 * h), dtype=np.float64)


def _general(
    problem: IRLProblem, omega: FloatArray, slack: float, options: InnerOptions
) -> tuple[FloatArray | None, InnerStatus, str]:
    policy = problem.policy
    assert policy is not None
    S = problem.irl_states
    p = problem.n_params
    q_e = float(omega @ problem.expert_q_features)
    eta_e = problem.fitted_expert_eta
    w = problem.weight

    def f(eta: FloatArray) -> float:
        return problem.distance_value(eta)

    def f_grad(eta: FloatArray) -> FloatArray:
        diff = policy.action(eta, S) - problem.expert_actions
        if problem.distance == "w2_squared":
            coef = 2.0 * diff
        else:
            norm = np.sqrt(np.sum(diff**2, axis=1, keepdims=True))
            coef = np.divide(diff, norm, out=np.zeros_like(diff), where=norm > 0)
        return np.asarray(w * np.einsum("nia,ni->a", policy.jacobian(eta, S), coef))

    def neg_g(eta: FloatArray) -> float:
        return float(problem.learner_q_features(eta) @ omega - q_e + slack)

    def neg_g_grad(eta: FloatArray) -> FloatArray:
        dq = _q_action_gradient(problem, policy.action(eta, S), omega)
        return np.asarray(w * np.einsum("nia,ni->a", policy.jacobian(eta, S), dq))

    scale = 1.0 + float(np.max(np.abs(eta_e)))
    half = options.eta_bound * scale
    bounds = list(zip(eta_e - half, eta_e + half, strict=True))
    rng = np.random.default_rng(options.seed)
    sigmas = (0.1, 0.5, 2.0)
    starts = [eta_e.copy()]
    for i in range(options.n_restarts - 1):
        starts.append(eta_e + sigmas[i % 3] * scale * rng.standard_normal(p))
    qscale = abs(float(problem.learner_q_features(eta_e) @ omega)) + abs(q_e) + abs(slack) + 1e-300
    tol = options.feasibility_tol * qscale

    best_eta: FloatArray | None = None
    best_f = -math.inf
    for x0 in starts:
        res = scipy.optimize.minimize(
            lambda e: -f(e),
            x0,
            jac=lambda e: -f_grad(e),
            method="SLSQP",
            bounds=bounds,
            constraints=[{"type": "ineq", "fun": neg_g, "jac": neg_g_grad}],
            options={"maxiter": options.maxiter, "ftol": options.ftol},
        )
        x = np.asarray(res.x, dtype=np.float64)
        if not np.all(np.isfinite(x)) or neg_g(x) < -tol:
            continue
        fx = f(x)
        if fx > best_f:
            best_f, best_eta = fx, x
    if best_eta is None and neg_g(eta_e) >= -tol:
        best_eta = eta_e.copy()
    if best_eta is None:
        return None, "infeasible", _INFEASIBLE_REASON
    if np.any(np.abs(best_eta - eta_e) >= 0.999 * half):
        return (
            None,
            "unbounded",
            (
                f"the inner maximizer reached the search box |η - η^E| ≤ {half:.3g} "
                "(InnerOptions.eta_bound): " + _UNBOUNDED_REASON
            ),
        )
    return best_eta, "optimal", ""


def _general_multiplier(problem: IRLProblem, omega: FloatArray, eta: FloatArray) -> float:
    policy = problem.policy
    assert policy is not None
    S = problem.irl_states
    diff = policy.action(eta, S) - problem.expert_actions
    if problem.distance == "w2_squared":
        coef = 2.0 * diff
    else:
        norm = np.sqrt(np.sum(diff**2, axis=1, keepdims=True))
        coef = np.divide(diff, norm, out=np.zeros_like(diff), where=norm > 0)
    J = policy.jacobian(eta, S)
    grad_f = problem.weight * np.einsum("nia,ni->a", J, coef)
    dq = _q_action_gradient(problem, policy.action(eta, S), omega)
    grad_g = -problem.weight * np.einsum("nia,ni->a", J, dq)
    gg = float(grad_g @ grad_g)
    scale = float(np.sum(np.abs(J)) * np.max(np.abs(dq)) * problem.weight) + 1e-300
    if gg <= (1e-10 * scale) ** 2:
        return math.inf
    return max(float(grad_f @ grad_g) / gg, 0.0)


# --------------------------------------------------------------------------------------------
# Public single-point API.
# --------------------------------------------------------------------------------------------


def _solve(
    problem: IRLProblem,
    theta: FloatArray,
    gamma: float,
    eq: ExpertQ,
    solver: ResolvedSolver,
    options: InnerOptions,
) -> InnerSolution:
    omega = eq.omega(theta)
    slack = float(problem.slack_value(gamma))
    if solver in ("exact", "ascent"):
        b = _exact_batch(problem, omega[None], np.array([slack]), ascent=solver == "ascent")
        return _batch_solution(problem, b, 0, theta, gamma, solver)
    eta, status, reason = _general(problem, omega, slack, options)
    if status == "optimal":
        assert eta is not None
        lam = _general_multiplier(problem, omega, eta)
        g_val = -float(
            problem.learner_q_features(eta) @ omega - omega @ problem.expert_q_features + slack
        )
        note = (
            "the constraint gradient vanishes at η*: F is not differentiable here"
            if math.isinf(lam)
            else ""
        )
        return InnerSolution(
            theta, gamma, problem.distance_value(eta), eta, "optimal", note, lam, g_val, "general"
        )
    value = math.inf if status == "unbounded" else _infeasible_value(problem)
    if status == "infeasible":
        reason += _infeasible_note(problem)
    return InnerSolution(theta, gamma, value, None, status, reason, 0.0, 0.0, "general")


def _batch_solution(
    problem: IRLProblem, b: _Batch, i: int, theta: FloatArray, gamma: float, solver: str
) -> InnerSolution:
    """The :class:`InnerSolution` of row ``i`` of a closed-form batch."""
    code = int(b.status[i])
    if code == STATUS_CODES["optimal"]:
        lam = float(b.multipliers[i])
        note = (
            "the feasible set is the single point η^E (no slack, expert greedy): F is not "
            "differentiable here"
            if math.isinf(lam)
            else ""
        )
        return InnerSolution(
            theta,
            gamma,
            float(b.values[i]),
            b.etas[i].copy(),
            "optimal",
            note,
            lam,
            float(b.constraint[i]),
            solver,
        )
    if code == STATUS_CODES["unbounded"]:
        reason = (
            f"{_UNBOUNDED_REASON}; largest curvature of agg_s Q̂(s, π_η(s)) in η is "
            f"{float(b.max_curvature[i]):.4g} ≥ 0"
        )
        return InnerSolution(theta, gamma, math.inf, None, "unbounded", reason, 0.0, 0.0, solver)
    return InnerSolution(
        theta,
        gamma,
        _infeasible_value(problem),
        None,
        "infeasible",
        _INFEASIBLE_REASON + _infeasible_note(problem),
        0.0,
        0.0,
        solver,
    )


def _solve_many(
    problem: IRLProblem,
    thetas: Sequence[FloatArray],
    gammas: Sequence[float],
    eqs: Sequence[ExpertQ],
    solver: ResolvedSolver,
    options: InnerOptions,
) -> list[InnerSolution]:
    """:func:`_solve` at K points ``(θ_k, γ_k)``; one closed-form batch for the exact solvers
    (the same numbers as K single calls, to rounding), one point at a time otherwise."""
    if solver not in ("exact", "ascent") or len(thetas) <= 1:
        return [
            _solve(problem, t, g, eq, solver, options)
            for t, g, eq in zip(thetas, gammas, eqs, strict=True)
        ]
    omegas = np.stack([eq.omega(t) for t, eq in zip(thetas, eqs, strict=True)])
    slacks = np.array([float(problem.slack_value(g)) for g in gammas])
    b = _exact_batch(problem, omegas, slacks, ascent=solver == "ascent")
    return [
        _batch_solution(problem, b, i, t, g, solver)
        for i, (t, g) in enumerate(zip(thetas, gammas, strict=True))
    ]


def _infeasible_note(problem: IRLProblem) -> str:
    if problem.infeasible_as == "exclude":
        return ", reported as F = +∞ (infeasible_as='exclude')"
    return ", reported as F = -∞ (infeasible_as='sup')"


def potential(
    problem: IRLProblem,
    theta: Any,
    gamma: float,
    *,
    solver: SolverName = "auto",
    options: InnerOptions | None = None,
) -> InnerSolution:
    """``F(θ, γ) = max_{η: g ≤ 0} f(η)`` (3.55) with its maximizer, status and KKT multiplier.

    ``γ`` may be any discount in [0, 1) (the outer problem restricts it to ``[0, γ_max]``);
    ``θ`` any vector of d_θ weights (the potential is defined off the set Θ too).
    """
    t = problem.check_theta(theta)
    g = check_discount(gamma)
    which = resolve_solver(problem, solver)
    return _solve(problem, t, g, expert_q(problem, g), which, options or InnerOptions())


def _gradient_from(problem: IRLProblem, sol: InnerSolution, eq: ExpertQ) -> PotentialGradient:
    return _gradients_from(problem, [sol], [eq])[0]


def _gradients_from(
    problem: IRLProblem, sols: Sequence[InnerSolution], eqs: Sequence[ExpertQ]
) -> list[PotentialGradient]:
    """Envelope gradients (3.56) at several inner solutions; the learner's Q features
    ``agg_s ψ(s, π_η*(s))`` of all of them come from one batched call of ψ."""
    zeros = np.zeros(problem.reward_dim)
    out: list[PotentialGradient] = [PotentialGradient(s, zeros, 0.0, False) for s in sols]
    idx = [i for i, s in enumerate(sols) if s.finite and not math.isinf(s.multiplier)]
    if not idx:
        return out
    n = problem.irl_states.shape[0]
    acts = np.concatenate([problem.actions(sols[i].eta) for i in idx])
    states = problem.irl_states if len(idx) == 1 else np.tile(problem.irl_states, (len(idx), 1))
    psi = _call_features("Q features ψ", problem.q_features, states, acts, problem.q_dim)
    learner = problem.weight * psi.reshape(len(idx), n, -1).sum(axis=1)
    for row, i in enumerate(idx):
        sol, eq = sols[i], eqs[i]
        dpsi = np.asarray(learner[row], dtype=np.float64) - problem.expert_q_features
        dg_dtheta = -eq.weights.T @ dpsi
        dg_dgamma = -float(dpsi @ (eq.weights_dgamma @ sol.theta)) - float(
            problem.slack_dgamma(sol.gamma)
        )
        lam = sol.multiplier
        out[i] = PotentialGradient(sol, -lam * dg_dtheta, -lam * dg_dgamma, True)
    return out


def potential_gradient(
    problem: IRLProblem,
    theta: Any,
    gamma: float,
    *,
    solver: SolverName = "auto",
    options: InnerOptions | None = None,
) -> PotentialGradient:
    """``F`` and ``(dF/dθ, dF/dγ)`` at one point by the envelope theorem (3.56, SPEC §5).

    ``dF/dθ = -λ* ∂g/∂θ`` and ``dF/dγ = -λ* ∂g/∂γ``, with ``∂g/∂γ`` through the derivative of the
    LSTDQ solution ``dω/dγ = Â⁻¹(ΨᵀΨ'/n)ω`` and of the ε terms. Not differentiable (zeros,
    ``differentiable=False``) where ``F`` is infinite or the feasible set is a single point.
    """
    t = problem.check_theta(theta)
    g = check_discount(gamma)
    which = resolve_solver(problem, solver)
    eq = expert_q(problem, g)
    sol = _solve(problem, t, g, eq, which, options or InnerOptions())
    return _gradient_from(problem, sol, eq)
