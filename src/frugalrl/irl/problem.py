"""The sample-aware IRL problem (thesis §3.4.2, eqs. 3.52-3.55) and its per-γ expert Q-function.

:class:`IRLProblem` gathers everything the min-max program (3.55) needs and validates it once:

    min_{θ ∈ Θ, γ ∈ [0, γ_max]}  F(θ, γ),    F(θ, γ) = max_{η : g(θ, γ, η) ≤ 0} f(η),
    f(η)        = agg_{s ∈ D_IRL} W₂(π^E(s), π_η(s))                                  (3.55, 3.38)
    -g(θ, γ, η) = agg_{s ∈ D_IRL} [Q̂_N(s, π_η(s)) - Q̂_N(s, π^E(s))] + κ·2(ε₁(M, γ) + ε₂(N, γ))
    ε(n, γ)     = γ c / ((1 - γ) √n)                                                    (3.52)

with the reward ``r_θ(s, a) = φ(s, a)ᵀθ`` and ``Q̂_N = ψᵀω`` the LSTDQ estimate of the expert's
Q-function under ``(r_θ, γ)`` on ``D_LSTD`` (§3.4.2.4). LSTDQ is linear in the reward, so for each
γ a single factorization gives the (d_ω, d_θ) matrix ``W(γ) = Â(γ)⁻¹ ΨᵀΦ/n`` with
``ω(θ, γ) = W(γ) θ`` (:func:`expert_q`), and ``dW/dγ = Â⁻¹ (ΨᵀΨ'/n) W`` for the outer gradient.

Interpretation choices (SPEC §5, measured in ``docs/irl.md``), each a field of the problem:
``aggregate`` (``agg`` = sum or mean over D_IRL), ``slack`` (``κ = 1``: one ``2(ε₁+ε₂)`` as printed
in (3.55); ``κ = |D_IRL|`` with a sum: the per-state bound of (3.45)-(3.51) applied at every state),
``distance`` (W₂ as printed in (3.55) or W₂² as in (3.38)), and ``infeasible_as`` (what an empty
inner feasible set is worth to the outer minimization).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

import numpy as np
import scipy.optimize

from frugalrl._validation import FloatArray, as_float_array, check_discount, check_rows
from frugalrl.data.types import Triplets
from frugalrl.errors import (
    EmptyDataError,
    FrugalError,
    IllConditionedError,
    NonFiniteError,
    ParameterError,
    ShapeError,
)
from frugalrl.irl.features import StateActionFeatureFn
from frugalrl.irl.policies import ExpertPolicy, LinearPolicyClass, ParametricPolicy
from frugalrl.irl.validation import (
    DEFAULT_VALIDATION_TOL,
    IRLValidation,
    LinearDynamics,
    PolicyOracle,
    validate_reward,
)
from frugalrl.irl.w2 import w2_vertices
from frugalrl.rl.lstdq import MAX_CONDITION

__all__ = [
    "Aggregate",
    "Distance",
    "ExpertQ",
    "IRLProblem",
    "InfeasibleAs",
    "QuadraticInEta",
    "SlackScaling",
    "ThetaSet",
    "epsilon",
    "epsilon_dgamma",
    "expert_q",
    "expert_q_batch",
    "project_ball",
    "project_gamma",
    "project_simplex",
    "project_theta",
]

Aggregate = Literal["sum", "mean"]
Distance = Literal["w2", "w2_squared"]
SlackScaling = Literal["once", "per_state"]
ThetaSet = Literal["simplex", "ball"]
InfeasibleAs = Literal["exclude", "sup"]

#: Relative tolerance for "the expert is a member of the learner's policy class".
REPRESENTABLE_RTOL = 1e-8


def epsilon(n: float, gamma: Any, c: float) -> Any:
    """Sample-complexity bound ``ε(n, γ) = γ c / ((1 - γ) √n)`` (3.52); ``n = ∞`` gives 0.

    ``gamma`` may be a float or an array of discounts in [0, 1).
    """
    if isinstance(gamma, float):  # the solver's hot path: the same IEEE operations, no arrays
        if not (math.isfinite(gamma) and 0.0 <= gamma < 1.0):
            raise ParameterError(f"gamma must lie in [0, 1), got {gamma!r}")
        _check_n_c(n, c)
        return 0.0 if math.isinf(n) else gamma * c / ((1.0 - gamma) * math.sqrt(n))
    g = np.asarray(gamma, dtype=np.float64)
    if np.any(~np.isfinite(g)) or np.any(g < 0) or np.any(g >= 1):
        raise ParameterError(f"gamma must lie in [0, 1), got {gamma!r}")
    _check_n_c(n, c)
    out = np.zeros_like(g) if math.isinf(n) else g * c / ((1.0 - g) * math.sqrt(n))
    return float(out) if out.ndim == 0 else out


def _check_n_c(n: float, c: float) -> None:
    if not n > 0:
        raise ParameterError(f"the sample count n must be > 0, got {n!r}")
    if c <= 0 or not math.isfinite(c):
        raise ParameterError(f"the constant c must be a finite number > 0, got {c!r}")


def epsilon_dgamma(n: float, gamma: Any, c: float) -> Any:
    """``dε/dγ = c / ((1 - γ)² √n)`` of (3.52); 0 for ``n = ∞``."""
    epsilon(n, gamma, c)  # validation
    if isinstance(gamma, float):
        return 0.0 if math.isinf(n) else c / ((1.0 - gamma) ** 2 * math.sqrt(n))
    g = np.asarray(gamma, dtype=np.float64)
    out = np.zeros_like(g) if math.isinf(n) else c / ((1.0 - g) ** 2 * math.sqrt(n))
    return float(out) if out.ndim == 0 else out


def project_simplex(theta: Any) -> FloatArray:
    """Euclidean projection onto the probability simplex ``{θ ≥ 0, Σθ = 1}``, row-wise.

    The thesis normalizes the reward weights to sum to 1 (§3.4.3.1); with ``θ ≥ 0`` this is the
    simplex. Sort-based algorithm (Held, Wolfe & Crowder; Duchi et al. 2008).
    """
    v = as_float_array("theta", theta, ndim=(1, 2))
    single = v.ndim == 1
    v2 = v.reshape(1, -1) if single else v
    d = v2.shape[1]
    if d == 0:
        raise ShapeError("theta must have at least one component")
    u = -np.sort(-v2, axis=1)
    css = np.cumsum(u, axis=1) - 1.0
    idx = np.arange(1, d + 1)
    cond = u - css / idx > 0
    rho = (d - 1) - np.argmax(cond[:, ::-1], axis=1)
    tau = css[np.arange(v2.shape[0]), rho] / (rho + 1)
    out = np.maximum(v2 - tau[:, None], 0.0)
    return np.asarray(out[0] if single else out, dtype=np.float64)


def project_ball(theta: Any, radius: float = 1.0) -> FloatArray:
    """Euclidean projection onto the ball ``‖θ‖₂ ≤ radius``, row-wise."""
    v = as_float_array("theta", theta, ndim=(1, 2))
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.asarray(v * np.minimum(1.0, radius / np.maximum(norm, 1e-300)), dtype=np.float64)


def project_theta(theta: Any, theta_set: ThetaSet) -> FloatArray:
    """Projection onto the reward-weight set ``Θ`` (``"simplex"`` or ``"ball"``)."""
    if theta_set == "simplex":
        return project_simplex(theta)
    if theta_set == "ball":
        return project_ball(theta)
    raise ParameterError(f"theta_set must be 'simplex' or 'ball', got {theta_set!r}")


def project_gamma(gamma: float, gamma_max: float) -> float:
    """Projection onto ``[0, γ_max]`` (the ``proj_[0,1)`` of (3.57))."""
    return float(min(max(float(gamma), 0.0), gamma_max))


def _rows(name: str, x: Any, *, allow_empty: bool = True) -> FloatArray:
    arr = as_float_array(name, x, ndim=(1, 2), allow_empty=allow_empty)
    return arr.reshape(-1, 1) if arr.ndim == 1 else arr


def _call_expert(
    expert: ExpertPolicy, states: FloatArray, action_dim: int, where: str
) -> FloatArray:
    try:
        raw = expert(states)
    except FrugalError:
        raise
    except Exception as exc:  # the user's callable failed: say where, keep the cause
        raise ParameterError(f"the expert policy failed on the {where} states: {exc}") from exc
    a = np.asarray(raw, dtype=np.float64)
    if a.ndim == 1 and action_dim == 1:
        a = a.reshape(-1, 1)
    if a.shape != (states.shape[0], action_dim):
        raise ShapeError(
            f"the expert policy returned shape {a.shape} on {states.shape[0]} {where} states; "
            f"expected ({states.shape[0]}, {action_dim}) (one action row per state)"
        )
    if not np.all(np.isfinite(a)):
        raise NonFiniteError(
            f"the expert policy returned NaN or infinite actions on the {where} states"
        )
    return a


def _call_features(
    name: str, fn: StateActionFeatureFn, s: FloatArray, a: FloatArray, dim: int | None
) -> FloatArray:
    try:
        raw = fn(s, a)
    except FrugalError:
        raise
    except Exception as exc:
        raise ParameterError(f"the {name} failed on a batch of {s.shape[0]} rows: {exc}") from exc
    x = np.asarray(raw, dtype=np.float64)
    x = x.reshape(-1, 1) if x.ndim == 1 else x
    if x.ndim != 2 or x.shape[0] != s.shape[0]:
        raise ShapeError(
            f"the {name} returned shape {np.shape(raw)} for {s.shape[0]} rows; expected "
            f"({s.shape[0]}, d)"
        )
    if dim is not None and x.shape[1] != dim:
        raise ShapeError(f"the {name} returned {x.shape[1]} columns here but {dim} elsewhere")
    if x.shape[1] == 0:
        raise ShapeError(f"the {name} returned no columns")
    if not np.all(np.isfinite(x)):
        raise NonFiniteError(f"the {name} returned NaN or infinite values")
    return x


@dataclass(frozen=True, eq=False)
class QuadraticInEta:
    """Exact polynomial form of the D_IRL aggregates when ``π_η`` is linear and ``ψ`` quadratic in
    the action: ``agg_s ψ_k(s, π_η(s)) = const_k + lin_k·η + ηᵀ quad_k η`` and
    ``agg_s ‖π_η(s) - π^E(s)‖² = ηᵀ G η - 2 hᵀη + f_const`` (the basis of the closed-form inner
    solver)."""

    const: FloatArray
    """(d_ω,) constant part."""
    lin: FloatArray
    """(d_ω, d_η) linear part."""
    quad: FloatArray
    """(d_ω, d_η, d_η) symmetric quadratic part."""
    G: FloatArray
    """(d_η, d_η) positive-definite Gram matrix of the squared action distance."""
    h: FloatArray
    """(d_η,) linear part of the squared action distance."""
    f_const: float
    """Constant part of the squared action distance."""


def _quadratic_in_action(
    psi_fn: StateActionFeatureFn,
    states: FloatArray,
    expert_actions: FloatArray,
    d_omega: int,
) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """Per-state coefficients ``ψ(s, a) = c_s + L_s a + aᵀ M_s a`` identified from a few exact
    evaluations and checked at two other actions; ``None`` if ``ψ`` is not quadratic in ``a``."""
    n, d_a = expert_actions.shape
    h = max(1.0, float(np.sqrt(np.mean(expert_actions**2))))
    eye = np.eye(d_a) * h
    iu, ju = np.triu_indices(d_a, k=1)
    probe_rng = np.random.default_rng(20240611)  # fixed probes: deterministic identification
    check = probe_rng.uniform(-2.0, 2.0, size=(n, d_a)) * h
    blocks = [np.zeros((n, d_a))]
    blocks += [np.broadcast_to(eye[i], (n, d_a)) for i in range(d_a)]
    blocks += [np.broadcast_to(-eye[i], (n, d_a)) for i in range(d_a)]
    blocks += [np.broadcast_to(eye[i] + eye[j], (n, d_a)) for i, j in zip(iu, ju, strict=True)]
    blocks += [expert_actions, check]
    acts = np.vstack(blocks)
    vals = _call_features(
        "Q features ψ", psi_fn, np.tile(states, (len(blocks), 1)), acts, d_omega
    ).reshape(len(blocks), n, d_omega)
    c = vals[0]
    plus, minus = vals[1 : 1 + d_a], vals[1 + d_a : 1 + 2 * d_a]
    L = np.transpose((plus - minus) / (2.0 * h), (1, 2, 0))  # (n, d_ω, d_a)
    M = np.zeros((n, d_omega, d_a, d_a))
    diag = ((plus + minus) / 2.0 - c) / h**2  # (d_a, n, d_ω)
    for i in range(d_a):
        M[:, :, i, i] = diag[i]
    for k, (ii, jj) in enumerate(zip(iu.tolist(), ju.tolist(), strict=True)):
        cross = (vals[1 + 2 * d_a + k] - plus[ii] - plus[jj] + c) / (2.0 * h**2)
        M[:, :, ii, jj] = cross
        M[:, :, jj, ii] = cross
    scale = 1.0 + float(np.max(np.abs(vals)))
    for a_chk, v_chk in ((expert_actions, vals[-2]), (check, vals[-1])):
        recon = c + np.einsum("nki,ni->nk", L, a_chk) + np.einsum("ni,nkij,nj->nk", a_chk, M, a_chk)
        if np.max(np.abs(recon - v_chk)) > 1e-7 * scale:
            return None
    return c, L, M


def _checked_data(problem: IRLProblem) -> tuple[Triplets, FloatArray]:
    """Check the user callables and both datasets of ``problem``.

    Returns ``D_LSTD`` as :class:`Triplets` (a plain tuple is converted) and a read-only copy of
    the ``D_IRL`` states as (n_IRL, d_s) rows.
    """
    if not callable(problem.expert):
        raise ParameterError("expert must be a callable states (n, d_s) -> actions (n, d_a)")
    for name in ("reward_features", "q_features"):
        if not callable(getattr(problem, name)):
            raise ParameterError(f"{name} must be a callable (states, actions) -> (n, d)")
    lstd = problem.lstd
    if isinstance(lstd, tuple):
        lstd = Triplets(*lstd)
    if not isinstance(lstd, Triplets):
        raise ParameterError(
            "lstd must be a frugalrl.data.Triplets (obs, acts, next_obs) or such a tuple"
        )
    if len(lstd) == 0:
        raise EmptyDataError("D_LSTD is empty: LSTDQ needs at least one transition")
    irl = _rows("irl_states", problem.irl_states)
    if irl.shape[0] == 0:
        raise EmptyDataError("D_IRL is empty: f and g of (3.55) need at least one state")
    d_s = lstd.obs_dim
    if irl.shape[1] != d_s:
        raise ShapeError(f"irl_states have {irl.shape[1]} columns but D_LSTD states have {d_s}")
    irl = irl.copy()
    irl.setflags(write=False)
    return lstd, irl


def _checked_scalars(problem: IRLProblem, n_irl: int) -> dict[str, Any]:
    """Check the interpretation choices and the scalar settings of ``problem``.

    Returns the normalized ``gamma_max``, ``N`` (``n_irl`` when omitted), ``M``, ``c1``, ``c2``
    (``c1`` when omitted) and ``lstd_ridge``, by field name.
    """
    for name, allowed in (
        ("aggregate", Aggregate),
        ("slack", SlackScaling),
        ("distance", Distance),
        ("theta_set", ThetaSet),
        ("infeasible_as", InfeasibleAs),
    ):
        if getattr(problem, name) not in get_args(allowed):
            raise ParameterError(
                f"{name} must be one of {get_args(allowed)}, got {getattr(problem, name)!r}"
            )
    gamma_max = check_discount(problem.gamma_max, name="gamma_max")
    n = n_irl if problem.N is None else problem.N
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n <= 0:
        raise ParameterError(f"N (IRL sample count of ε₂) must be an integer >= 1, got {n!r}")
    m = float(problem.M)
    if not m > 0 or math.isnan(m):
        raise ParameterError(f"M (forward sample budget of ε₁) must be > 0 or math.inf, got {m!r}")
    c2 = problem.c1 if problem.c2 is None else problem.c2
    for name, c in (("c1", problem.c1), ("c2", c2)):
        if not (math.isfinite(float(c)) and float(c) > 0):
            raise ParameterError(f"{name} must be a finite number > 0, got {c!r}")
    ridge = float(problem.lstd_ridge)
    if not (math.isfinite(ridge) and ridge >= 0):
        raise ParameterError(f"lstd_ridge must be a finite number >= 0, got {problem.lstd_ridge!r}")
    return {
        "gamma_max": gamma_max,
        "N": int(n),
        "M": m,
        "c1": float(problem.c1),
        "c2": float(c2),
        "lstd_ridge": ridge,
    }


def _check_validation_inputs(problem: IRLProblem, d_s: int, d_a: int) -> None:
    """Check what validates a result (``validation_note``, ``dynamics`` for ``d_s``-D states and
    ``d_a``-D actions, ``policy_oracle``, ``validation_tol``)."""
    if problem.validation_note is not None and not isinstance(problem.validation_note, str):
        raise ParameterError("validation_note must be a string or None")
    dynamics = problem.dynamics
    if dynamics is not None:
        if not isinstance(dynamics, LinearDynamics):
            raise ParameterError("dynamics must be a frugalrl.irl.LinearDynamics or None")
        if (dynamics.state_dim, dynamics.action_dim) != (d_s, d_a):
            raise ShapeError(
                f"dynamics are for {dynamics.state_dim}-D states and "
                f"{dynamics.action_dim}-D actions, the data have {d_s} and {d_a}"
            )
    if problem.policy_oracle is not None and not callable(problem.policy_oracle):
        raise ParameterError("policy_oracle must be a callable (theta, gamma) -> policy")
    tol = problem.validation_tol
    if isinstance(tol, bool) or not (math.isfinite(float(tol)) and float(tol) > 0):
        raise ParameterError(f"validation_tol must be a finite number > 0, got {tol!r}")


def _checked_policy(
    policy: ParametricPolicy | None, d_s: int, d_a: int
) -> tuple[ParametricPolicy, int]:
    """The learner class (``LinearPolicyClass.identity`` when ``policy`` is None), checked
    against ``d_a``-D actions, and its number of parameters."""
    policy = policy if policy is not None else LinearPolicyClass.identity(d_s, d_a)
    if not isinstance(policy, ParametricPolicy):
        raise ParameterError(
            "policy must follow the ParametricPolicy protocol (n_params, action_dim, "
            "action(eta, states), jacobian(eta, states))"
        )
    if policy.action_dim != d_a:
        raise ShapeError(
            f"the learner policy has action_dim {policy.action_dim} but D_LSTD actions have "
            f"{d_a} columns"
        )
    p = int(policy.n_params)
    if p < 1:
        raise ParameterError("the learner policy must have at least one parameter")
    return policy, p


def _checked_info(info: Any) -> dict[str, Any]:
    """A copy of ``info`` as a dict, checked to be JSON-able without NaN/inf."""
    try:
        out = dict(info)
        json.dumps(out, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"info must be a JSON-able mapping without NaN/inf: {exc}") from None
    return out


def _lstd_features(
    problem: IRLProblem, lstd: Triplets, next_actions: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """LSTDQ features on ``D_LSTD``: ``Ψ = ψ(s, a)``, ``Ψ' = ψ(s', π^E(s'))`` (0 at terminal
    ``s'``), and the moments ``ΨᵀΦ/n`` and ``ΨᵀΨ'/n``, in that order."""
    psi_fn = problem.q_features
    psi = _call_features("Q features ψ", psi_fn, lstd.obs, lstd.acts, None)
    psi_next = _call_features("Q features ψ", psi_fn, lstd.next_obs, next_actions, psi.shape[1])
    if problem.lstd_terminated is not None:
        term = np.asarray(problem.lstd_terminated, dtype=bool).reshape(-1)
        check_rows("lstd_terminated", term, len(lstd))
        psi_next = np.where(term[:, None], 0.0, psi_next)
    phi = _call_features("reward features φ", problem.reward_features, lstd.obs, lstd.acts, None)
    n_l = psi.shape[0]
    return psi, psi_next, psi.T @ phi / n_l, psi.T @ psi_next / n_l


def _policy_state_features(policy: ParametricPolicy, states: FloatArray) -> FloatArray | None:
    """State features of a linear learner class on ``states`` (``None`` for another class),
    checked to have full column rank."""
    if not isinstance(policy, LinearPolicyClass):
        return None
    x = policy.state_features(states)
    rank = int(np.linalg.matrix_rank(x))
    if rank < x.shape[1]:
        raise IllConditionedError(
            f"the learner's state features on D_IRL have rank {rank} < {x.shape[1]}: "
            "some policy parameters do not change any action on D_IRL; add D_IRL states "
            "or remove features"
        )
    return x


def _expert_parameters(
    expert_eta: Any,
    policy: ParametricPolicy,
    states: FloatArray,
    actions: FloatArray,
    x: FloatArray | None,
    p: int,
) -> FloatArray:
    """The expert's ``p`` parameters in the learner's class: ``expert_eta`` when given, else the
    least-squares fit of ``actions`` on ``states`` (closed form on the state features ``x`` of a
    linear class)."""
    if expert_eta is not None:
        eta = as_float_array("expert_eta", expert_eta).reshape(-1)
        if eta.size != p:
            raise ShapeError(f"expert_eta has {eta.size} entries, the policy class has {p}")
        return eta
    if x is not None:
        coef, *_ = np.linalg.lstsq(x, actions, rcond=None)
        return np.asarray(coef.T.reshape(-1), dtype=np.float64)

    def resid(eta: FloatArray) -> FloatArray:
        return (policy.action(eta, states) - actions).reshape(-1)

    def jac(eta: FloatArray) -> FloatArray:
        return policy.jacobian(eta, states).reshape(-1, p)

    fit = scipy.optimize.least_squares(resid, np.zeros(p), jac=jac, xtol=1e-14, ftol=1e-14)
    return np.asarray(fit.x, dtype=np.float64)


def _expert_fit(
    policy: ParametricPolicy, eta: FloatArray, states: FloatArray, actions: FloatArray
) -> tuple[float, bool]:
    """RMS difference between the expert's ``actions`` and ``π_eta`` on ``states``, and whether
    it is within :data:`REPRESENTABLE_RTOL` (the expert is in the learner's class)."""
    resid = policy.action(eta, states) - actions
    rms = float(np.sqrt(np.mean(resid**2)))
    scale = float(np.sqrt(np.mean(actions**2)))
    return rms, bool(rms <= REPRESENTABLE_RTOL * (1.0 + scale))


def _quadratic_in_eta(
    psi_fn: StateActionFeatureFn,
    states: FloatArray,
    expert_actions: FloatArray,
    x: FloatArray,
    weight: float,
    d_omega: int,
    p: int,
) -> QuadraticInEta | None:
    """The closed-form coefficients of a linear learner with ``p`` parameters and state features
    ``x`` on ``states``, aggregated with ``weight`` per state; ``None`` if ``ψ`` is not quadratic
    in the action."""
    coeffs = _quadratic_in_action(psi_fn, states, expert_actions, d_omega)
    if coeffs is None:
        return None
    c, L, Mq = coeffs
    d_a = expert_actions.shape[1]
    lin = weight * np.einsum("nki,nj->kij", L, x).reshape(d_omega, p)
    q4 = weight * np.einsum("nkil,nj,nm->kijlm", Mq, x, x)
    quad_t = q4.reshape(d_omega, p, p)
    quad_t = 0.5 * (quad_t + np.transpose(quad_t, (0, 2, 1)))
    gram = weight * x.T @ x
    G = np.asarray(np.kron(np.eye(d_a), gram), dtype=np.float64)
    return QuadraticInEta(
        const=weight * c.sum(axis=0),
        lin=lin,
        quad=quad_t,
        G=G,
        h=weight * (expert_actions.T @ x).reshape(-1),
        f_const=float(weight * np.sum(expert_actions**2)),
    )


def _readonly(value: Any) -> FloatArray:
    """A read-only float64 copy of ``value``."""
    out = np.array(value, dtype=np.float64)
    out.setflags(write=False)
    return out


def _derived_fields(problem: IRLProblem, lstd: Triplets, irl: FloatArray) -> dict[str, Any]:
    """The derived fields of ``problem`` (and its checked ``policy``) by name, computed from the
    checked datasets ``lstd`` and ``irl``; the arrays are read-only."""
    d_s, d_a = lstd.obs_dim, lstd.act_dim
    a_next = _call_expert(problem.expert, lstd.next_obs, d_a, "D_LSTD next")
    a_irl = _call_expert(problem.expert, irl, d_a, "D_IRL")
    psi, psi_next, B, C = _lstd_features(problem, lstd, a_next)
    d_omega = psi.shape[1]
    n_i = irl.shape[0]
    weight = 1.0 if problem.aggregate == "sum" else 1.0 / n_i
    kappa = float(n_i) if (problem.aggregate == "sum" and problem.slack == "per_state") else 1.0
    psi_e = _call_features("Q features ψ", problem.q_features, irl, a_irl, d_omega)
    policy, p = _checked_policy(problem.policy, d_s, d_a)
    x_irl = _policy_state_features(policy, irl)
    eta_e = _expert_parameters(problem.expert_eta, policy, irl, a_irl, x_irl, p)
    rms, representable = _expert_fit(policy, eta_e, irl, a_irl)
    quad = None
    if x_irl is not None:
        quad = _quadratic_in_eta(problem.q_features, irl, a_irl, x_irl, weight, d_omega, p)
    out: dict[str, Any] = {"policy": policy}
    for name, value in (
        ("psi", psi),
        ("psi_next", psi_next),
        ("lstd_reward_moments", B),
        ("lstd_cross_moments", C),
        ("expert_actions", a_irl),
        ("expert_q_features", weight * psi_e.sum(axis=0)),
        ("fitted_expert_eta", eta_e),
    ):
        out[name] = _readonly(value)
    cands = None
    if x_irl is not None:
        x_irl.setflags(write=False)
        if quad is not None and d_a == 1 and p >= 2 and problem.distance == "w2" and representable:
            cands = w2_vertices(x_irl, weight)
            if cands is not None:
                cands.setflags(write=False)
    return out | {
        "policy_state_features": x_irl,
        "quadratic": quad,
        "w2_candidates": cands,
        "state_dim": d_s,
        "action_dim": d_a,
        "reward_dim": int(B.shape[1]),
        "q_dim": int(d_omega),
        "n_params": p,
        "weight": weight,
        "slack_scale": kappa,
        "expert_residual": rms,
        "expert_representable": representable,
    }


@dataclass(frozen=True, eq=False)
class IRLProblem:
    """A sample-aware IRL problem (3.55), validated on construction.

    Build the thesis settings with :func:`frugalrl.irl.scalar_lqg_irl_problem` /
    :func:`frugalrl.irl.lqg_irl_problem`. The arrays every solver needs (features on both
    datasets, LSTDQ moments, the expert's actions on D_IRL, the closed-form coefficients) are
    computed once here and stored read-only in the derived fields.
    """

    expert: ExpertPolicy
    """Deterministic expert ``π^E``: states (n, d_s) → actions (n, d_a)."""
    lstd: Triplets
    """``D_LSTD`` transitions ``(s, a, s')`` for LSTDQ (rewards come from ``φ``, none needed)."""
    irl_states: FloatArray
    """(n_IRL, d_s) states of ``D_IRL`` for ``f`` and ``g``."""
    reward_features: StateActionFeatureFn
    """Reward features ``φ``: (s, a) → (n, d_θ); the reward is ``r_θ = φᵀθ``."""
    q_features: StateActionFeatureFn
    """Q features ``ψ`` of LSTDQ: (s, a) → (n, d_ω); ``Q̂ = ψᵀω``."""
    policy: ParametricPolicy | None = None
    """Learner class ``π_η``; ``LinearPolicyClass.identity`` (``π_η(s) = η s``) when omitted."""
    N: int | None = None
    """IRL sample count in ``ε₂(N, γ)``; ``|D_IRL|`` when omitted (§3.4.3.1: 200 states, N=200)."""
    M: float = math.inf
    """Forward-learning sample budget in ``ε₁(M, γ)``; ``math.inf`` makes ``ε₁ = 0``."""
    c1: float = 0.01
    """Constant of ``ε₁`` (3.52)."""
    c2: float | None = None
    """Constant of ``ε₂`` (3.52); equal to ``c1`` when omitted (the thesis gives one constant)."""
    theta_set: ThetaSet = "simplex"
    """Reward-weight set Θ: ``"simplex"`` (θ ≥ 0, Σθ = 1, as the thesis) or ``"ball"`` (‖θ‖ ≤ 1)."""
    gamma_max: float = 0.99
    """Upper end of the discount interval ``[0, γ_max]`` of the outer problem; must be < 1."""
    aggregate: Aggregate = "sum"
    """``agg`` over D_IRL in ``f`` and ``g``: ``"sum"`` as printed in (3.55), or ``"mean"``."""
    slack: SlackScaling = "once"
    """``"once"``: one ``2(ε₁+ε₂)`` as printed in (3.55); ``"per_state"``: ``|D_IRL|·2(ε₁+ε₂)``
    with a sum, the per-state bound (3.47)/(3.50) summed over D_IRL (same as ``"once"`` with a
    mean)."""
    distance: Distance = "w2"
    """Per-state distance: ``"w2"`` = ‖π^E(s) - π_η(s)‖ as printed in (3.55), or ``"w2_squared"``
    (3.38)."""
    infeasible_as: InfeasibleAs = "exclude"
    """Value of ``F`` when no ``η`` satisfies ``g ≤ 0`` (only possible when the expert is not in the
    learner's class): ``"exclude"`` reports ``+∞`` so the outer minimization avoids the point;
    ``"sup"`` reports ``sup ∅ = -∞``."""
    lstd_terminated: Any = None
    """Optional (n_LSTD,) booleans: ``s'`` terminal, so ``ψ(s', π^E(s'))`` is taken as 0."""
    lstd_ridge: float = 0.0
    """Ridge term added to LSTDQ's ``Â`` (see :func:`frugalrl.rl.lstdq.lstdq_factorize`)."""
    expert_eta: Any = None
    """Parameters of the expert in the learner's class, if known; fitted by least squares on
    D_IRL otherwise (closed form for a linear class)."""
    info: Mapping[str, Any] = field(default_factory=dict)
    """JSON-able metadata describing how the problem was built (copied into result summaries)."""
    dynamics: LinearDynamics | None = None
    """Linear dynamics ``s' = A s + B a + c`` (known or fitted) for validating results in closed
    form (:mod:`frugalrl.irl.validation`; needs φ to be quadratic forms)."""
    policy_oracle: PolicyOracle | None = None
    """Forward learner ``(θ, γ) → policy`` used to validate results when there are no linear
    dynamics (e.g. REINFORCE on the learned reward)."""
    validation_tol: float = DEFAULT_VALIDATION_TOL
    """Relative distance of the induced policy to the expert above which a result is flagged."""
    validation_note: str | None = None
    """Why ``dynamics`` is None although φ is made of quadratic forms (e.g. "they cannot be
    fitted to the demonstrations: ..."), for the "not validated" message."""

    # ---- derived ----
    state_dim: int = field(init=False)
    """State dimension ``d_s``."""
    action_dim: int = field(init=False)
    """Action dimension ``d_a``."""
    reward_dim: int = field(init=False)
    """Number of reward features ``d_θ``."""
    q_dim: int = field(init=False)
    """Number of Q features ``d_ω``."""
    n_params: int = field(init=False)
    """Number of policy parameters ``d_η``."""
    psi: FloatArray = field(init=False)
    """(n_LSTD, d_ω) ``ψ(s, a)`` on D_LSTD."""
    psi_next: FloatArray = field(init=False)
    """(n_LSTD, d_ω) ``ψ(s', π^E(s'))`` on D_LSTD."""
    lstd_reward_moments: FloatArray = field(init=False)
    """(d_ω, d_θ) ``ΨᵀΦ/n``: the LSTDQ right-hand side of each reward feature."""
    lstd_cross_moments: FloatArray = field(init=False)
    """(d_ω, d_ω) ``ΨᵀΨ'/n`` = ``-dÂ/dγ``."""
    expert_actions: FloatArray = field(init=False)
    """(n_IRL, d_a) ``π^E(s)`` on D_IRL."""
    expert_q_features: FloatArray = field(init=False)
    """(d_ω,) ``agg_s ψ(s, π^E(s))`` on D_IRL."""
    weight: float = field(init=False)
    """Aggregation weight per D_IRL state: 1 (sum) or 1/|D_IRL| (mean)."""
    slack_scale: float = field(init=False)
    """``κ``: multiplier of ``2(ε₁ + ε₂)`` in ``-g``."""
    fitted_expert_eta: FloatArray = field(init=False)
    """(d_η,) expert parameters in the learner's class (given, or least-squares fit on D_IRL)."""
    expert_residual: float = field(init=False)
    """RMS difference between ``π^E`` and ``π_{fitted_expert_eta}`` on D_IRL."""
    expert_representable: bool = field(init=False)
    """Whether the expert is (numerically) a member of the learner's class on D_IRL; if so the
    inner problem is always feasible (``η = η^E`` gives ``g = -κ·2(ε₁+ε₂) ≤ 0``)."""
    policy_state_features: FloatArray | None = field(init=False)
    """(n_IRL, d_x) state features of a linear learner class on D_IRL (``None`` otherwise)."""
    quadratic: QuadraticInEta | None = field(init=False)
    """Closed-form coefficients when ``π_η`` is linear and ``ψ`` quadratic in the action."""
    w2_candidates: FloatArray | None = field(init=False)
    """(V, d_η) zonotope vertices ``c_σ`` of the exact W₂ inner solver
    (:func:`frugalrl.irl.w2.w2_vertices`) for a vector ``η``, one action dimension and the
    expert in the class; ``None`` where it does not apply."""

    def __post_init__(self) -> None:
        """Check the inputs (in the order their errors are reported), then set the normalized
        inputs and the derived fields (:func:`_derived_fields`)."""
        lstd, irl = _checked_data(self)
        fields: dict[str, Any] = {"lstd": lstd, "irl_states": irl}
        fields |= _checked_scalars(self, irl.shape[0])
        _check_validation_inputs(self, lstd.obs_dim, lstd.act_dim)
        fields |= _derived_fields(self, lstd, irl)
        fields["info"] = _checked_info(self.info)
        for name, value in fields.items():
            object.__setattr__(self, name, value)

    def validate(self, theta: Any, gamma: float, value: float) -> IRLValidation:
        """The optimal policy of ``(r_θ, γ)`` beside the expert on D_IRL
        (:func:`frugalrl.irl.validation.validate_reward`); ``value`` is ``F(θ, γ)``."""
        rf = self.reward_features
        mats = getattr(rf, "matrices", None)
        return validate_reward(
            theta=self.check_theta(theta),
            gamma=float(gamma),
            value=float(value),
            irl_states=self.irl_states,
            expert_actions=self.expert_actions,
            reward_matrices=None if mats is None else np.asarray(mats, dtype=np.float64),
            dynamics=self.dynamics,
            oracle=self.policy_oracle,
            tolerance=self.validation_tol,
            recover_expert=self.uses_recover_expert,
            dynamics_note=self.validation_note,
        )

    @property
    def uses_recover_expert(self) -> bool:
        """Whether the problem uses the recover-expert formulation (``IRL_PRESETS``): ψ
        quadratic with linear and constant terms (its ``linear`` and ``constant`` flags, as
        :class:`~frugalrl.irl.QuadraticQFeatures` and :class:`~frugalrl.features.QuadraticFeatures`
        have) and an affine learner (a linear class whose state features span the constant on
        D_IRL)."""
        psi = self.q_features
        if not (getattr(psi, "linear", False) is True and getattr(psi, "constant", False) is True):
            return False
        x = self.policy_state_features
        if x is None:
            return False
        ones = np.ones(x.shape[0])
        coef, *_ = np.linalg.lstsq(x, ones, rcond=None)
        return bool(np.linalg.norm(x @ coef - ones) <= 1e-8 * math.sqrt(x.shape[0]))

    # ---- small pure helpers of (3.52)/(3.55) ----
    def slack_value(self, gamma: Any) -> Any:
        """``κ·2(ε₁(M, γ) + ε₂(N, γ))`` of (3.55)."""
        n = self.N if self.N is not None else self.irl_states.shape[0]
        c2 = self.c2 if self.c2 is not None else self.c1
        e = epsilon(self.M, gamma, self.c1) + epsilon(n, gamma, c2)
        return self.slack_scale * 2.0 * e

    def slack_dgamma(self, gamma: Any) -> Any:
        """Derivative of :meth:`slack_value` with respect to γ."""
        n = self.N if self.N is not None else self.irl_states.shape[0]
        c2 = self.c2 if self.c2 is not None else self.c1
        de = epsilon_dgamma(self.M, gamma, self.c1) + epsilon_dgamma(n, gamma, c2)
        return self.slack_scale * 2.0 * de

    def check_theta(self, theta: Any) -> FloatArray:
        """Validate one weight vector θ (d_θ,)."""
        t = as_float_array("theta", theta, ndim=(0, 1)).reshape(-1)
        if t.shape != (self.reward_dim,):
            raise ShapeError(f"theta must have {self.reward_dim} entries, got {t.size}")
        return t

    def actions(self, eta: Any) -> FloatArray:
        """Learner actions ``π_η(s)`` on D_IRL: (n_IRL, d_a)."""
        assert self.policy is not None
        e = as_float_array("eta", eta).reshape(-1)
        if e.size != self.n_params:
            raise ShapeError(f"eta must have {self.n_params} entries, got {e.size}")
        return self.policy.action(e, self.irl_states)

    def learner_q_features(self, eta: Any) -> FloatArray:
        """``agg_s ψ(s, π_η(s))`` on D_IRL: (d_ω,)."""
        a = self.actions(eta)
        psi = _call_features("Q features ψ", self.q_features, self.irl_states, a, self.q_dim)
        return np.asarray(self.weight * psi.sum(axis=0), dtype=np.float64)

    def distance_value(self, eta: Any) -> float:
        """``f(η) = agg_s W₂(π^E(s), π_η(s))`` (or W₂²) of (3.55)."""
        diff = self.actions(eta) - self.expert_actions
        sq = np.sum(diff**2, axis=1)
        per_state = sq if self.distance == "w2_squared" else np.sqrt(sq)
        return float(self.weight * per_state.sum())

    def summary(self) -> dict[str, Any]:
        """JSON-able description of the settings (infinite values as the string ``"inf"``)."""

        def describe(obj: Any) -> Any:
            d = getattr(obj, "describe", None)
            if callable(d):
                return d()
            return getattr(obj, "name", None) or getattr(obj, "__name__", type(obj).__name__)

        return {
            "state_dim": self.state_dim,
            "action_dim": self.action_dim,
            "reward_dim": self.reward_dim,
            "q_dim": self.q_dim,
            "n_params": self.n_params,
            "n_lstd": len(self.lstd),
            "n_irl": int(self.irl_states.shape[0]),
            "N": self.N,
            "M": "inf" if math.isinf(self.M) else self.M,
            "c1": self.c1,
            "c2": self.c2,
            "theta_set": self.theta_set,
            "gamma_max": self.gamma_max,
            "aggregate": self.aggregate,
            "slack": self.slack,
            "distance": self.distance,
            "infeasible_as": self.infeasible_as,
            "lstd_ridge": self.lstd_ridge,
            "expert_representable": self.expert_representable,
            "expert_eta": self.fitted_expert_eta.tolist(),
            "exact_inner_solver": self.quadratic is not None,
            "w2_cell_enumeration": self.w2_candidates is not None,
            "validation": (
                "lqg_riccati" if self.dynamics.source == "known" else "lqg_riccati_fitted"
            )
            if self.dynamics is not None and hasattr(self.reward_features, "matrices")
            else ("forward_learner" if self.policy_oracle is not None else "unavailable"),
            "validation_tol": float(self.validation_tol),
            "reward_features": describe(self.reward_features),
            "q_features": describe(self.q_features),
            "policy": describe(self.policy),
            "info": dict(self.info),
        }


@dataclass(frozen=True)
class ExpertQ:
    """LSTDQ estimate of the expert's Q-function at one γ, for every reward ``φᵀθ`` at once
    (§3.4.2.4): ``ω(θ, γ) = W θ``."""

    gamma: float
    """Discount the estimate is for."""
    weights: FloatArray
    """(d_ω, d_θ) ``W(γ) = Â(γ)⁻¹ ΨᵀΦ/n``."""
    weights_dgamma: FloatArray
    """(d_ω, d_θ) ``dW/dγ = Â(γ)⁻¹ (ΨᵀΨ'/n) W(γ)`` (from ``dÂ/dγ = -ΨᵀΨ'/n``)."""
    condition: float
    """Condition number of ``Â(γ)``."""

    def omega(self, theta: Any) -> FloatArray:
        """Q-weights for θ (d_θ,) → (d_ω,), or a batch (k, d_θ) → (k, d_ω)."""
        t = np.asarray(theta, dtype=np.float64)
        return np.asarray(t @ self.weights.T, dtype=np.float64)


def expert_q_batch(problem: IRLProblem, gammas: Any) -> list[ExpertQ]:
    """:func:`expert_q` for many discounts at once (one batched solve of the stacked ``Â(γ)``)."""
    g = np.asarray(gammas, dtype=np.float64).reshape(-1)
    for v in g:
        check_discount(float(v))
    d = problem.q_dim
    base = problem.psi.T @ problem.psi / problem.psi.shape[0] + problem.lstd_ridge * np.eye(d)
    A = base[None] - g[:, None, None] * problem.lstd_cross_moments[None]
    cond = np.linalg.cond(A)
    bad = ~np.isfinite(cond) | (cond > MAX_CONDITION)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise IllConditionedError(
            f"the LSTDQ matrix Â(γ={g[i]:.4g}) (d={d}, n={problem.psi.shape[0]}) has condition "
            f"number {cond[i]:.3g} > {MAX_CONDITION:.0e}: the Q features are linearly dependent "
            "on D_LSTD or the data do not explore enough; add exploration noise, remove "
            "redundant features, or set lstd_ridge"
        )
    W = np.linalg.solve(
        A, np.broadcast_to(problem.lstd_reward_moments, (g.size, d, problem.reward_dim))
    )
    dW = np.linalg.solve(A, problem.lstd_cross_moments[None] @ W)
    out = []
    for i in range(g.size):
        wi, dwi = W[i].copy(), dW[i].copy()
        wi.setflags(write=False)
        dwi.setflags(write=False)
        out.append(
            ExpertQ(gamma=float(g[i]), weights=wi, weights_dgamma=dwi, condition=float(cond[i]))
        )
    return out


def expert_q(problem: IRLProblem, gamma: float) -> ExpertQ:
    """LSTDQ estimate of the expert's Q-function for every reward ``φᵀθ`` at one γ (§3.4.2.4).

    Solves ``Â(γ) W = ΨᵀΦ/n`` with ``Â(γ) = Ψᵀ(Ψ - γΨ')/n (+ ridge·I)`` (2.33): the same system as
    :func:`frugalrl.rl.lstdq.lstdq_factorize` (``W = fac.solve(Φ)``, tested equal), solved by
    numpy directly because many tiny LAPACK ``getrs`` calls are slow under a multi-threaded BLAS.

    Raises:
        IllConditionedError: ``Â(γ)`` is (nearly) singular for this dataset (condition number above
            :data:`frugalrl.rl.lstdq.MAX_CONDITION`).
    """
    return expert_q_batch(problem, [gamma])[0]
