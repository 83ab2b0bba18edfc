"""REINFORCE on a sample budget (thesis §2.2.2.1, eqs. 2.38-2.43; used in §3.4.3, Figs 3.2-3.6).

Policy-gradient ascent ``η_{k+1} = η_k + α_k ĝ_k`` (2.38) with the likelihood-ratio estimate
(2.43) of ``∇_η J(η)`` from n trajectories of H steps,

    ĝ = (1/n) Σ_i (R(τ_i) - b) Σ_{t<H} ∇_η log π_η(a_it | s_it),    R(τ) = Σ_{t<H} γ^t r_t (2.35),

where ``b`` is an optional baseline (below). The policy is a
:class:`~frugalrl.rl.policies.LinearGaussianPolicy`. What makes it fit the thesis's experiments:

- **any reward and discount**: it trains on ``reward_fn(obs, act, next_obs)`` (e.g. an IRL
  reward ``r_θ`` with its ``γ*``) or the env's own reward, and its learning curve records the
  return under a *separate* evaluation reward and discount (e.g. the real LQG reward), as
  Figs 3.2-3.3 plot;
- **a sample budget**: one env step is one sample; the run stops when the next update would not
  fit, and the last update shrinks to the whole trajectories that still fit, so the budget is never
  exceeded (at most ``H - 1`` samples stay unused);
- **fixed initial states** (§3.4.3.1: "we randomly select 20 initial states"): optionally, a set of
  ``k`` initial states drawn once; trajectory ``i`` of every update starts from state ``i mod k``;
- **evaluation with common random numbers**: the mean (deterministic) policy is run from a fixed
  set of evaluation states with the same noise at every evaluation, so curve differences are policy
  differences, not noise.

Baselines (:attr:`ReinforceConfig.baseline`):

- ``"optimal"`` (default): the component-wise variance-minimizing constant
  ``b_j = Σ_i S_ij² R_i / Σ_i S_ij²`` with ``S_i = Σ_t ∇ log π`` (Peters & Schaal 2008; the
  REINFORCE of MushroomRL); per time step for the G(PO)MDP estimator;
- ``"mean"``: the batch mean return (per time step for G(PO)MDP);
- ``"none"``: (2.43) as printed.

A batch baseline is estimated from the same trajectories, which biases ĝ by O(1/n); with one
trajectory per update it makes ĝ = 0, so use ``"none"`` there.

Learning curves can also go to TensorBoard or CSV the way SB3 users log: pass an SB3 logger,
``reinforce(..., logger=stable_baselines3.common.logger.configure(folder, ["tensorboard"]))``
(TensorBoard needs ``pip install 'frugalrl[tensorboard]'``).

Two rollout back-ends share one code path through the :class:`BatchRollout` protocol
(``reset(n, rng)``, ``step(x, u, rng) -> (x', r)``): the vectorized LQG simulator
:class:`frugalrl.envs.lqg.BatchedLQG` (the hot path: numpy over trajectories, a Python loop only
over the H time steps) and :class:`GymnasiumRollout`, an adapter for any Gymnasium env with Box
spaces (slow path: one Python step per env and time step).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, Literal, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from frugalrl._validation import FloatArray, as_float_array, check_discount, check_positive
from frugalrl.errors import ConfigError, NonFiniteError, ParameterError, ShapeError
from frugalrl.evaluation.returns import discounted_returns
from frugalrl.rl.policies import LinearGaussianPolicy

__all__ = [
    "BatchRollout",
    "GymnasiumRollout",
    "LearningCurve",
    "ReinforceConfig",
    "ReinforceResult",
    "RewardFn",
    "policy_gradient",
    "reinforce",
]

RewardFn = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]
"""Batched reward ``r(obs (n, d), act (n, m), next_obs (n, d)) -> (n,)``."""

BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

_SEED_MAX = 2**31 - 1


# -- configuration --------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReinforceConfig:
    """Hyperparameters of :func:`reinforce`.

    The defaults are a starting point for the scalar LQG of §3.4.3.1: with a policy std of 0.3
    they end within 0.1 of the optimal gain in 20 000 samples (seeds 0-4); clipping
    (:attr:`max_grad_norm`) and a decaying step make the final error smaller.
    """

    sample_budget: int = 20_000
    """Total env steps for learning (one step = one sample); never exceeded. Evaluation rollouts
    are measurements and do not count."""
    horizon: int = 20
    """Trajectory length H (the thesis uses H ∈ {1, 2, 6, 10} in Fig 3.3)."""
    trajectories_per_update: int = 20
    """Trajectories n per gradient estimate (2.43); an update costs ``n·H`` samples."""
    gamma: float = 0.9
    """Training discount γ in [0, 1) of the return ``R(τ)`` (2.35)."""
    learning_rate: float = 0.01
    """Initial step size α_0 > 0 of (2.38)."""
    lr_schedule: Literal["constant", "inv_sqrt", "exponential"] = "constant"
    """Step-size schedule over updates k = 0, 1, ...: ``α_0``, ``α_0/√(k+1)`` or ``α_0·decay^k``."""
    lr_decay: float = 0.999
    """Decay factor in (0, 1] of the ``"exponential"`` schedule."""
    optimizer: Literal["sgd", "adam"] = "sgd"
    """``"sgd"``: plain gradient ascent (2.38), the thesis's rule (default); ``"adam"``: Adam steps
    (Kingma & Ba 2015), insensitive to the scale of the gradient."""
    adam_beta1: float = 0.9
    """Adam's first-moment decay."""
    adam_beta2: float = 0.999
    """Adam's second-moment decay."""
    adam_eps: float = 1e-8
    """Adam's denominator offset."""
    baseline: Literal["optimal", "mean", "none"] = "optimal"
    """Variance-reduction baseline (module docstring); default the optimal constant baseline."""
    estimator: Literal["reinforce", "gpomdp"] = "reinforce"
    """``"reinforce"``: whole-trajectory return times whole-trajectory score (2.43);
    ``"gpomdp"``: each reward weighted by the scores up to its step (lower variance, same mean)."""
    max_grad_norm: float | None = None
    """Clip the gradient estimate to this Euclidean norm; None disables clipping."""
    fixed_init_states: int | None = None
    """Draw this many initial states once and start every update's trajectories from them
    (trajectory i from state i mod k; §3.4.3.1 uses 20); None draws fresh states per trajectory."""
    eval_every: int = 1
    """Evaluate the mean policy every this many updates (and always before the first and after
    the last update)."""
    n_eval_states: int = 50
    """Number of fixed evaluation initial states (one deterministic rollout each)."""
    eval_horizon: int | None = None
    """Length of evaluation rollouts; None uses :attr:`horizon`."""
    eval_gamma: float | None = None
    """Discount in [0, 1] of the evaluation return; None uses :attr:`gamma`."""

    def __post_init__(self) -> None:
        for name in (
            "sample_budget",
            "horizon",
            "trajectories_per_update",
            "eval_every",
            "n_eval_states",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ParameterError(f"{name} must be an integer >= 1, got {value!r}")
        if self.sample_budget < self.horizon:
            raise ParameterError(
                f"sample_budget ({self.sample_budget}) is smaller than one trajectory "
                f"(horizon H = {self.horizon}); raise the budget or shorten the horizon"
            )
        check_discount(self.gamma, name="gamma")
        if self.eval_gamma is not None:
            check_discount(self.eval_gamma, name="eval_gamma", allow_one=True)
        check_positive("learning_rate", self.learning_rate)
        if not (0.0 < float(self.lr_decay) <= 1.0):
            raise ParameterError(f"lr_decay must lie in (0, 1], got {self.lr_decay!r}")
        for name in ("adam_beta1", "adam_beta2"):
            if not (0.0 <= float(getattr(self, name)) < 1.0):
                raise ParameterError(f"{name} must lie in [0, 1), got {getattr(self, name)!r}")
        check_positive("adam_eps", self.adam_eps)
        if self.max_grad_norm is not None:
            check_positive("max_grad_norm", self.max_grad_norm)
        if self.fixed_init_states is not None and (
            isinstance(self.fixed_init_states, bool) or int(self.fixed_init_states) < 1
        ):
            raise ParameterError(
                f"fixed_init_states must be None or >= 1, got {self.fixed_init_states!r}"
            )
        if self.eval_horizon is not None and int(self.eval_horizon) < 1:
            raise ParameterError(f"eval_horizon must be None or >= 1, got {self.eval_horizon!r}")
        choices = {
            "lr_schedule": ("constant", "inv_sqrt", "exponential"),
            "optimizer": ("sgd", "adam"),
            "baseline": ("optimal", "mean", "none"),
            "estimator": ("reinforce", "gpomdp"),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ConfigError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")

    def step_size(self, k: int) -> float:
        """Step size α_k of update k (0-based) under :attr:`lr_schedule`."""
        if self.lr_schedule == "inv_sqrt":
            return self.learning_rate / math.sqrt(k + 1)
        if self.lr_schedule == "exponential":
            return self.learning_rate * self.lr_decay**k
        return self.learning_rate


# -- rollout back-ends ----------------------------------------------------------------------------


@runtime_checkable
class BatchRollout(Protocol):
    """A simulator of many rollouts at once; :class:`~frugalrl.envs.lqg.BatchedLQG` is one.

    ``step`` receives the current states ``x`` (n, d) and actions ``u`` (n, m) and returns the next
    states and the env's rewards (n,). Randomness comes only from ``rng``.
    """

    @property
    def state_dim(self) -> int:
        """State dimension d."""
        ...

    @property
    def action_dim(self) -> int:
        """Action dimension m."""
        ...

    def reset(self, n: int, rng: np.random.Generator) -> FloatArray:
        """(n, d) initial states."""
        ...

    def step(
        self, x: FloatArray, u: FloatArray, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray]:
        """One step of every rollout: ``(x', r)``."""
        ...


class GymnasiumRollout:
    """:class:`BatchRollout` adapter over a pool of Gymnasium envs with Box spaces (slow path).

    Rollout ``i`` runs in its own copy of the env, reset with a seed drawn from the ``rng`` of
    :meth:`reset` (or given to :meth:`reset_from_seeds`), so runs are reproducible. An episode that
    terminates or is truncated before the horizon is frozen: it is not stepped again, its reward is
    0 and :attr:`alive` marks it, so no env step is wasted or counted twice.

    Args:
        env: a ``gymnasium.Env`` (copied with ``copy.deepcopy`` as more rollouts are needed), a
            ``gymnasium.vector.SyncVectorEnv`` (its sub-envs are used, then copied), or a
            zero-argument factory returning a fresh env.
        clip_actions: clip actions to the Box bounds before stepping (the actions given to the
            reward function are the clipped ones; the policy's score uses the sampled ones).
    """

    def __init__(
        self,
        env: gym.Env[Any, Any]
        | gym.vector.VectorEnv[Any, Any, Any]
        | Callable[[], gym.Env[Any, Any]],
        *,
        clip_actions: bool = True,
    ) -> None:
        self._factory: Callable[[], gym.Env[Any, Any]]
        if isinstance(env, gym.vector.SyncVectorEnv):
            self._pool: list[gym.Env[Any, Any]] = list(env.envs)
            template = self._pool[0]
            self._factory = lambda: copy.deepcopy(template)
        elif isinstance(env, gym.vector.VectorEnv):
            raise ConfigError(
                f"{type(env).__name__} is not supported: pass a SyncVectorEnv, a single env, or an "
                "env factory (rollouts that end early must stop stepping, which async envs cannot)"
            )
        elif isinstance(env, gym.Env):
            self._pool = [env]
            template = env
            self._factory = lambda: copy.deepcopy(template)
        elif callable(env):
            self._pool = [env()]
            self._factory = env
        else:
            raise ConfigError(f"expected a Gymnasium env or env factory, got {type(env).__name__}")
        first = self._pool[0]
        obs_space, act_space = first.observation_space, first.action_space
        if not isinstance(obs_space, gym.spaces.Box) or not isinstance(act_space, gym.spaces.Box):
            raise ConfigError(
                "REINFORCE with a linear Gaussian policy needs Box observation and action spaces, "
                f"got {obs_space} and {act_space}"
            )
        self._obs_dim = int(np.prod(obs_space.shape))
        self._act_space = act_space
        self._act_dim = int(np.prod(act_space.shape))
        self.clip_actions = clip_actions
        self._alive = np.zeros(0, dtype=np.bool_)

    @property
    def state_dim(self) -> int:
        """Flattened observation dimension."""
        return self._obs_dim

    @property
    def action_dim(self) -> int:
        """Flattened action dimension."""
        return self._act_dim

    @property
    def alive(self) -> BoolArray:
        """(n,) True for rollouts whose episode has not ended yet."""
        return self._alive.copy()

    def _grow(self, n: int) -> None:
        while len(self._pool) < n:
            try:
                self._pool.append(self._factory())
            except Exception as exc:  # deepcopy of an arbitrary env can fail in many ways
                raise ConfigError(
                    f"could not create env copy {len(self._pool)} ({exc}); pass an env factory"
                ) from None

    def applied_actions(self, u: FloatArray) -> FloatArray:
        """(n, m) the actions actually sent to the envs (clipped if :attr:`clip_actions`)."""
        if not self.clip_actions:
            return u
        low = np.broadcast_to(self._act_space.low.reshape(-1), (self._act_dim,))
        high = np.broadcast_to(self._act_space.high.reshape(-1), (self._act_dim,))
        return np.clip(u, low, high)

    def reset_from_seeds(self, seeds: ArrayLike) -> FloatArray:
        """Reset rollout ``i`` with ``env.reset(seed=seeds[i])``; returns (n, d) observations."""
        s = np.asarray(seeds, dtype=np.int64).reshape(-1)
        self._grow(s.size)
        obs = np.empty((s.size, self._obs_dim))
        for i, seed in enumerate(s):
            o, _ = self._pool[i].reset(seed=int(seed))
            obs[i] = np.asarray(o, dtype=np.float64).reshape(-1)
        self._alive = np.ones(s.size, dtype=np.bool_)
        return obs

    def reset(self, n: int, rng: np.random.Generator) -> FloatArray:
        """Reset ``n`` rollouts with seeds drawn from ``rng``."""
        if n < 1:
            raise ParameterError(f"the number of rollouts must be >= 1, got {n}")
        return self.reset_from_seeds(rng.integers(0, _SEED_MAX, size=n))

    def step(
        self, x: FloatArray, u: FloatArray, rng: np.random.Generator
    ) -> tuple[FloatArray, FloatArray]:
        """Step every alive rollout; ended rollouts keep their observation and get reward 0."""
        del rng  # the envs carry their own generators, seeded at reset
        n = self._alive.size
        if x.shape[0] != n:
            raise ShapeError(f"got {x.shape[0]} states for {n} reset rollouts; call reset first")
        acts = self.applied_actions(np.asarray(u, dtype=np.float64).reshape(n, self._act_dim))
        x_next = np.array(x, dtype=np.float64, copy=True)
        rewards = np.zeros(n)
        for i in np.flatnonzero(self._alive):
            a = acts[i].reshape(self._act_space.shape).astype(self._act_space.dtype)
            o, r, terminated, truncated, _ = self._pool[i].step(a)
            x_next[i] = np.asarray(o, dtype=np.float64).reshape(-1)
            rewards[i] = float(r)
            if terminated or truncated:
                self._alive[i] = False
        return x_next, rewards

    def close(self) -> None:
        """Close every env of the pool."""
        for env in self._pool:
            env.close()


# -- the gradient estimate (pure) -----------------------------------------------------------------


def _baseline_weights(scores: FloatArray, returns: FloatArray, kind: str) -> FloatArray:
    """Baseline over the first axis (trajectories) for scores (n, ..., P) and returns (n, ...)."""
    if kind == "none":
        return np.zeros(scores.shape[1:])
    if kind == "mean":
        return np.broadcast_to(returns.mean(axis=0)[..., None], scores.shape[1:]).copy()
    sq = scores * scores
    num = np.einsum("n...p,n...->...p", sq, returns)
    den = sq.sum(axis=0)
    return np.asarray(np.divide(num, den, out=np.zeros_like(num), where=den > 0), dtype=np.float64)


def policy_gradient(
    scores: ArrayLike,
    rewards: ArrayLike,
    gamma: float,
    *,
    valid: ArrayLike | None = None,
    baseline: Literal["optimal", "mean", "none"] = "optimal",
    estimator: Literal["reinforce", "gpomdp"] = "reinforce",
) -> FloatArray:
    """Likelihood-ratio estimate of ``∇_η J(η)`` from a batch of trajectories (2.43).

    Args:
        scores: (n, H, P) ``∇_η log π_η(a_it | s_it)``.
        rewards: (n, H) rewards ``r_it``.
        gamma: discount in [0, 1].
        valid: optional (n, H) booleans; False marks steps after an episode ended (no reward, no
            score).
        baseline: ``"optimal"``, ``"mean"`` or ``"none"`` (see the module docstring).
        estimator: ``"reinforce"`` (2.43) or ``"gpomdp"`` (reward-to-score causality).

    Returns:
        (P,) gradient estimate.
    """
    S = as_float_array("scores", scores, ndim=3)
    r = as_float_array("rewards", rewards, ndim=2)
    if r.shape != S.shape[:2]:
        raise ShapeError(
            f"rewards have shape {r.shape}, scores {S.shape}; expected (n, H) and (n, H, P)"
        )
    g = check_discount(gamma, allow_one=True)
    if valid is not None:
        v = np.asarray(valid, dtype=np.bool_)
        if v.shape != r.shape:
            raise ShapeError(f"valid has shape {v.shape}, expected {r.shape}")
        S = S * v[:, :, None]
        r = np.where(v, r, 0.0)
    n, H, _ = S.shape
    if estimator == "reinforce":
        R = discounted_returns(r, g)  # (n,)
        total = S.sum(axis=1)  # (n, P)
        b = _baseline_weights(total, R, baseline)  # (P,)
        return np.asarray(np.mean((R[:, None] - b) * total, axis=0), dtype=np.float64)
    if estimator == "gpomdp":
        disc = r * g ** np.arange(H, dtype=np.float64)  # (n, H)
        cum = np.cumsum(S, axis=1)  # (n, H, P)
        b = _baseline_weights(cum, disc, baseline)  # (H, P)
        return np.asarray(np.einsum("nhp->p", (disc[:, :, None] - b) * cum) / n, dtype=np.float64)
    raise ConfigError(f"estimator must be 'reinforce' or 'gpomdp', got {estimator!r}")


# -- results --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class LearningCurve:
    """Evaluation points of a REINFORCE run: samples used, parameters and evaluation return."""

    samples: IntArray
    """(k,) learning samples (env steps) used before each evaluation point; starts at 0."""
    updates: IntArray
    """(k,) number of updates done before each evaluation point."""
    params: FloatArray
    """(k, |η|) policy parameters at each evaluation point."""
    eval_return: FloatArray
    """(k,) mean evaluation return of the mean policy (evaluation reward and discount)."""

    def __post_init__(self) -> None:
        samples = np.asarray(self.samples, dtype=np.int64).reshape(-1)
        updates = np.asarray(self.updates, dtype=np.int64).reshape(-1)
        params = as_float_array("params", self.params, ndim=2)
        eval_return = as_float_array("eval_return", self.eval_return, ndim=1)
        k = samples.size
        if updates.size != k or params.shape[0] != k or eval_return.size != k:
            raise ShapeError("samples, updates, params and eval_return need the same length")
        for name, value in (
            ("samples", samples),
            ("updates", updates),
            ("params", params),
            ("eval_return", eval_return),
        ):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (``np.asarray`` of each entry gives back the arrays)."""
        return {
            "samples": self.samples.tolist(),
            "updates": self.updates.tolist(),
            "params": self.params.tolist(),
            "eval_return": self.eval_return.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> LearningCurve:
        """Inverse of :meth:`to_dict`."""
        try:
            return cls(
                np.asarray(d["samples"]),
                np.asarray(d["updates"]),
                np.asarray(d["params"], dtype=np.float64).reshape(len(d["samples"]), -1),
                np.asarray(d["eval_return"]),
            )
        except KeyError as exc:
            raise ConfigError(f"learning-curve dictionary lacks the key {exc}") from None


@dataclass(frozen=True, eq=False)
class ReinforceResult:
    """Outcome of :func:`reinforce`."""

    curve: LearningCurve
    """The learning curve (evaluation points)."""
    policy: LinearGaussianPolicy
    """The final policy."""
    config: ReinforceConfig
    """The configuration of the run."""
    samples_used: int
    """Learning samples used in total (<= ``config.sample_budget``)."""
    train_return: FloatArray
    """(n_updates,) mean training return ``R(τ)`` (training reward and γ) of each update's batch."""
    grad_norm: FloatArray
    """(n_updates,) norm of each gradient estimate before clipping."""

    @property
    def n_updates(self) -> int:
        """Number of updates done."""
        return int(self.train_return.size)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the whole result."""
        return {
            "curve": self.curve.to_dict(),
            "policy": self.policy.to_dict(),
            "config": asdict(self.config),
            "samples_used": self.samples_used,
            "train_return": self.train_return.tolist(),
            "grad_norm": self.grad_norm.tolist(),
        }


# -- the algorithm --------------------------------------------------------------------------------


@dataclass
class _Batch:
    obs: FloatArray  # (n, H, d) states at which actions were drawn
    acts: FloatArray  # (n, H, m) sampled actions (before clipping)
    rewards: FloatArray  # (n, H)
    valid: BoolArray  # (n, H)


def _check_reward(name: str, r: Any, n: int) -> FloatArray:
    out = as_float_array(name, r, finite=False).reshape(-1)
    if out.size != n:
        raise ShapeError(f"{name} must return one reward per row ({n}), got shape {np.shape(r)}")
    return out


def _rollout(
    rollout: BatchRollout,
    policy: LinearGaussianPolicy,
    x0: FloatArray,
    horizon: int,
    rng: np.random.Generator,
    reward_fn: RewardFn | None,
    *,
    deterministic: bool,
    what: str,
) -> _Batch:
    """Run ``horizon`` steps of ``len(x0)`` rollouts in lock-step (a loop over time only)."""
    n, d = x0.shape
    m = policy.action_dim
    gym_rollout = rollout if isinstance(rollout, GymnasiumRollout) else None
    obs = np.empty((n, horizon, d))
    acts = np.empty((n, horizon, m))
    rewards = np.zeros((n, horizon))
    valid = np.ones((n, horizon), dtype=np.bool_)
    x = x0
    stds = policy.stds
    with np.errstate(over="ignore", invalid="ignore"):
        for t in range(horizon):
            mu = policy.mean(x)
            u = mu if deterministic else mu + stds * rng.standard_normal(mu.shape)
            if gym_rollout is not None:
                valid[:, t] = gym_rollout.alive
                applied = gym_rollout.applied_actions(u)
            else:
                applied = u
            x_next, env_r = rollout.step(x, applied, rng)
            x_next = np.asarray(x_next, dtype=np.float64).reshape(n, d)
            if not (np.all(np.isfinite(x_next)) and np.all(np.isfinite(env_r))):
                raise NonFiniteError(
                    f"{what}: the rollout diverged at step {t} (state or env reward became "
                    f"non-finite under η = {policy.params.tolist()}); lower learning_rate, set "
                    "max_grad_norm, shorten the horizon or bound the state"
                )
            if reward_fn is None:
                r = np.asarray(env_r, dtype=np.float64).reshape(n)
            else:
                r = _check_reward("reward_fn", reward_fn(x, applied, x_next), n)
                bad = ~np.isfinite(r) & valid[:, t]
                if np.any(bad):
                    raise NonFiniteError(
                        f"{what}: reward_fn returned NaN or inf for {int(bad.sum())} finite "
                        f"transition(s) at step {t}; fix the reward function"
                    )
            obs[:, t] = x
            acts[:, t] = u
            rewards[:, t] = np.where(valid[:, t], r, 0.0)
            x = x_next
    return _Batch(obs, acts, rewards, valid)


def _scores(policy: LinearGaussianPolicy, batch: _Batch) -> FloatArray:
    n, H, d = batch.obs.shape
    flat = policy.grad_log_prob(batch.obs.reshape(n * H, d), batch.acts.reshape(n * H, -1))
    return flat.reshape(n, H, -1)


def _as_rollout(env: Any) -> BatchRollout:
    if isinstance(env, GymnasiumRollout):
        return env
    if isinstance(env, gym.Env | gym.vector.VectorEnv):
        return GymnasiumRollout(env)
    if isinstance(env, BatchRollout):
        return env
    raise ConfigError(
        f"env must be a BatchRollout (e.g. BatchedLQG) or a Gymnasium env, got {type(env).__name__}"
    )


class _InitialStates:
    """Initial states of a batch: fresh draws, a fixed set of states, or a fixed set of seeds."""

    def __init__(
        self,
        rollout: BatchRollout,
        fixed: FloatArray | None,
        k: int | None,
        rng: np.random.Generator,
    ) -> None:
        self.rollout = rollout
        self.gym = isinstance(rollout, GymnasiumRollout)
        self.states: FloatArray | None = None
        self.seeds: IntArray | None = None
        if fixed is not None:
            if self.gym:
                raise ConfigError(
                    "explicit initial states cannot be set in a Gymnasium env; use "
                    "config.fixed_init_states (a fixed set of reset seeds) instead"
                )
            self.states = fixed
        elif k is not None:
            if self.gym:
                self.seeds = rng.integers(0, _SEED_MAX, size=k)
            else:
                self.states = np.asarray(rollout.reset(k, rng), dtype=np.float64)

    def draw(self, n: int, rng: np.random.Generator) -> FloatArray:
        idx = np.arange(n)
        if self.states is not None:
            return np.array(self.states[idx % self.states.shape[0]], dtype=np.float64)
        if self.seeds is not None:
            assert isinstance(self.rollout, GymnasiumRollout)
            return self.rollout.reset_from_seeds(self.seeds[idx % self.seeds.size])
        return np.asarray(self.rollout.reset(n, rng), dtype=np.float64)


def _state_rows(name: str, x: ArrayLike, d: int) -> FloatArray:
    arr = as_float_array(name, x, ndim=(1, 2), allow_empty=False)
    arr = arr.reshape(-1, 1) if arr.ndim == 1 and d == 1 else np.atleast_2d(arr)
    if arr.shape[1] != d:
        raise ShapeError(f"{name} must have {d} column(s) (the state dimension), got {arr.shape}")
    return arr


@dataclass(frozen=True, eq=False)
class _Evaluator:
    """The evaluation of :func:`reinforce`: the mean policy from fixed states, common noise."""

    rollout: BatchRollout
    """The rollout back-end."""
    states: _InitialStates
    """Where the evaluation rollouts start (fixed states or fixed reset seeds)."""
    rng: np.random.Generator
    """Generator handed to :meth:`_InitialStates.draw` (unused once the states are fixed)."""
    n_eval: int
    """Number of evaluation rollouts."""
    noise_seed: int
    """Seed of the env noise, the same at every evaluation (common random numbers)."""
    horizon: int
    """Length of the evaluation rollouts."""
    gamma: float
    """Discount of the evaluation return."""
    reward_fn: RewardFn | None
    """Evaluation reward; None uses the env's reward."""

    def __call__(self, pol: LinearGaussianPolicy, k: int) -> float:
        """Mean evaluation return of the mean (deterministic) policy ``pol`` after update ``k``."""
        x0 = self.states.draw(self.n_eval, self.rng)
        batch = _rollout(
            self.rollout,
            pol,
            x0,
            self.horizon,
            np.random.default_rng(self.noise_seed),
            self.reward_fn,
            deterministic=True,
            what=f"evaluation after update {k}",
        )
        value = float(np.mean(discounted_returns(batch.rewards, self.gamma, mask=batch.valid)))
        if not np.isfinite(value):
            raise NonFiniteError(f"evaluation after update {k}: the return is {value}")
        return value


def _make_evaluator(
    rollout: BatchRollout,
    config: ReinforceConfig,
    d: int,
    eval_states: ArrayLike | None,
    eval_reward_fn: RewardFn | None,
    eval_ss: np.random.SeedSequence,
    noise_ss: np.random.SeedSequence,
) -> _Evaluator:
    """Fix the evaluation states (given, or drawn once) and the evaluation noise seed."""
    eval_rng = np.random.default_rng(eval_ss)
    if eval_states is not None:
        if isinstance(rollout, GymnasiumRollout):
            raise ConfigError("eval_states cannot be set in a Gymnasium env; use n_eval_states")
        evaluation = _InitialStates(
            rollout, _state_rows("eval_states", eval_states, d), None, eval_rng
        )
        n_eval = evaluation.states.shape[0] if evaluation.states is not None else 0
    else:
        evaluation = _InitialStates(rollout, None, config.n_eval_states, eval_rng)
        n_eval = config.n_eval_states
    eval_noise_seed = int(np.random.default_rng(noise_ss).integers(0, _SEED_MAX))
    eval_horizon = config.eval_horizon or config.horizon
    eval_gamma = config.gamma if config.eval_gamma is None else config.eval_gamma
    return _Evaluator(
        rollout,
        evaluation,
        eval_rng,
        n_eval,
        eval_noise_seed,
        eval_horizon,
        eval_gamma,
        eval_reward_fn,
    )


@dataclass(frozen=True, eq=False)
class _Step:
    """The outcome of one policy-gradient update of :func:`reinforce`."""

    policy: LinearGaussianPolicy
    """The policy after the update."""
    eta: FloatArray
    """Its parameters."""
    adam_m: FloatArray
    """Adam's first-moment estimate after the update (unchanged under SGD)."""
    adam_v: FloatArray
    """Adam's second-moment estimate after the update (unchanged under SGD)."""
    used: int
    """Samples (env steps that happened) the update's batch cost."""
    norm: float
    """Norm of the gradient estimate before clipping."""
    alpha: float
    """Step size α_k of the update."""
    train_return: float
    """Mean training return ``R(τ)`` of the batch."""


def _clipped_gradient(
    policy: LinearGaussianPolicy,
    batch: _Batch,
    config: ReinforceConfig,
    eta: FloatArray,
    k: int,
) -> tuple[FloatArray, float]:
    """The gradient estimate of update ``k`` (clipped to ``max_grad_norm``) and its raw norm."""
    grad = policy_gradient(
        _scores(policy, batch),
        batch.rewards,
        config.gamma,
        valid=batch.valid,
        baseline=config.baseline,
        estimator=config.estimator,
    )
    norm = float(np.linalg.norm(grad))
    if not np.isfinite(norm):
        raise NonFiniteError(
            f"update {k}: the gradient estimate is not finite (η = {eta.tolist()}); "
            "lower learning_rate or set max_grad_norm"
        )
    if config.max_grad_norm is not None and norm > config.max_grad_norm:
        grad = grad * (config.max_grad_norm / norm)
    return grad, norm


def _ascent(
    eta: FloatArray,
    grad: FloatArray,
    adam_m: FloatArray,
    adam_v: FloatArray,
    alpha: float,
    config: ReinforceConfig,
    k: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """One ascent step (2.38) of update ``k``, plain or Adam: ``(η, adam_m, adam_v)`` after it."""
    if config.optimizer == "adam":
        b1, b2 = config.adam_beta1, config.adam_beta2
        adam_m = b1 * adam_m + (1 - b1) * grad
        adam_v = b2 * adam_v + (1 - b2) * grad * grad
        m_hat = adam_m / (1 - b1 ** (k + 1))
        v_hat = adam_v / (1 - b2 ** (k + 1))
        eta = eta + alpha * m_hat / (np.sqrt(v_hat) + config.adam_eps)
    else:
        eta = eta + alpha * grad
    if not np.all(np.isfinite(eta)):
        raise NonFiniteError(
            f"update {k}: the policy parameters became non-finite; lower learning_rate"
        )
    return eta, adam_m, adam_v


def _update(
    rollout: BatchRollout,
    policy: LinearGaussianPolicy,
    x0: FloatArray,
    rng: np.random.Generator,
    reward_fn: RewardFn | None,
    config: ReinforceConfig,
    k: int,
    eta: FloatArray,
    adam_m: FloatArray,
    adam_v: FloatArray,
) -> _Step:
    """Update ``k``: roll out trajectories from ``x0``, estimate the gradient, take one step."""
    batch = _rollout(
        rollout, policy, x0, config.horizon, rng, reward_fn, deterministic=False, what=f"update {k}"
    )
    used = int(batch.valid.sum())
    grad, norm = _clipped_gradient(policy, batch, config, eta, k)
    alpha = config.step_size(k)
    eta, adam_m, adam_v = _ascent(eta, grad, adam_m, adam_v, alpha, config, k)
    policy = policy.with_params(eta)
    train_return = float(np.mean(discounted_returns(batch.rewards, config.gamma, mask=batch.valid)))
    return _Step(policy, eta, adam_m, adam_v, used, norm, alpha, train_return)


@dataclass(frozen=True, eq=False)
class _RunLog:
    """What a :func:`reinforce` run records (the lists grow as it goes)."""

    samples: list[int]
    """Samples used at each evaluation point."""
    updates: list[int]
    """Updates done at each evaluation point."""
    params: list[FloatArray]
    """Policy parameters at each evaluation point."""
    returns: list[float]
    """Evaluation return at each evaluation point."""
    train_returns: list[float]
    """Mean training return of each update's batch."""
    grad_norms: list[float]
    """Norm of each update's gradient estimate before clipping."""

    def add_point(self, samples: int, k: int, eta: FloatArray, value: float) -> None:
        """Append an evaluation point."""
        self.samples.append(samples)
        self.updates.append(k)
        self.params.append(eta.copy())
        self.returns.append(value)

    def curve(self) -> LearningCurve:
        """The learning curve of the evaluation points."""
        return LearningCurve(
            np.asarray(self.samples),
            np.asarray(self.updates),
            np.vstack(self.params),
            np.asarray(self.returns),
        )


def _log_point(logger: Any, log: _RunLog, step: _Step, k: int, samples: int) -> None:
    """Record the last evaluation point and update in an SB3 logger and dump it."""
    logger.record("eval/return", log.returns[-1])
    logger.record("train/return", log.train_returns[-1])
    logger.record("train/grad_norm", step.norm)
    logger.record("train/learning_rate", step.alpha)
    logger.record("train/updates", k)
    logger.dump(step=samples)


def _progress_bar(total: int) -> Any:
    """A tqdm progress bar over ``total`` samples."""
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="REINFORCE", unit="sample")


def reinforce(
    env: BatchRollout | gym.Env[Any, Any] | gym.vector.VectorEnv[Any, Any, Any],
    policy: LinearGaussianPolicy,
    config: ReinforceConfig,
    *,
    seed: int,
    reward_fn: RewardFn | None = None,
    eval_reward_fn: RewardFn | None = None,
    init_states: ArrayLike | None = None,
    eval_states: ArrayLike | None = None,
    progress: bool = False,
    logger: Any | None = None,
) -> ReinforceResult:
    """Train ``policy`` with REINFORCE (2.38)-(2.43) until the sample budget is spent.

    Args:
        env: a :class:`BatchRollout` (e.g. :class:`~frugalrl.envs.lqg.BatchedLQG`, the fast path),
            a :class:`GymnasiumRollout`, or a Gymnasium env / ``SyncVectorEnv`` (wrapped in one).
        policy: the initial policy; its features must accept the env's states.
        config: hyperparameters.
        seed: seed of every random draw of the run (same seed, same result).
        reward_fn: training reward ``r(obs, act, next_obs)`` (batched); None uses the env's reward.
        eval_reward_fn: evaluation reward; None uses the env's reward.
        init_states: (k, d) fixed initial states of the training trajectories (BatchRollout only);
            overrides ``config.fixed_init_states``.
        eval_states: (k, d) evaluation initial states (BatchRollout only); None draws
            ``config.n_eval_states`` once (for Gymnasium envs: a fixed set of reset seeds).
        progress: show a tqdm progress bar over samples.
        logger: an SB3 ``Logger``, e.g. ``stable_baselines3.common.logger.configure(folder,
            ["tensorboard", "csv"])`` for TensorBoard curves; at every evaluation point it records
            ``eval/return``, ``train/return`` and ``train/grad_norm`` (of the last update),
            ``train/learning_rate`` and ``train/updates``, then dumps with ``step`` = samples
            used. None logs nothing.

    Returns:
        A :class:`ReinforceResult` with the learning curve and the final policy.

    Raises:
        NonFiniteError: a rollout, reward, gradient or parameter became NaN/inf (divergence).
        ShapeError / ConfigError / ParameterError: inconsistent inputs.
    """
    rollout = _as_rollout(env)
    d, m = int(rollout.state_dim), int(rollout.action_dim)
    if policy.action_dim != m:
        raise ShapeError(f"the policy has {policy.action_dim} action(s), the env {m}")
    train_ss, init_ss, eval_ss, noise_ss = np.random.SeedSequence(int(seed)).spawn(4)
    rng = np.random.default_rng(train_ss)
    fixed = None if init_states is None else _state_rows("init_states", init_states, d)
    initial = _InitialStates(
        rollout, fixed, config.fixed_init_states, np.random.default_rng(init_ss)
    )
    evaluate = _make_evaluator(rollout, config, d, eval_states, eval_reward_fn, eval_ss, noise_ss)

    H, n_per = config.horizon, config.trajectories_per_update
    eta = policy.params.copy()
    adam_m = np.zeros_like(eta)
    adam_v = np.zeros_like(eta)
    samples = 0
    log = _RunLog([0], [0], [eta.copy()], [evaluate(policy, 0)], [], [])
    if logger is not None:
        logger.record("eval/return", log.returns[0])
        logger.dump(step=0)
    bar = _progress_bar(config.sample_budget) if progress else None
    k = 0
    try:
        while True:
            n = min(n_per, (config.sample_budget - samples) // H)
            if n < 1:
                break
            x0 = initial.draw(n, rng)
            step = _update(rollout, policy, x0, rng, reward_fn, config, k, eta, adam_m, adam_v)
            policy, eta, adam_m, adam_v = step.policy, step.eta, step.adam_m, step.adam_v
            samples += step.used
            log.train_returns.append(step.train_return)
            log.grad_norms.append(step.norm)
            k += 1
            last = min(n_per, (config.sample_budget - samples) // H) < 1
            if k % config.eval_every == 0 or last:
                log.add_point(samples, k, eta, evaluate(policy, k))
                if logger is not None:
                    _log_point(logger, log, step, k, samples)
            if bar is not None:
                bar.update(step.used)
    finally:
        if bar is not None:
            bar.close()
    return ReinforceResult(
        log.curve(),
        policy,
        config,
        samples,
        np.asarray(log.train_returns),
        np.asarray(log.grad_norms),
    )
