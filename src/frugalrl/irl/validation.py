"""Validation of a learned reward: the policy that is optimal for ``(r_θ*, γ*)`` set beside the
expert (SPEC §5: "every result is validated").

A small ``F*`` says that every learner policy compatible with (3.55)'s constraint is close to the
expert, *measured through the LSTDQ estimate* ``Q̂``; it does not prove that the policy which is
actually optimal for the learned reward is the expert (measured: the literal (3.55) at x̄ = 0.4
gives γ* = 0, F* < 3·10⁻⁵ and an optimal gain 28-89 % away from the expert in half the data
seeds). :func:`validate_reward` computes that optimal policy and its distance to the expert:

- on a linear system ``s' = A s + B a + c (+ noise)`` with a quadratic reward
  ``r_θ = [s; a; 1]ᵀ H(θ) [s; a; 1]`` (:class:`~frugalrl.irl.QuadraticFormFeatures`) in closed
  form: the discounted Riccati equation of the learned reward on the state ``z = [s; 1]`` with
  cross terms, ``scipy.linalg.solve_discrete_are(√γ Ã, √γ B̃, Q̃, R̃, s=Ñ)`` (thesis A.5-A.7 with
  the discount folded into the dynamics; SPEC §1), giving the affine policy
  ``a = -K̂ s + k̂``; process noise only adds a constant to the value, so it does not change it;
- elsewhere through a user forward learner (``IRLProblem.policy_oracle``: ``(θ, γ) → policy``).

The distance is the mean W₂ (3.38) on D_IRL, ``mean_s ‖π̂(s) - π^E(s)‖``, relative to the
expert's mean action norm, and for affine policies the relative gain error
``‖K̂ - K^E‖_F / ‖K^E‖_F``. The result is *flagged* when either exceeds the tolerance (5 % by
default, the ±5 % band of the experiments).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.data.types import Triplets
from frugalrl.errors import FrugalError, IllConditionedError, ParameterError, ShapeError

__all__ = [
    "DEFAULT_VALIDATION_TOL",
    "IRLValidation",
    "LinearDynamics",
    "PolicyOracle",
    "fit_linear_dynamics",
    "formulation_advice",
    "lqg_optimal_affine_policy",
    "validate_reward",
]

DEFAULT_VALIDATION_TOL = 0.05
"""Relative distance to the expert above which a result is flagged (the ±5 % band)."""

PolicyOracle = Callable[[FloatArray, float], Callable[[FloatArray], Any]]
"""A forward learner: ``(θ, γ) →`` the (deterministic, batched) policy it learns on ``(r_θ, γ)``."""


@dataclass(frozen=True, eq=False)
class LinearDynamics:
    """Known (or fitted) linear dynamics ``s' = A s + B a + c`` for the closed-form validation."""

    A: FloatArray
    """(d_s, d_s) state matrix."""
    B: FloatArray
    """(d_s, d_a) input matrix."""
    c: FloatArray
    """(d_s,) constant term (0 for an LQG around its goal)."""
    source: str = "known"
    """``"known"`` (the model the data came from) or ``"fitted"`` (least squares on D_LSTD)."""

    def __post_init__(self) -> None:
        A = as_float_array("A", self.A, ndim=2)
        B = as_float_array("B", self.B, ndim=2)
        n = A.shape[0]
        if A.shape != (n, n) or B.shape[0] != n:
            raise ShapeError(f"A must be square and B have {n} rows, got {A.shape}, {B.shape}")
        c = as_float_array("c", self.c, ndim=(0, 1)).reshape(-1)
        if c.size == 1 and n > 1 and float(c[0]) == 0.0:
            c = np.zeros(n)
        if c.shape != (n,):
            raise ShapeError(f"c must have {n} entries, got {c.size}")
        for name, v in (("A", A), ("B", B), ("c", c)):
            v = v.copy()
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @property
    def state_dim(self) -> int:
        """``d_s``."""
        return int(self.A.shape[0])

    @property
    def action_dim(self) -> int:
        """``d_a``."""
        return int(self.B.shape[1])


