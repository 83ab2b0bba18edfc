"""Validation of a learned reward by forward learning, without a Riccati solution (issue 18).

The closed-form validation (:mod:`frugalrl.irl.validation`) needs reward features that are
quadratic forms. :func:`forward_validate` needs nothing of φ but that it is a batched function
``φ(s, a) -> (n, d_θ)``: it trains the forward learner on the learned reward and discount and
scores the policy it learns against the demonstrations.

Method:

1. **Environment.** By default a model of the demonstrations: the linear dynamics
   ``s' = A s + B a + c + v`` fitted by least squares to the demonstration rows
   (:func:`~frugalrl.irl.validation.fit_linear_dynamics`), with ``v ~ N(0, Σ̂)`` the residual
   covariance of that fit (:attr:`ForwardValidationConfig.process_noise`), and initial states
   drawn (seeded) from the demonstrated states. It is a vectorized
   :class:`~frugalrl.rl.reinforce.BatchRollout` (numpy over trajectories, a Python loop over time
   steps only). Its states and actions are **clipped** to a box around the demonstrations (their
   range, centred, widened :attr:`ForwardValidationConfig.box_scale` times), so a policy or a
   model that diverges gives finite rewards instead of inf/NaN; the fraction of clipped steps is
   reported (:attr:`ForwardValidation.clipped_fraction`) and named in the message. With
   ``env=`` (a Gymnasium env with Box spaces, or a registered id) the learner runs in copies of
   that env instead (the env passed is not stepped), the learned reward replacing the env's
   (actions are clipped to the env's Box bounds only; episodes that end early stop there).
2. **Reward and discount.** ``r_θ(s, a) = φ(s, a)·θ`` and ``γ``, as the IRL result defines them.
3. **Forward learner.** REINFORCE (thesis 2.38-2.43) on a linear Gaussian policy
   ``a ~ N(W x(s), diag(σ²))`` (:class:`~frugalrl.rl.policies.LinearGaussianPolicy`) over the
   learner's state features ``x`` (by default ``[s, 1]``, the affine class), started from ``W = 0``
   — never from the demonstrations, which would make the check pass by construction. The rollouts
   are those of :func:`~frugalrl.rl.reinforce.reinforce`; the gradient is its reward-to-go
   (G(PO)MDP) form ``ĝ = (1/n) Σ_i Σ_t ∇ log π(a_it | s_it) (G_it - b_it)`` with
   ``G_it = Σ_{t' >= t} γ^t' r_it'``. Every update starts its ``n`` trajectories from the same
   ``n`` demonstrated states (drawn once; in a user env, the same ``n`` reset seeds), so the
   baseline ``b_it`` can be a moving average of the rewards-to-go of *earlier* updates from the
   same start at the same step: a state-dependent baseline that removes the return's spread
   across start states (REINFORCE's main noise here) and keeps ``ĝ`` unbiased (it does not depend
   on the current update's noise). Adam steps with a step size decaying exponentially from
   :attr:`~ForwardValidationConfig.learning_rate` to
   :attr:`~ForwardValidationConfig.final_learning_rate`. Trajectories last
   :func:`forward_horizon` steps, ``min(max_horizon, ⌈log 0.05 / log γ⌉)`` (discount weights
   beyond are below 0.05; on the 2-D LQR of the tests a 20-step cut biases the optimal gain by
   0.8 %, a 29-step one by 0.02 %), one step for ``γ = 0`` (the return is then the first reward,
   as in :mod:`frugalrl.experiments.irl_baselines`). The returned policy is the mean of the
   iterates of the last updates (Polyak averaging), which removes most of the step noise.
4. **Score.** On the demonstrated states, the trained policy's mean actions against the
   demonstrations' affine least-squares fit ``a ≈ -K^E s + k^E``:
   ``gap_to_fit = mean_s ‖π(s) - π_fit(s)‖ / mean_s ‖π_fit(s)‖`` (the relative W₂ (3.38) of the
   closed-form validation, against the fit); the result is **flagged** when it exceeds the
   tolerance (5 %, :data:`~frugalrl.irl.validation.DEFAULT_VALIDATION_TOL`), or when the learner
   diverged (then there is no policy and the message says so). The relative gain error of the
   policy's own affine fit on those states, ``‖K̂ - K^E‖_F / ‖K^E‖_F``, is reported beside it.

The forward learner spends a sample budget and is stochastic: a small gap confirms the reward, a
gap of a few times the tolerance can be the learner's noise as much as the reward's fault (raise
:attr:`ForwardValidationConfig.samples` to tell). Same seed, same result.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.data.types import Triplets
from frugalrl.errors import (
    ConfigError,
    EmptyDataError,
    NonFiniteError,
    ParameterError,
    ShapeError,
)
from frugalrl.irl.features import StateActionFeatureFn
from frugalrl.irl.policies import LinearPolicyClass
from frugalrl.irl.validation import DEFAULT_VALIDATION_TOL, IRLValidation, fit_linear_dynamics
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import (
    BatchRollout,
    GymnasiumRollout,
    RewardFn,
    _rollout,
    _scores,
)

__all__ = [
    "ForwardValidation",
    "ForwardValidationConfig",
    "forward_horizon",
    "forward_validate",
]


def _is_int(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | np.integer)


def _number(name: str, value: Any) -> float:
    """``value`` as a finite float, or :class:`ParameterError`."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ParameterError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class ForwardValidationConfig:
    """Hyperparameters of :func:`forward_validate` (module docstring).

    The defaults (258 updates of 200 trajectories of 29 steps at γ = 0.9) put the trained policy
    within 2.2 % of the expert's affine fit on the 2-D LQR of the tests for seeds 0-9 (tolerance
    5 %), in about 3-4 s on one core.
    """

    samples: int = 1_500_000
    """Forward-learner env steps (one step = one sample; never exceeded; at least one trajectory).
    In the default model environment they are simulated, and cheap: the run time grows with
    ``samples / trajectories_per_update`` (one vectorized step of every trajectory at a time). In
    a user env every sample is a Python ``env.step``: lower it there."""
    horizon: int | None = None
    """Trajectory length H; None: :func:`forward_horizon` (γ and :attr:`max_horizon`)."""
    max_horizon: int = 30
    """Longest trajectory when :attr:`horizon` is None."""
    max_updates: int = 400
    """Most gradient updates: with a short horizon (small γ) the budget buys more updates than the
    learner needs, and the rest of it is left unspent."""
    trajectories_per_update: int = 200
    """Trajectories n per gradient estimate (fewer when :attr:`samples` cannot pay for one update
    of n); also the number of fixed start states."""
    learning_rate: float = 0.2
    """Initial Adam step size (the policy parameters move by about this much per update)."""
    final_learning_rate: float = 0.005
    """Step size reached, by exponential decay, at the last update (<= :attr:`learning_rate`)."""
    policy_std: float = 0.5
    """Exploration standard deviation of the Gaussian policy, as a fraction of the per-dimension
    standard deviation of the demonstrated actions."""
    average_last: float = 0.25
    """Fraction in (0, 1] of the last updates whose policy parameters are averaged into the
    returned policy (Polyak averaging); 1 / n_updates or less keeps only the last iterate."""
    process_noise: bool = True
    """Model environment: add the fitted dynamics' residual noise ``v ~ N(0, Σ̂)``."""
    box_scale: float = 10.0
    """Model environment: states and actions are clipped to the demonstrations' range, centred and
    widened this many times (>= 1)."""
    tolerance: float = DEFAULT_VALIDATION_TOL
    """``gap_to_fit`` above which the result is flagged."""
    baseline_decay: float = 0.8
    """Weight in [0, 1) of the old value in the moving-average baseline per start state and time
    step (0: the previous update's rewards-to-go)."""

    def __post_init__(self) -> None:
        for name in ("samples", "max_horizon", "max_updates", "trajectories_per_update"):
            value = getattr(self, name)
            if not _is_int(value) or value < 1:
                raise ParameterError(f"{name} must be an integer >= 1, got {value!r}")
        if self.horizon is not None and (not _is_int(self.horizon) or self.horizon < 1):
            raise ParameterError(f"horizon must be None or an integer >= 1, got {self.horizon!r}")
        for name in ("learning_rate", "final_learning_rate", "policy_std", "tolerance"):
            if not _number(name, getattr(self, name)) > 0:
                raise ParameterError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if self.final_learning_rate > self.learning_rate:
            raise ParameterError(
                f"final_learning_rate ({self.final_learning_rate}) must be <= learning_rate "
                f"({self.learning_rate})"
            )
        if not 0.0 < _number("average_last", self.average_last) <= 1.0:
            raise ParameterError(f"average_last must lie in (0, 1], got {self.average_last!r}")
        if not 0.0 <= _number("baseline_decay", self.baseline_decay) < 1.0:
            raise ParameterError(f"baseline_decay must lie in [0, 1), got {self.baseline_decay!r}")
        if not isinstance(self.process_noise, bool):
            raise ParameterError(f"process_noise must be a bool, got {self.process_noise!r}")
        if not _number("box_scale", self.box_scale) >= 1.0:
            raise ParameterError(f"box_scale must be a finite number >= 1, got {self.box_scale!r}")


