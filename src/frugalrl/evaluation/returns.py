"""Returns of episodes and policy evaluation (SPEC §8; thesis eq. 2.35).

- :func:`discounted_returns` / :func:`undiscounted_returns`: ``Σ_t γ^t r_t`` (2.35) of episodes of
  equal length, vectorized over a (n, T) reward array, with an optional validity mask for episodes
  that ended early;
- :func:`rewards_to_go`: ``G_t = Σ_{k≥t} γ^{k-t} r_k`` for every step;
- :func:`trajectory_returns`: the same for ragged episodes given as
  :class:`~frugalrl.data.Trajectories`;
- :func:`evaluate_policy`: run a policy for a number of seeded episodes of a Gymnasium env and
  report undiscounted and discounted returns, lengths and whether each episode terminated (for
  goal-reaching tasks such as Mountain Car, a terminated episode reached the goal, and its length
  is the time to goal of Fig 4.7).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.data.types import Trajectories
from frugalrl.errors import ConfigError, NonFiniteError, ParameterError, ShapeError

__all__ = [
    "EpisodeStats",
    "discounted_returns",
    "evaluate_policy",
    "rewards_to_go",
    "trajectory_returns",
    "undiscounted_returns",
]


def _reward_rows(rewards: ArrayLike, mask: ArrayLike | None) -> FloatArray:
    r = as_float_array("rewards", rewards, ndim=(1, 2))
    r = r.reshape(1, -1) if r.ndim == 1 else r
    if mask is not None:
        m = np.asarray(mask)
        m = m.reshape(1, -1) if m.ndim == 1 else m
        if m.shape != r.shape:
            raise ShapeError(f"mask has shape {m.shape} but rewards have shape {r.shape}")
        r = np.where(m.astype(bool), r, 0.0)
    return r


def discounted_returns(
    rewards: ArrayLike, gamma: float, *, mask: ArrayLike | None = None
) -> FloatArray:
    """Discounted return ``Σ_{t<T} γ^t r_t`` (2.35) of each row of ``rewards``.

    Args:
        rewards: (n, T) rewards of n episodes of T steps, or (T,) for one episode.
        gamma: discount in [0, 1] (``γ = 1`` gives the undiscounted total).
        mask: optional (n, T) booleans; steps where it is False count as zero reward (episodes that
            ended before T).

    Returns:
        (n,) returns; shape (1,) for a 1-D input.
    """
    g = check_discount(gamma, allow_one=True)
    r = _reward_rows(rewards, mask)
    weights = g ** np.arange(r.shape[1], dtype=np.float64)
    return np.asarray(r @ weights, dtype=np.float64)


def undiscounted_returns(rewards: ArrayLike, *, mask: ArrayLike | None = None) -> FloatArray:
    """Total reward ``Σ_t r_t`` of each row (``γ = 1`` in :func:`discounted_returns`)."""
    return np.asarray(_reward_rows(rewards, mask).sum(axis=1), dtype=np.float64)


def rewards_to_go(rewards: ArrayLike, gamma: float) -> FloatArray:
    """(n, T) discounted rewards-to-go ``G_t = Σ_{k≥t} γ^{k-t} r_k`` of (n, T) or (T,) rewards.

    Computed with a linear filter along time (``G_t = r_t + γ G_{t+1}``), exact also for ``γ = 0``.
    """
    g = check_discount(gamma, allow_one=True)
    r = _reward_rows(rewards, None)
    import scipy.signal  # imported here: it costs ~0.6 s at start-up

    out = scipy.signal.lfilter([1.0], [1.0, -g], r[:, ::-1], axis=1)[:, ::-1]
    return np.ascontiguousarray(out, dtype=np.float64)


def trajectory_returns(trajectories: Trajectories, gamma: float = 1.0) -> FloatArray:
    """(n_episodes,) discounted returns of ragged episodes; an empty episode has return 0."""
    g = check_discount(gamma, allow_one=True)
    lengths = trajectories.lengths
    if lengths.size == 0:
        return np.zeros(0)
    rews = np.concatenate([ep.rews for ep in trajectories.episodes])
    episode = np.repeat(np.arange(lengths.size), lengths)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    t = np.arange(rews.size) - starts[episode]
    weighted = rews * g ** t.astype(np.float64)
    return np.bincount(episode, weights=weighted, minlength=lengths.size).astype(np.float64)


# -- policy evaluation in a Gymnasium env ---------------------------------------------------------


@dataclass(frozen=True, eq=False)
class EpisodeStats:
    """Per-episode results of :func:`evaluate_policy`."""

    returns: FloatArray
    """(n_episodes,) undiscounted returns."""
    discounted: FloatArray
    """(n_episodes,) returns discounted with the ``gamma`` passed to :func:`evaluate_policy`."""
    lengths: NDArray[np.int64]
    """(n_episodes,) number of steps of each episode."""
    terminated: NDArray[np.bool_]
    """(n_episodes,) True where the episode ended by termination (e.g. the goal was reached)
    rather than by truncation or ``max_steps``."""
    gamma: float
    """Discount of :attr:`discounted`."""

    @property
    def mean_return(self) -> float:
        """Mean undiscounted return."""
        return float(np.mean(self.returns))

    @property
    def mean_discounted(self) -> float:
        """Mean discounted return."""
        return float(np.mean(self.discounted))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the arrays."""
        return {
            "returns": self.returns.tolist(),
            "discounted": self.discounted.tolist(),
            "lengths": self.lengths.tolist(),
            "terminated": self.terminated.tolist(),
            "gamma": self.gamma,
        }