def fit_linear_dynamics(data: Triplets) -> LinearDynamics:
    """Least-squares fit of ``s' = A s + B a + c`` to transitions (the model-based forward
    learner used to validate rewards learned from demonstrations alone).

    Raises:
        IllConditionedError: the regressors ``[s, a, 1]`` do not have full column rank.
    """
    X = np.hstack([data.obs, data.acts, np.ones((len(data), 1))])
    if np.linalg.matrix_rank(X) < X.shape[1]:
        raise IllConditionedError(
            f"cannot fit linear dynamics: the {len(data)} transitions' [s, a, 1] have rank "
            f"{np.linalg.matrix_rank(X)} < {X.shape[1]}; add more varied transitions"
        )
    coef, *_ = np.linalg.lstsq(X, data.next_obs, rcond=None)
    n, m = data.obs_dim, data.act_dim
    return LinearDynamics(
        np.asarray(coef[:n].T, dtype=np.float64),
        np.asarray(coef[n : n + m].T, dtype=np.float64),
        np.asarray(coef[n + m], dtype=np.float64),
        source="fitted",
    )


def lqg_optimal_affine_policy(
    dynamics: LinearDynamics, reward_matrix: Any, gamma: float
) -> tuple[FloatArray, FloatArray]:
    """The policy ``a = -K s + k`` optimal for the reward ``[s; a; 1]ᵀH[s; a; 1]`` at discount γ.

    Discounted Riccati equation on ``z = [s; 1]`` with ``Ã = [[A, c], [0, 1]]``,
    ``B̃ = [B; 0]`` and the cost ``[z; a]ᵀ M [z; a]``, ``M = -H`` reordered, solved by
    ``scipy.linalg.solve_discrete_are(√γ Ã, √γ B̃, Q̃, R̃, s=Ñ)``; then
    ``[K, -k] = (R̃ + γB̃ᵀPB̃)⁻¹(γB̃ᵀPÃ + Ñᵀ)``. γ = 0 gives the greedy policy ``R̃⁻¹Ñᵀ``.

    Raises:
        ParameterError: the reward is not strictly concave in the action (no maximizing action),
            or the discounted problem has no finite optimum (Riccati fails).
    """
    n, m = dynamics.state_dim, dynamics.action_dim
    H = as_float_array("reward_matrix", reward_matrix, ndim=2)
    if H.shape != (n + m + 1, n + m + 1):
        raise ShapeError(f"the reward matrix must be ({n + m + 1}, {n + m + 1}), got {H.shape}")
    idx = np.r_[np.arange(n), n + m, np.arange(n, n + m)]
    M = -0.5 * (H + H.T)[np.ix_(idx, idx)]
    Qz, N, R = M[: n + 1, : n + 1], M[: n + 1, n + 1 :], M[n + 1 :, n + 1 :]
    if np.linalg.eigvalsh(R)[0] <= 1e-12 * max(1.0, float(np.max(np.abs(M)))):
        raise ParameterError(
            "the learned reward is not strictly concave in the action: no action maximizes it"
        )
    At = np.zeros((n + 1, n + 1))
    At[:n, :n] = dynamics.A
    At[:n, n] = dynamics.c
    At[n, n] = 1.0
    Bt = np.vstack([dynamics.B, np.zeros((1, m))])
    g = float(gamma)
    if g <= 0.0:
        G = np.linalg.solve(R, N.T)
    else:
        sg = math.sqrt(g)
        try:
            with np.errstate(all="ignore"):
                P = scipy.linalg.solve_discrete_are(sg * At, sg * Bt, Qz, R, s=N)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ParameterError(
                f"the learned reward has no finite discounted optimum at γ = {g:.4g} on these "
                f"dynamics (discrete Riccati equation: {exc})"
            ) from None
        if not np.all(np.isfinite(P)):
            raise ParameterError(
                f"the learned reward has no finite discounted optimum at γ = {g:.4g}"
            )
        G = np.linalg.solve(R + g * Bt.T @ P @ Bt, g * Bt.T @ P @ At + N.T)
    return np.asarray(G[:, :n], dtype=np.float64), np.asarray(-G[:, n], dtype=np.float64)