@dataclass(frozen=True, eq=False)
class ForwardValidation:
    """The forward learner's policy on ``(r_θ, γ)`` beside the demonstrations (module docstring)."""

    policy: Callable[[FloatArray], FloatArray] | None
    """States (n, d_s) -> mean actions (n, d_a) of the trained policy; None when the learner
    diverged."""
    environment: str
    """Where the learner ran: ``"linear dynamics fitted to N demonstration rows"`` or the env."""
    samples: int
    """Forward-learner samples spent (0 when the learner diverged)."""
    horizon: int
    """Trajectory length used."""
    gap_to_fit: float | None
    """``mean_s ‖π(s) - π_fit(s)‖ / mean_s ‖π_fit(s)‖`` on the demonstrated states, π_fit the
    demonstrations' affine least-squares fit; None when the learner diverged."""
    gain_error: float | None
    """``‖K̂ - K^E‖_F / ‖K^E‖_F`` of the affine fits of the policy and of the demonstrations on the
    demonstrated states; None when the learner diverged."""
    clipped_fraction: float
    """Fraction of the model environment's steps whose state or action was clipped to the box
    (0 in a user env)."""
    flagged: bool
    """``gap_to_fit > tolerance``, or the learner diverged."""
    tolerance: float
    """The flagging threshold."""
    message: str
    """One line: what was done and the verdict."""
    policy_params: tuple[float, ...] | None = None
    """Flat parameters ``η`` of the trained :class:`~frugalrl.rl.policies.LinearGaussianPolicy`
    (gain ``W`` row-major over the learner's state features); None when the learner diverged."""
    distance: float | None = None
    """``mean_s ‖π(s) - π_fit(s)‖`` (the numerator of :attr:`gap_to_fit`)."""
    policy_gain: tuple[tuple[float, ...], ...] | None = None
    """``G`` (d_a × d_s) of the affine least-squares fit ``π(s) ≈ G s + g`` of the trained policy on
    the demonstrated states (``G = -K̂``; exact for the affine class)."""
    policy_offset: tuple[float, ...] | None = None
    """``g`` (d_a,) of that fit."""
    expert_gain: tuple[tuple[float, ...], ...] | None = None
    """``-K^E`` of the demonstrations' affine least-squares fit."""
    expert_offset: tuple[float, ...] | None = None
    """``k^E`` of that fit."""

    def to_validation(self) -> IRLValidation:
        """The result as an :class:`~frugalrl.irl.validation.IRLValidation` (method
        ``"forward_learner"``; its W₂ fields are :attr:`distance` and :attr:`gap_to_fit`, measured
        against the demonstrations' affine fit), e.g. to store as an ``IRLResult``'s validation."""
        return IRLValidation(
            "forward_learner",
            bool(self.flagged),
            self.message,
            float(self.tolerance),
            self.distance,
            self.gap_to_fit,
            self.gain_error,
            policy_gain=self.policy_gain,
            policy_offset=self.policy_offset,
            expert_gain=self.expert_gain,
            expert_offset=self.expert_offset,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (without the policy callable)."""

        def rows(m: tuple[tuple[float, ...], ...] | None) -> list[list[float]] | None:
            return None if m is None else [list(r) for r in m]

        return {
            "method": "forward_learner_reinforce",
            "environment": self.environment,
            "samples": int(self.samples),
            "horizon": int(self.horizon),
            "gap_to_fit": self.gap_to_fit,
            "gain_error": self.gain_error,
            "clipped_fraction": float(self.clipped_fraction),
            "flagged": bool(self.flagged),
            "tolerance": float(self.tolerance),
            "message": self.message,
            "policy_params": None if self.policy_params is None else list(self.policy_params),
            "distance": self.distance,
            "policy_gain": rows(self.policy_gain),
            "policy_offset": None if self.policy_offset is None else list(self.policy_offset),
            "expert_gain": rows(self.expert_gain),
            "expert_offset": None if self.expert_offset is None else list(self.expert_offset),
        }


def forward_horizon(gamma: float, max_horizon: int = 30) -> int:
    """``min(max_horizon, ⌈log 0.05 / log γ⌉)`` steps (``γ^t < 0.05`` beyond), 1 for γ = 0.

    Raises:
        ParameterError: γ outside [0, 1) or ``max_horizon < 1``.
    """
    g = check_discount(gamma)
    if not _is_int(max_horizon) or max_horizon < 1:
        raise ParameterError(f"max_horizon must be an integer >= 1, got {max_horizon!r}")
    if g <= 1e-9:
        return 1
    return int(min(max_horizon, max(1, math.ceil(math.log(0.05) / math.log(g)))))


# -- the model environment ------------------------------------------------------------------------


class _FittedLinearModel:
    """:class:`~frugalrl.rl.reinforce.BatchRollout` over linear dynamics fitted to the
    demonstrations, with resets from the demonstrated states and clipping to a box."""

    def __init__(self, demos: Triplets, *, process_noise: bool, box_scale: float) -> None:
        dyn = fit_linear_dynamics(demos)
        self._A, self._B, self._c = dyn.A, dyn.B, dyn.c
        self._starts = np.asarray(demos.obs, dtype=np.float64)
        n, d = len(demos), demos.obs_dim
        resid = demos.next_obs - (demos.obs @ dyn.A.T + demos.acts @ dyn.B.T + dyn.c)
        dof = max(1, n - (d + demos.act_dim + 1))
        cov = resid.T @ resid / dof
        w, U = np.linalg.eigh(0.5 * (cov + cov.T))
        self._noise = U * np.sqrt(np.clip(w, 0.0, None)) if process_noise else None
        states = np.vstack([demos.obs, demos.next_obs])
        self.state_low, self.state_high = _box(states, box_scale)
        self.action_low, self.action_high = _box(np.asarray(demos.acts), box_scale)
        self.steps = 0
        self.clipped = 0

    @property
    def state_dim(self) -> int:
        """State dimension."""
        return int(self._A.shape[0])

    @property
    def action_dim(self) -> int:
        """Action dimension."""
        return int(self._B.shape[1])

    def clip_actions(self, u: FloatArray) -> FloatArray:
        """Actions clipped to the box (what the dynamics and the reward see)."""
        return np.clip(u, self.action_low, self.action_high)

    def reset(self, n: int, rng: np.random.Generator) -> FloatArray:
        """``n`` demonstrated states drawn with replacement."""
        return np.array(self._starts[rng.integers(0, self._starts.shape[0], size=n)])

    def step(
        self, x: FloatArray, u: FloatArray, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray]:
        """``s' = clip(A s + B clip(a) + c + v)``; the env reward is 0 (the learner's reward is
        passed separately)."""
        ua = self.clip_actions(u)
        x_next = x @ self._A.T + ua @ self._B.T + self._c
        if self._noise is not None:
            x_next = x_next + rng.standard_normal(x_next.shape) @ self._noise.T
        clipped = np.clip(x_next, self.state_low, self.state_high)
        hit = np.any(clipped != x_next, axis=1) | np.any(ua != u, axis=1)
        self.steps += int(x.shape[0])
        self.clipped += int(np.count_nonzero(hit))
        return clipped, np.zeros(x.shape[0])


def _box(rows: FloatArray, scale: float) -> tuple[FloatArray, FloatArray]:
    lo, hi = rows.min(axis=0), rows.max(axis=0)
    mid = 0.5 * (lo + hi)
    half = 0.5 * (hi - lo)
    half = np.maximum(half, 1e-6 * np.maximum(1.0, np.abs(mid)))
    return mid - scale * half, mid + scale * half


# -- helpers --------------------------------------------------------------------------------------


def _mat(x: FloatArray) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(v) for v in row) for row in np.atleast_2d(x))


def _vec(x: FloatArray) -> tuple[float, ...]:
    return tuple(float(v) for v in np.atleast_1d(x).reshape(-1))


def _affine_fit(states: FloatArray, actions: FloatArray) -> tuple[FloatArray, FloatArray]:
    X = np.hstack([states, np.ones((states.shape[0], 1))])
    coef, *_ = np.linalg.lstsq(X, actions, rcond=None)
    return np.asarray(coef[:-1].T, dtype=np.float64), np.asarray(coef[-1], dtype=np.float64)


def _check_inputs(
    reward_features: StateActionFeatureFn, theta: Any, gamma: Any, demos: Any
) -> tuple[FloatArray, float, Triplets]:
    if not isinstance(demos, Triplets):
        raise ParameterError(f"demos must be a frugalrl.data.Triplets, got {type(demos).__name__}")
    if len(demos) == 0:
        raise EmptyDataError("forward validation needs at least one demonstration row")
    th = as_float_array("theta", theta, ndim=(0, 1), finite=False).reshape(-1)
    if th.size == 0:
        raise ShapeError("theta must have at least one entry")
    if not np.all(np.isfinite(th)):
        raise NonFiniteError(f"theta must be finite, got {th.tolist()}")
    if isinstance(gamma, bool):
        raise ParameterError(f"gamma must be a number in [0, 1), got {gamma!r}")
    g = check_discount(gamma)
    if not callable(reward_features):
        raise ParameterError("reward_features must be a callable φ(states, actions) -> (n, d_θ)")
    phi = np.asarray(reward_features(demos.obs[:2], demos.acts[:2]), dtype=np.float64)
    phi = phi.reshape(phi.shape[0], -1) if phi.ndim >= 1 else phi.reshape(1, 1)
    if phi.shape[1] != th.size:
        raise ShapeError(
            f"theta has {th.size} entries but the reward features have {phi.shape[1]} columns"
        )
    return th, g, demos


def _policy_class(policy_features: Any, d_s: int, d_a: int) -> LinearPolicyClass:
    if policy_features is None:
        return LinearPolicyClass.identity(d_s, d_a, offset=True)
    if not isinstance(policy_features, LinearPolicyClass):
        raise ParameterError(
            "policy_features must be a LinearPolicyClass (REINFORCE trains a linear Gaussian "
            f"policy over its state features), got {type(policy_features).__name__}"
        )
    if policy_features.action_dim != d_a:
        raise ShapeError(
            f"policy_features has action_dim {policy_features.action_dim}, the demonstrations {d_a}"
        )
    return policy_features


def _make_env(env: Any) -> tuple[gym.Env[Any, Any], str]:
    if isinstance(env, str):
        from frugalrl.envs.ids import make_env

        return make_env(env), env
    if isinstance(env, gym.Env):
        spec = getattr(env, "spec", None)
        name = spec.id if spec is not None and getattr(spec, "id", None) else type(env).__name__
        return env, f"the env {name}"
    raise ConfigError(f"env must be a Gymnasium env or a registered id, got {type(env).__name__}")


def _diverged(
    environment: str, horizon: int, clipped: float, tol: float, why: str
) -> ForwardValidation:
    """The result of a learner that diverged: flagged, no policy; ``samples`` is 0 (the budget
    was not spent to the end)."""
    return ForwardValidation(
        None,
        environment,
        0,
        horizon,
        None,
        None,
        clipped,
        True,
        tol,
        f"FLAGGED: the forward learner (REINFORCE in {environment}) diverged on the learned "
        f"reward: {why}",
    )


def _clipped(model: _FittedLinearModel | None) -> float:
    return 0.0 if model is None else model.clipped / max(1, model.steps)


def _train(
    policy: LinearGaussianPolicy,
    rollout: BatchRollout,
    starts: Callable[[], FloatArray],
    reward_fn: RewardFn,
    gamma: float,
    horizon: int,
    n: int,
    cfg: ForwardValidationConfig,
    rng: np.random.Generator,
) -> tuple[FloatArray, int]:
    """REINFORCE in its reward-to-go (G(PO)MDP) form from fixed start states, with a baseline per
    start and time step (a moving average of earlier updates' rewards-to-go, so the estimate stays
    unbiased) and Adam steps; returns the parameters after every update and the samples used."""
    n_updates = max(1, min(cfg.max_updates, cfg.samples // (n * horizon)))
    decay = (cfg.final_learning_rate / cfg.learning_rate) ** (1.0 / max(1, n_updates - 1))
    discount = gamma ** np.arange(horizon, dtype=np.float64)
    b1, b2, eps = 0.9, 0.999, 1e-8
    eta = policy.params.copy()
    m = np.zeros_like(eta)
    v = np.zeros_like(eta)
    baseline: FloatArray | None = None
    etas = np.empty((n_updates, eta.size))
    used = 0
    for k in range(n_updates):
        batch = _rollout(
            rollout,
            policy,
            starts(),
            horizon,
            rng,
            reward_fn,
            deterministic=False,
            what=f"forward validation, update {k}",
        )
        used += int(batch.valid.sum())
        disc = np.where(batch.valid, batch.rewards, 0.0) * discount  # (n, H)
        to_go = np.cumsum(disc[:, ::-1], axis=1)[:, ::-1]  # Σ_{t' >= t} γ^t' r_t'
        if baseline is None:
            baseline = np.broadcast_to(to_go.mean(axis=0), to_go.shape).copy()
        scores = _scores(policy, batch) * batch.valid[:, :, None]
        grad = np.einsum("nhp,nh->p", scores, to_go - baseline) / n
        baseline = cfg.baseline_decay * baseline + (1.0 - cfg.baseline_decay) * to_go
        if not np.all(np.isfinite(grad)):
            raise NonFiniteError(f"update {k}: the gradient estimate is not finite")
        m = b1 * m + (1 - b1) * grad
        v = b2 * v + (1 - b2) * grad * grad
        if not np.all(np.isfinite(v)):
            raise NonFiniteError(
                f"update {k}: the squared gradient estimate overflows (rewards of order "
                f"{float(np.max(np.abs(batch.rewards))):.3g})"
            )
        step = cfg.learning_rate * decay**k
        eta = eta + step * (m / (1 - b1 ** (k + 1))) / (np.sqrt(v / (1 - b2 ** (k + 1))) + eps)
        if not np.all(np.isfinite(eta)):
            raise NonFiniteError(f"update {k}: the policy parameters became non-finite")
        policy = policy.with_params(eta)
        etas[k] = eta
    return etas, used


def _trajectories(cfg: ForwardValidationConfig, horizon: int) -> int:
    """Trajectories per update the budget allows (:class:`ParameterError` below one)."""
    if cfg.samples < horizon:
        raise ParameterError(
            f"samples ({cfg.samples}) cannot pay for one trajectory of horizon {horizon}; raise "
            "samples or lower horizon"
        )
    return min(cfg.trajectories_per_update, cfg.samples // horizon)


def _identity(u: FloatArray) -> FloatArray:
    """Actions as they are (a user env clips them to its own Box bounds)."""
    return u


@dataclass(frozen=True, eq=False)
class _LearnerEnv:
    """Where the forward learner runs."""

    rollout: Any
    """The rollout back-end: the fitted model or a :class:`GymnasiumRollout` over the env."""
    model: _FittedLinearModel | None
    """The fitted model (None in a user env)."""
    environment: str
    """Its description in the result."""
    clip: Callable[[FloatArray], FloatArray]
    """What the reward sees of an action: the model's clipping to its box, or the action."""