PolicyLike = Any
"""A callable ``obs (1, d) -> action`` or an object with SB3's ``predict(obs, deterministic=)``."""

RewardFn = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]
"""Batched reward ``r(obs (n, d), act (n, m), next_obs (n, d)) -> (n,)``."""


def _act(policy: PolicyLike, obs: NDArray[Any], space: gym.Space[Any]) -> Any:
    if hasattr(policy, "predict"):
        action, _ = policy.predict(obs, deterministic=True)
    elif callable(policy):
        action = policy(np.asarray(obs, dtype=np.float64).reshape(1, -1))
    else:
        raise ConfigError(f"policy must be callable or have predict(); got {type(policy).__name__}")
    if isinstance(space, gym.spaces.Discrete):
        return int(np.asarray(action).reshape(-1)[0])
    if isinstance(space, gym.spaces.Box):
        a = np.asarray(action, dtype=np.float64).reshape(space.shape)
        if not np.all(np.isfinite(a)):
            raise NonFiniteError(f"the policy returned a non-finite action {a.tolist()}")
        return np.clip(a, space.low, space.high).astype(space.dtype)
    raise ConfigError(f"unsupported action space {space}; use Box or Discrete")


def _episode_limit(env: gym.Env[Any, Any]) -> int:
    """The env's time limit: ``spec.max_episode_steps``, else an LQGEnv's own ``horizon``."""
    spec = getattr(env, "spec", None)
    spec_steps = getattr(spec, "max_episode_steps", None)
    if spec_steps is None:
        from frugalrl.envs.lqg_env import LQGEnv

        # A frugalrl LQGEnv built without gymnasium.make truncates itself after `horizon` steps.
        base = getattr(env, "unwrapped", env)
        spec_steps = base.horizon if isinstance(base, LQGEnv) else None
    if isinstance(spec_steps, bool) or not isinstance(spec_steps, int | np.integer):
        raise ParameterError(
            "the env has no time limit (no spec.max_episode_steps); make it with "
            "gymnasium.make(id, max_episode_steps=H) or pass max_steps to bound the episodes"
        )
    return int(spec_steps)


def evaluate_policy(
    env: gym.Env[Any, Any],
    policy: PolicyLike,
    n_episodes: int,
    *,
    seed: int,
    gamma: float = 1.0,
    max_steps: int | None = None,
    reward_fn: RewardFn | None = None,
) -> EpisodeStats:
    """Run the deterministic ``policy`` for ``n_episodes`` seeded episodes of ``env``.

    Episode ``i`` starts from ``env.reset(seed=s_i)`` with seeds drawn from
    ``np.random.default_rng(seed)``, so two policies evaluated with the same ``seed`` see the same
    initial states (common random numbers). Box actions are clipped to the action space.

    Args:
        env: a Gymnasium env (single, not vectorized).
        policy: callable on (1, d) observations (e.g. :class:`~frugalrl.rl.LinearGaussianPolicy`)
            or an SB3 model (its ``predict(obs, deterministic=True)`` is used).
        n_episodes: number of episodes, >= 1.
        seed: seed of the episodes' reset seeds.
        gamma: discount of :attr:`EpisodeStats.discounted`, in [0, 1].
        max_steps: cut episodes after this many steps; None uses the env's registered
            ``max_episode_steps`` (the ``TimeLimit`` of ``gymnasium.make``), or else the
            ``horizon`` of a frugalrl :class:`~frugalrl.envs.LQGEnv` built directly, and raises
            :class:`ParameterError` if there is neither.
        reward_fn: evaluate under this batched reward ``r(obs, act, next_obs)`` instead of the
            env's reward.
    """
    if int(n_episodes) < 1:
        raise ParameterError(f"n_episodes must be >= 1, got {n_episodes}")
    g = check_discount(gamma, allow_one=True)
    if max_steps is None:
        max_steps = _episode_limit(env)
    if int(max_steps) < 1:
        raise ParameterError(f"max_steps must be >= 1, got {max_steps}")
    seeds = np.random.default_rng(seed).integers(0, 2**31 - 1, size=int(n_episodes))
    returns = np.zeros(int(n_episodes))
    discounted = np.zeros(int(n_episodes))
    lengths = np.zeros(int(n_episodes), dtype=np.int64)
    terminated = np.zeros(int(n_episodes), dtype=np.bool_)
    for i, s in enumerate(seeds):
        obs, _ = env.reset(seed=int(s))
        for t in range(int(max_steps)):
            action = _act(policy, obs, env.action_space)
            next_obs, env_r, term, trunc, _ = env.step(action)
            if reward_fn is None:
                r = float(env_r)
            else:
                out = as_float_array(
                    "reward_fn output",
                    reward_fn(
                        np.asarray(obs, dtype=np.float64).reshape(1, -1),
                        np.asarray(action, dtype=np.float64).reshape(1, -1),
                        np.asarray(next_obs, dtype=np.float64).reshape(1, -1),
                    ),
                    finite=False,
                )
                if out.size != 1:
                    raise ShapeError(f"reward_fn must return one reward per row, got {out.shape}")
                r = float(out.reshape(-1)[0])
            if not np.isfinite(r):
                raise NonFiniteError(f"episode {i} step {t}: the reward is {r}")
            returns[i] += r
            discounted[i] += g**t * r
            lengths[i] = t + 1
            obs = next_obs
            if term or trunc:
                terminated[i] = bool(term)
                break
    return EpisodeStats(returns, discounted, lengths, terminated, g)