@dataclass(frozen=True)
class IRLValidation:
    """The optimal policy of a learned ``(r_θ*, γ*)`` beside the expert (module docstring)."""

    method: str
    """``"lqg_riccati"`` (known dynamics), ``"lqg_riccati_fitted"`` (dynamics fitted to
    D_LSTD), ``"forward_learner"`` (``IRLProblem.policy_oracle``) or ``"unavailable"``."""
    flagged: bool
    """Whether the induced policy is farther than ``tolerance`` from the expert (or does not
    exist): the learned reward does not recover the expert."""
    message: str
    """One sentence: what was compared and what came out."""
    tolerance: float
    """Relative distance above which the result is flagged."""
    w2_mean: float | None
    """``mean_{s ∈ D_IRL} ‖π̂(s) - π^E(s)‖`` (W₂ of deterministic policies, 3.38)."""
    w2_relative: float | None
    """``w2_mean`` divided by ``mean_s ‖π^E(s)‖``."""
    gain_error: float | None
    """``‖K̂ - K^E‖_F / ‖K^E‖_F`` for affine policies (None otherwise)."""
    policy_gain: tuple[tuple[float, ...], ...] | None = None
    """``-K̂`` (d_a × d_s) of the induced affine policy ``a = -K̂ s + k̂``."""
    policy_offset: tuple[float, ...] | None = None
    """``k̂`` (d_a,)."""
    expert_gain: tuple[tuple[float, ...], ...] | None = None
    """``-K^E`` of the affine least-squares fit of the expert on D_IRL."""
    expert_offset: tuple[float, ...] | None = None
    """``k^E``."""

    def __post_init__(self) -> None:
        if not isinstance(self.method, str) or not isinstance(self.message, str):
            raise ParameterError("IRLValidation.method and message must be strings")
        if not isinstance(self.flagged, bool):
            raise ParameterError(f"IRLValidation.flagged must be a bool, got {self.flagged!r}")
        tol = self.tolerance
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not tol > 0:
            raise ParameterError(f"IRLValidation.tolerance must be a number > 0, got {tol!r}")
        for name in ("w2_mean", "w2_relative", "gain_error"):
            v = getattr(self, name)
            if v is None:
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
                raise ParameterError(f"IRLValidation.{name} must be a number >= 0, got {v!r}")
        for name in ("policy_gain", "expert_gain"):
            v = getattr(self, name)
            if v is not None:
                arr = as_float_array(f"validation.{name}", v, ndim=2)
                object.__setattr__(self, name, tuple(tuple(float(x) for x in r) for r in arr))
        for name in ("policy_offset", "expert_offset"):
            v = getattr(self, name)
            if v is not None:
                arr = as_float_array(f"validation.{name}", v, ndim=1)
                object.__setattr__(self, name, tuple(float(x) for x in arr))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (:meth:`from_dict` reads it back)."""

        def lst(v: Any) -> Any:
            return None if v is None else [list(r) if isinstance(r, tuple) else r for r in v]

        return {
            "method": self.method,
            "flagged": self.flagged,
            "message": self.message,
            "tolerance": float(self.tolerance),
            "w2_mean": self.w2_mean,
            "w2_relative": self.w2_relative,
            "gain_error": self.gain_error,
            "policy_gain": lst(self.policy_gain),
            "policy_offset": lst(self.policy_offset),
            "expert_gain": lst(self.expert_gain),
            "expert_offset": lst(self.expert_offset),
        }

    @classmethod
    def from_dict(cls, d: Any) -> IRLValidation:
        """Inverse of :meth:`to_dict`, with type checks.

        Raises:
            ParameterError: a field is missing, unknown or of the wrong type.
        """
        if not isinstance(d, dict):
            raise ParameterError(f"a validation must be a JSON object, got {type(d).__name__}")
        keys = {
            "method",
            "flagged",
            "message",
            "tolerance",
            "w2_mean",
            "w2_relative",
            "gain_error",
            "policy_gain",
            "policy_offset",
            "expert_gain",
            "expert_offset",
        }
        if set(d) != keys:
            raise ParameterError(
                f"a validation needs exactly the keys {sorted(keys)}, got {sorted(d)}"
            )
        return cls(**d)


def _mat(x: Any) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in np.atleast_2d(np.asarray(x)))


def _vec(x: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in np.atleast_1d(np.asarray(x)).reshape(-1))


def _affine_fit(states: FloatArray, actions: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    X = np.hstack([states, np.ones((states.shape[0], 1))])
    coef, *_ = np.linalg.lstsq(X, actions, rcond=None)
    resid = float(np.sqrt(np.mean((X @ coef - actions) ** 2)))
    return (
        np.asarray(coef[:-1].T, dtype=np.float64),
        np.asarray(coef[-1], dtype=np.float64),
        resid,
    )


_ADVICE_LITERAL = (
    "use the recover-expert formulation (ψ with linear and constant terms, affine learner)"
)
_ADVICE_RECOVER = (
    "the recover-expert formulation (ψ with linear and constant terms, affine learner) is "
    "already in use, so give more or more varied demonstrations, reward features that can "
    "express a reward the expert is optimal for, or other start points of the outer loop "
    '(frugalrl irl: [solver] start_theta and start_gamma, or method = "grid_refine" on the '
    "simplex; Python: solve_irl(starts=...) or solve_irl_grid_refine)"
)


def formulation_advice(recover_expert: bool) -> str:
    """What to change when a result is flagged: the recover-expert formulation when it was not
    in use; otherwise the data, the reward features or the start points."""
    return _ADVICE_RECOVER if recover_expert else _ADVICE_LITERAL


def _flag_message(
    what: str,
    w2_rel: float,
    gain_err: float | None,
    tol: float,
    value: float,
    recover_expert: bool = False,
) -> tuple[bool, str]:
    far = w2_rel > tol or (gain_err is not None and gain_err > tol)
    parts = f"mean W₂ to the expert on D_IRL {100 * w2_rel:.1f} %"
    if gain_err is not None:
        parts += f", gain error {100 * gain_err:.1f} %"
    if not far:
        return False, f"{what} recovers the expert within {100 * tol:g} % ({parts})"
    zero = " although F* ≈ 0" if value <= 1e-3 else ""
    return True, (
        f"FLAGGED: {what} is far from the expert{zero} ({parts} > {100 * tol:g} %): the learned "
        f"reward does not recover the expert; {formulation_advice(recover_expert)}"
    )


def _unavailable_message(has_forms: bool, has_dynamics: bool, dynamics_note: str | None) -> str:
    if not has_forms:
        why = (
            "the reward features are not quadratic forms [s; a; 1]ᵀH[s; a; 1] in the state and "
            "action (the closed-form Riccati check needs them)"
        )
        if has_dynamics:
            why += ", so the known linear dynamics do not help"
    else:
        why = (
            "the closed-form check needs linear dynamics s' = A s + B a + c, which are not "
            "given" + (f" ({dynamics_note})" if dynamics_note else "")
        )
    return f"not validated: {why}, and no policy_oracle (forward learner) was given"


@dataclass(frozen=True, eq=False)
class _ExpertReference:
    """What a learned reward's policy is compared with: the expert's actions on D_IRL."""

    scale: float
    """Mean action norm of the expert (at least 1e-12): the unit of the relative W₂."""
    gain: FloatArray
    """Gain ``K^E`` of the affine least-squares fit of the expert."""
    offset: FloatArray
    """Offset ``k^E`` of that fit."""


def _riccati_validation(
    theta: FloatArray,
    gamma: float,
    value: float,
    irl_states: FloatArray,
    expert_actions: FloatArray,
    reward_matrices: FloatArray,
    dynamics: LinearDynamics,
    ref: _ExpertReference,
    tolerance: float,
    recover_expert: bool,
) -> IRLValidation:
    """The closed-form validation: the Riccati policy of ``(r_θ, γ)`` beside the expert (flagged
    when the learned reward has no optimal policy)."""
    method = "lqg_riccati" if dynamics.source == "known" else "lqg_riccati_fitted"
    H = np.einsum("k,kij->ij", np.asarray(theta, dtype=np.float64), reward_matrices)
    Ke, ke = ref.gain, ref.offset
    try:
        K, k = lqg_optimal_affine_policy(dynamics, H, gamma)
    except ParameterError as exc:
        return IRLValidation(
            method,
            True,
            f"FLAGGED: {exc} (θ* = {np.round(theta, 4).tolist()}, γ* = {gamma:.4g})",
            float(tolerance),
            None,
            None,
            None,
            expert_gain=_mat(Ke),
            expert_offset=_vec(ke),
        )
    acts = irl_states @ (-K).T + k
    w2 = float(np.mean(np.linalg.norm(acts - expert_actions, axis=1)))
    gain_err = float(np.linalg.norm(-K - Ke) / max(float(np.linalg.norm(Ke)), 1e-12))
    what = "the optimal policy of the learned reward" + (
        " (Riccati on the known dynamics)"
        if method == "lqg_riccati"
        else " (Riccati on dynamics fitted to D_LSTD)"
    )
    scale = ref.scale
    flagged, msg = _flag_message(what, w2 / scale, gain_err, tolerance, value, recover_expert)
    return IRLValidation(
        method,
        flagged,
        msg,
        float(tolerance),
        w2,
        w2 / scale,
        gain_err,
        policy_gain=_mat(-K),
        policy_offset=_vec(k),
        expert_gain=_mat(Ke),
        expert_offset=_vec(ke),
    )


def _oracle_validation(
    theta: FloatArray,
    gamma: float,
    value: float,
    irl_states: FloatArray,
    expert_actions: FloatArray,
    oracle: PolicyOracle,
    scale: float,
    tolerance: float,
    recover_expert: bool,
) -> IRLValidation:
    """The forward-learner validation: the ``oracle``'s policy on ``(r_θ, γ)`` beside the expert
    (the oracle's non-frugalrl errors and non-finite actions raise :class:`ParameterError`)."""
    try:
        policy = oracle(np.asarray(theta, dtype=np.float64).copy(), float(gamma))
        acts = np.asarray(policy(irl_states), dtype=np.float64).reshape(expert_actions.shape)
    except FrugalError:
        raise
    except Exception as exc:
        raise ParameterError(f"the policy oracle failed: {exc}") from exc
    if not np.all(np.isfinite(acts)):
        raise ParameterError("the policy oracle's policy returned NaN or infinite actions")
    w2 = float(np.mean(np.linalg.norm(acts - expert_actions, axis=1)))
    flagged, msg = _flag_message(
        "the policy the forward learner learns on the learned reward",
        w2 / scale,
        None,
        tolerance,
        value,
        recover_expert,
    )
    return IRLValidation("forward_learner", flagged, msg, float(tolerance), w2, w2 / scale, None)


def validate_reward(
    *,
    theta: FloatArray,
    gamma: float,
    value: float,
    irl_states: FloatArray,
    expert_actions: FloatArray,
    reward_matrices: FloatArray | None,
    dynamics: LinearDynamics | None,
    oracle: PolicyOracle | None = None,
    tolerance: float = DEFAULT_VALIDATION_TOL,
    recover_expert: bool = False,
    dynamics_note: str | None = None,
) -> IRLValidation:
    """Validate ``(θ, γ)`` (module docstring); ``value`` is ``F(θ, γ)`` (for the message).

    ``reward_matrices`` (d_θ, D, D) are the quadratic forms of φ when φ is a
    :class:`~frugalrl.irl.QuadraticFormFeatures`. The closed form is used when they and the
    ``dynamics`` are known, else the ``oracle``; otherwise the validation is ``"unavailable"``
    (not flagged, and its message says what is missing; ``dynamics_note`` says why there are no
    dynamics). ``recover_expert`` (the problem uses that formulation) chooses the advice of a
    flagged message (:func:`formulation_advice`).
    """
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ParameterError(f"the validation tolerance must be > 0, got {tolerance!r}")
    ref = float(np.mean(np.linalg.norm(expert_actions, axis=1)))
    scale = max(ref, 1e-12)
    Ke, ke, _ = _affine_fit(irl_states, expert_actions)
    if reward_matrices is not None and dynamics is not None:
        return _riccati_validation(
            theta,
            gamma,
            value,
            irl_states,
            expert_actions,
            reward_matrices,
            dynamics,
            _ExpertReference(scale, Ke, ke),
            tolerance,
            recover_expert,
        )
    if oracle is not None:
        return _oracle_validation(
            theta,
            gamma,
            value,
            irl_states,
            expert_actions,
            oracle,
            scale,
            tolerance,
            recover_expert,
        )
    return IRLValidation(
        "unavailable",
        False,
        _unavailable_message(reward_matrices is not None, dynamics is not None, dynamics_note),
        float(tolerance),
        None,
        None,
        None,
    )