def _learner_env(
    env: Any, data: Triplets, cfg: ForwardValidationConfig, d_s: int, d_a: int
) -> _LearnerEnv:
    """The model of the demonstrations (``env`` None) or copies of the user's env."""
    if env is None:
        model = _FittedLinearModel(data, process_noise=cfg.process_noise, box_scale=cfg.box_scale)
        environment = f"linear dynamics fitted to {len(data)} demonstration rows"
        return _LearnerEnv(model, model, environment, model.clip_actions)
    template, environment = _make_env(env)
    rollout = GymnasiumRollout(lambda: copy.deepcopy(template))  # the user's env stays as is
    if rollout.state_dim != d_s or rollout.action_dim != d_a:
        raise ShapeError(
            f"the env has {rollout.state_dim}-D observations and {rollout.action_dim}-D "
            f"actions, the demonstrations {d_s}-D states and {d_a}-D actions"
        )
    return _LearnerEnv(rollout, None, environment, _identity)


def _linear_reward(
    reward_features: StateActionFeatureFn, th: FloatArray, clip: Callable[[FloatArray], FloatArray]
) -> RewardFn:
    """The learned reward ``r_θ(s, a) = φ(s, clip(a))·θ`` as a batched :data:`RewardFn`."""

    def reward_fn(s: FloatArray, a: FloatArray, s_next: FloatArray) -> FloatArray:
        del s_next
        phi = np.asarray(reward_features(s, clip(a)), dtype=np.float64).reshape(s.shape[0], -1)
        return np.asarray(phi @ th, dtype=np.float64)

    return reward_fn


