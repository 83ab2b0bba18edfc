"""Rolling out policies in Gymnasium environments into datasets (SPEC §2; thesis §4.3.2).

:func:`collect` runs any ``gymnasium.Env`` with a policy that is a callable ``obs (d,) -> action``,
a stable-baselines3 model (anything with ``.predict(obs, deterministic=True)``) or ``None`` for
uniform random actions, with optional Gaussian action noise, and returns :class:`Trajectories`.
:func:`random_exploration_triplets` builds the "random exploration" datasets of thesis §4.3.2.

Encoding of spaces in the stored arrays (float64, one row per step):

- ``Box`` observations/actions are flattened to ``prod(shape)`` columns.
- ``Discrete`` observations/actions are **one column holding the index** as a float (the value
  passed to / returned by the env, ``start`` included), not a one-hot vector. One-hot encode
  them yourself where a method needs it.
- ``MultiDiscrete`` / ``MultiBinary`` actions are their integer vectors as float columns.

Determinism: every random draw comes from the ``rng`` argument. Each episode starts with
``env.reset(seed=s)``, ``s`` drawn from ``rng``, so the env's own randomness (initial state, noisy
dynamics) is reseeded per episode; random actions are drawn from ``rng``, never from
``env.action_space.sample()`` (whose generator is separate state). Same ``rng`` seed, same env,
same policy → identical data.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike
from tqdm.auto import tqdm

from frugalrl._validation import FloatArray
from frugalrl.data.types import Trajectories, Transitions, Triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError

__all__ = ["Policy", "SupportsPredict", "collect", "random_exploration_triplets"]

_SEED_HIGH = 2**31 - 1


@runtime_checkable
class SupportsPredict(Protocol):
    """A stable-baselines3-like model: ``predict(obs, deterministic=True) -> (action, state)``."""

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> Any:
        """Action for one observation (first element of the returned tuple)."""
        ...


Policy = Callable[[FloatArray], ArrayLike] | SupportsPredict | None


@dataclass(frozen=True)
class _Codec:
    """How one space is stored as float columns (see the module docstring)."""

    space: spaces.Space[Any]
    """The Gymnasium space."""
    dim: int
    """Number of stored columns."""

    @classmethod
    def of(cls, space: spaces.Space[Any], what: str) -> _Codec:
        if isinstance(space, spaces.Box):
            return cls(space, int(np.prod(space.shape, dtype=np.int64)))
        if isinstance(space, spaces.Discrete):
            return cls(space, 1)
        if what == "action" and isinstance(space, spaces.MultiDiscrete | spaces.MultiBinary):
            return cls(space, int(np.prod(space.shape, dtype=np.int64)))
        kinds = (
            "Box or Discrete"
            if what == "observation"
            else "Box, Discrete, MultiDiscrete, MultiBinary"
        )
        raise ParameterError(
            f"unsupported {what} space {type(space).__name__}; frugalrl datasets need {kinds} "
            "(wrap the env, e.g. with gymnasium.wrappers.FlattenObservation)"
        )

    def to_row(self, x: Any) -> FloatArray:
        return np.asarray(x, dtype=np.float64).reshape(-1)

    def random(self, rng: np.random.Generator) -> FloatArray:
        """A uniform random element of the space, as a stored row, drawn from ``rng``."""
        s = self.space
        if isinstance(s, spaces.Box):
            return rng.uniform(s.low.reshape(-1), s.high.reshape(-1)).astype(np.float64)
        if isinstance(s, spaces.Discrete):
            return np.array([float(s.start + rng.integers(s.n))])
        if isinstance(s, spaces.MultiDiscrete):
            nvec = s.nvec.reshape(-1)
            return (s.start.reshape(-1) + rng.integers(0, nvec)).astype(np.float64)
        return rng.integers(0, 2, size=self.dim).astype(np.float64)

    def to_env(self, row: FloatArray) -> Any:
        """The stored row as the env expects it."""
        s = self.space
        if isinstance(s, spaces.Box):
            return row.reshape(s.shape).astype(s.dtype)
        if isinstance(s, spaces.Discrete):
            return np.int64(row[0])
        return row.reshape(s.shape).astype(s.dtype)

    def check_action(self, raw: Any) -> FloatArray:
        """Convert a policy output to a stored row, checking its size and (integer) values."""
        try:
            row = np.asarray(raw, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"the policy returned a non-numeric action {raw!r}: {exc}") from None
        if row.size != self.dim:
            raise ShapeError(
                f"the policy returned an action of {row.size} value(s) (shape "
                f"{np.shape(raw)}), the action space {self.space} needs {self.dim}"
            )
        if not np.all(np.isfinite(row)):
            raise NonFiniteError(f"the policy returned a non-finite action {row.tolist()}")
        if not isinstance(self.space, spaces.Box) and (
            not np.all(row == np.round(row)) or not self.space.contains(self.to_env(row))
        ):
            raise ParameterError(
                f"the policy returned action {row.tolist()}, which is not in {self.space}"
            )
        return row


def _noise_std(std: ArrayLike, codec: _Codec) -> FloatArray:
    arr = np.asarray(std, dtype=np.float64)
    if arr.ndim > 1 or (arr.ndim == 1 and arr.shape[0] != codec.dim):
        raise ShapeError(
            f"action_noise_std must be a scalar or have {codec.dim} entries, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ParameterError(f"action_noise_std must be finite and >= 0, got {arr.tolist()}")
    if np.any(arr > 0) and not isinstance(codec.space, spaces.Box):
        raise ParameterError(
            f"Gaussian action noise needs a Box action space, the env has {codec.space}"
        )
    return np.broadcast_to(arr, (codec.dim,)).astype(np.float64)


def _positive_int(name: str, v: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
        raise ParameterError(f"{name} must be an integer >= 1, got {v!r}")
    return int(v)


def _check_count(name: str, v: int | None) -> int | None:
    return None if v is None else _positive_int(name, v)


def _make_actor(
    policy: Policy, codec: _Codec, rng: np.random.Generator
) -> Callable[[Any], FloatArray]:
    """A function raw observation → stored action row (before noise)."""
    if policy is None:
        s = codec.space
        if isinstance(s, spaces.Box) and not (
            np.all(np.isfinite(s.low)) and np.all(np.isfinite(s.high))
        ):
            raise ParameterError(
                f"uniform random actions need finite action bounds, the env has {s}; "
                "pass a policy instead"
            )
        return lambda _obs: codec.random(rng)
    if isinstance(policy, SupportsPredict):
        model = policy
        return lambda obs: codec.check_action(model.predict(obs, deterministic=True)[0])
    if callable(policy):
        fn = policy
        return lambda obs: codec.check_action(fn(np.asarray(obs, dtype=np.float64).reshape(-1)))
    raise ParameterError(
        f"policy must be None, a callable obs -> action or a model with .predict, "
        f"got {type(policy).__name__}"
    )


@dataclass(frozen=True)
class _Budget:
    """The checked step/episode budget of one :func:`collect` call."""

    n_steps: int | None
    """Total steps to collect (``None``: count episodes instead)."""
    n_episodes: int | None
    """Complete episodes to collect (``None``: count steps instead)."""
    max_episode_steps: int | None
    """Cut every episode after this many steps (``None``: no cut of our own)."""


@dataclass(frozen=True)
class _Rollout:
    """How :func:`collect` turns observations into stored rows and env actions."""

    obs_codec: _Codec
    """Codec of the observation space."""
    act_codec: _Codec
    """Codec of the action space."""
    noise_std: FloatArray
    """Std of the Gaussian action noise, one value per action column."""
    noisy: bool
    """Whether any ``noise_std`` entry is positive (noise is drawn only then)."""
    low: FloatArray | None
    """Lower Box action bounds, flattened (``None``: not a Box action space)."""
    high: FloatArray | None
    """Upper Box action bounds, flattened (``None``: not a Box action space)."""
    actor: Callable[[Any], FloatArray]
    """Raw observation → stored action row, before noise."""


def _check_budget(
    env: Any,
    rng: Any,
    n_steps: int | None,
    n_episodes: int | None,
    max_episode_steps: int | None,
) -> _Budget:
    """Check ``env``, ``rng`` and the budget arguments of :func:`collect`, in that order."""
    if not isinstance(env, gym.Env):
        raise ParameterError(f"env must be a gymnasium.Env, got {type(env).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(
            f"rng must be a numpy.random.Generator (np.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )
    n_steps = _check_count("n_steps", n_steps)
    n_episodes = _check_count("n_episodes", n_episodes)
    max_episode_steps = _check_count("max_episode_steps", max_episode_steps)
    if (n_steps is None) == (n_episodes is None):
        raise ParameterError("give exactly one of n_steps and n_episodes")
    return _Budget(n_steps, n_episodes, max_episode_steps)


def _make_rollout(
    env: gym.Env[Any, Any], policy: Policy, rng: np.random.Generator, action_noise_std: ArrayLike
) -> _Rollout:
    """The codecs, checked noise, action bounds and actor of one :func:`collect` call."""
    obs_codec = _Codec.of(env.observation_space, "observation")
    act_codec = _Codec.of(env.action_space, "action")
    noise_std = _noise_std(action_noise_std, act_codec)
    noisy = bool(np.any(noise_std > 0))
    box = act_codec.space if isinstance(act_codec.space, spaces.Box) else None
    low = None if box is None else box.low.reshape(-1).astype(np.float64)
    high = None if box is None else box.high.reshape(-1).astype(np.float64)
    actor = _make_actor(policy, act_codec, rng)
    return _Rollout(obs_codec, act_codec, noise_std, noisy, low, high, actor)


def _choose_action(
    roll: _Rollout, raw_obs: Any, rng: np.random.Generator
) -> tuple[Any, FloatArray]:
    """The action for ``raw_obs``: the value passed to the env and its stored row (noise added
    from ``rng``, then clipped to Box bounds, then cast to the space)."""
    act = roll.actor(raw_obs)
    if roll.noisy:
        act = act + roll.noise_std * rng.standard_normal(roll.act_codec.dim)
    if roll.low is not None and roll.high is not None:
        act = np.clip(act, roll.low, roll.high)
    env_act = roll.act_codec.to_env(act)
    return env_act, roll.act_codec.to_row(env_act)  # store exactly what the env received


def _run_episode(
    env: gym.Env[Any, Any],
    roll: _Rollout,
    budget: _Budget,
    rng: np.random.Generator,
    steps_done: int,
    bar: Any,
) -> tuple[Transitions, int]:
    """Reset ``env`` (seed drawn from ``rng``) and roll out one episode until it terminates,
    truncates or is cut; returns it and the updated total of steps done."""
    n_steps, max_episode_steps = budget.n_steps, budget.max_episode_steps
    raw_obs, _ = env.reset(seed=int(rng.integers(_SEED_HIGH)))
    obs_rows: list[FloatArray] = []
    act_rows: list[FloatArray] = []
    next_rows: list[FloatArray] = []
    rews: list[float] = []
    terms: list[bool] = []
    truncs: list[bool] = []
    while True:
        env_act, act = _choose_action(roll, raw_obs, rng)
        raw_next, reward, terminated, truncated, _ = env.step(env_act)
        steps_done += 1
        cut = (max_episode_steps is not None and len(rews) + 1 >= max_episode_steps) or (
            n_steps is not None and steps_done >= n_steps
        )
        obs_rows.append(roll.obs_codec.to_row(raw_obs))
        act_rows.append(act)
        next_rows.append(roll.obs_codec.to_row(raw_next))
        rews.append(float(reward))
        terms.append(bool(terminated))
        truncs.append(bool(truncated) or (cut and not terminated))
        if n_steps is not None:
            bar.update(1)
        if terms[-1] or truncs[-1]:
            break
        raw_obs = raw_next
    episode = Transitions(
        np.array(obs_rows),
        np.array(act_rows),
        np.array(rews),
        np.array(next_rows),
        np.array(terms),
        np.array(truncs),
    )
    return episode, steps_done


def collect(
    env: gym.Env[Any, Any],
    policy: Policy = None,
    *,
    n_steps: int | None = None,
    n_episodes: int | None = None,
    rng: np.random.Generator,
    action_noise_std: ArrayLike = 0.0,
    max_episode_steps: int | None = None,
    progress: bool = False,
) -> Trajectories:
    """Roll out ``policy`` in ``env`` for ``n_steps`` steps or ``n_episodes`` episodes.

    Args:
        env: any ``gymnasium.Env`` with a Box/Discrete observation space; it is reset (with seeds
            drawn from ``rng``) but not closed.
        policy: a callable receiving the observation flattened to a float64 ``(d,)`` array and
            returning an action; a stable-baselines3 model (its ``predict(obs,
            deterministic=True)`` receives the raw observation, as in training); or ``None`` for
            actions uniform over the action space (Box bounds must be finite), drawn from ``rng``.
        n_steps: total number of steps (exactly one of ``n_steps`` / ``n_episodes``). The last
            episode is cut when the budget is spent; its last step is marked ``truncated``.
        n_episodes: number of complete episodes. The env must end episodes (terminate, or a time
            limit: its own ``TimeLimit`` or ``max_episode_steps``), otherwise this never returns.
        rng: source of every random draw (reset seeds, random actions, noise).
        action_noise_std: std of Gaussian noise added to each action, a scalar or one value per
            action column (Box actions only). Every Box action — noisy or not, from any policy —
            is clipped to the space's bounds before stepping. The stored action is exactly the one
            the env received (clipped, and cast to the space dtype, e.g. float32).
        max_episode_steps: cut episodes after this many steps (marked ``truncated``), on top of
            any time limit of the env.
        progress: show a tqdm progress bar.

    Returns:
        The episodes in collection order; ``terminated``/``truncated`` are as the env reported,
        plus ``truncated`` where this function cut an episode that had not terminated.
    """
    budget = _check_budget(env, rng, n_steps, n_episodes, max_episode_steps)
    roll = _make_rollout(env, policy, rng, action_noise_std)
    n_steps, n_episodes = budget.n_steps, budget.n_episodes
    total = n_steps if n_steps is not None else n_episodes
    episodes: list[Transitions] = []
    steps_done = 0
    with tqdm(
        total=total, disable=not progress, unit="step" if n_steps is not None else "episode"
    ) as bar:
        while (n_steps is None or steps_done < n_steps) and (
            n_episodes is None or len(episodes) < n_episodes
        ):
            episode, steps_done = _run_episode(env, roll, budget, rng, steps_done, bar)
            episodes.append(episode)
            if n_episodes is not None:
                bar.update(1)
    return Trajectories(tuple(episodes))


def random_exploration_triplets(
    env: gym.Env[Any, Any],
    n: int,
    *,
    rng: np.random.Generator,
    episode_length: int | None = None,
    progress: bool = False,
) -> Triplets:
    """``n`` triplets ``(s, a, s')`` from uniform random actions: the datasets of thesis §4.3.2.

    The thesis says only that all datasets were "collected via random exploration on their
    respective environments"; it does not say the envs were reset to random states. So episodes
    start from the env's own initial-state distribution (``env.reset``), take actions uniform over
    the action space (from ``rng``), and end when the env terminates or truncates them, or after
    ``episode_length`` steps (``None``: the env's own time limit only). Triplets of all episodes
    are concatenated; an episode end is not marked in triplets.
    """
    trajs = collect(
        env,
        None,
        n_steps=_positive_int("n", n),
        rng=rng,
        max_episode_steps=episode_length,
        progress=progress,
    )
    return trajs.flatten().triplets()