def _start_states(
    learner: _LearnerEnv, data: Triplets, n: int, start_rng: np.random.Generator
) -> Callable[[], FloatArray]:
    """The ``n`` fixed start states of every update: demonstrated states drawn once (model), or
    the same ``n`` reset seeds (user env)."""
    if learner.model is not None:
        pick = start_rng.choice(len(data), size=n, replace=n > len(data))
        fixed = np.array(np.asarray(data.obs)[pick], dtype=np.float64)

        def starts() -> FloatArray:
            return fixed

        return starts
    assert isinstance(learner.rollout, GymnasiumRollout)
    gym_rollout = learner.rollout
    seeds = start_rng.integers(0, 2**31 - 1, size=n)

    def reset_starts() -> FloatArray:
        return gym_rollout.reset_from_seeds(seeds)

    return reset_starts


def _message(
    used: int,
    horizon: int,
    environment: str,
    clipped: float,
    gap: float,
    gain_error: float,
    flagged: bool,
    tol: float,
) -> str:
    """The one-line verdict of a learner that did not diverge."""
    where = f"REINFORCE, {used} samples of horizon {horizon}, in {environment}"
    if clipped > 0:
        where += f"; {100 * clipped:.1f} % of the model's steps clipped to its box"
    detail = f"gap to the demonstrations' affine fit {100 * gap:.1f} %, gain error "
    detail += f"{100 * gain_error:.1f} %"
    if flagged:
        return (
            f"FLAGGED: the policy the forward learner ({where}) learns on the learned reward is "
            f"far from the demonstrations ({detail} > {100 * tol:g} %)"
        )
    return (
        f"the policy the forward learner ({where}) learns on the learned reward matches the "
        f"demonstrations within {100 * tol:g} % ({detail})"
    )


def _score(
    policy: LinearGaussianPolicy,
    etas: FloatArray,
    data: Triplets,
    cfg: ForwardValidationConfig,
    environment: str,
    horizon: int,
    used: int,
    clipped: float,
) -> ForwardValidation:
    """Average the last iterates into the trained policy and score it against the demonstrations'
    affine fit on their states (module docstring, step 4)."""
    tol = float(cfg.tolerance)
    k = max(1, math.ceil(cfg.average_last * etas.shape[0]))
    eta = etas[-k:].mean(axis=0)
    trained = policy.with_params(eta)
    with np.errstate(over="ignore", invalid="ignore"):
        acts = np.asarray(trained.mean(data.obs), dtype=np.float64)
    if not np.all(np.isfinite(acts)):
        return _diverged(environment, horizon, clipped, tol, "its policy's actions overflow")
    Ke, ke = _affine_fit(np.asarray(data.obs), np.asarray(data.acts))
    fit = data.obs @ Ke.T + ke
    scale = max(float(np.mean(np.linalg.norm(fit, axis=1))), 1e-12)
    gap = float(np.mean(np.linalg.norm(acts - fit, axis=1))) / scale
    Kp, kp = _affine_fit(np.asarray(data.obs), acts)
    gain_error = float(np.linalg.norm(Kp - Ke) / max(float(np.linalg.norm(Ke)), 1e-12))
    flagged = not gap <= tol
    return ForwardValidation(
        trained,
        environment,
        int(used),
        horizon,
        gap,
        gain_error,
        clipped,
        flagged,
        tol,
        _message(used, horizon, environment, clipped, gap, gain_error, flagged, tol),
        tuple(float(v) for v in eta),
        distance=gap * scale,
        policy_gain=_mat(Kp),
        policy_offset=_vec(kp),
        expert_gain=_mat(Ke),
        expert_offset=_vec(ke),
    )


# -- the validation -------------------------------------------------------------------------------


def forward_validate(
    reward_features: StateActionFeatureFn,
    theta: Any,
    gamma: float,
    demos: Triplets,
    *,
    config: ForwardValidationConfig | None = None,
    env: gym.Env[Any, Any] | str | None = None,
    policy_features: LinearPolicyClass | None = None,
    seed: int,
) -> ForwardValidation:
    """Train REINFORCE on ``(r_θ = φ·θ, γ)`` and score its policy against ``demos``.

    Args:
        reward_features: the reward features φ, batched ``(states, actions) -> (n, d_θ)``.
        theta: (d_θ,) learned reward weights θ*.
        gamma: learned discount γ* in [0, 1).
        demos: the demonstration rows ``(s, a, s')`` (the model is fitted to them, the policy is
            scored on their states).
        config: hyperparameters (default :class:`ForwardValidationConfig()`).
        env: a Gymnasium env (Box spaces, observations the demonstrations' states) or a registered
            id to learn in, the learned reward replacing the env's; None: the model of the
            demonstrations (module docstring).
        policy_features: the learner's policy class (its state features ``x``, e.g. the IRL
            problem's ``problem.policy``); None: the affine class ``x(s) = [s, 1]``.
        seed: seed of every random draw (same seed, same result).

    Returns:
        A :class:`ForwardValidation`; never NaN: a learner that diverges gives a flagged result
        without a policy.

    Raises:
        EmptyDataError: no demonstration rows.
        ShapeError: θ does not match φ, or the policy class does not match the demonstrations.
        NonFiniteError: θ is not finite.
        ParameterError: γ outside [0, 1), bad hyperparameters.
        IllConditionedError: the linear model cannot be fitted (the demonstrations' ``[s, a, 1]``
            are rank deficient; default environment only).
        ConfigError: an unusable ``env``.
    """
    cfg = config if config is not None else ForwardValidationConfig()
    if not isinstance(cfg, ForwardValidationConfig):
        raise ParameterError(f"config must be a ForwardValidationConfig, got {type(cfg).__name__}")
    if not _is_int(seed) or seed < 0:
        raise ParameterError(f"seed must be an integer >= 0, got {seed!r}")
    th, g, data = _check_inputs(reward_features, theta, gamma, demos)
    d_s, d_a = data.obs_dim, data.act_dim
    pclass = _policy_class(policy_features, d_s, d_a)
    horizon = cfg.horizon if cfg.horizon is not None else forward_horizon(g, cfg.max_horizon)
    n = _trajectories(cfg, horizon)
    learner = _learner_env(env, data, cfg, d_s, d_a)
    reward_fn = _linear_reward(reward_features, th, learner.clip)
    std = cfg.policy_std * np.maximum(np.std(data.acts, axis=0), 1e-6)
    policy = LinearGaussianPolicy(
        n_features=pclass.feature_dim,
        action_dim=d_a,
        std=std,
        features=pclass.state_features,
    )
    train_ss, start_ss = np.random.SeedSequence(int(seed)).spawn(2)
    rng = np.random.default_rng(train_ss)
    starts = _start_states(learner, data, n, np.random.default_rng(start_ss))
    rollout, model, environment = learner.rollout, learner.model, learner.environment
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            etas, used = _train(policy, rollout, starts, reward_fn, g, horizon, n, cfg, rng)
    except NonFiniteError as exc:
        return _diverged(environment, horizon, _clipped(model), float(cfg.tolerance), str(exc))
    finally:
        if isinstance(rollout, GymnasiumRollout):
            rollout.close()
    return _score(policy, etas, data, cfg, environment, horizon, used, _clipped(model))
