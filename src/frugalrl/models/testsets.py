"""Test sets for target transition models (thesis §4.3.2.1; SPEC §8; issue 8 part 3).

A model of continuous Mountain Car fitted on a few hundred random-exploration triplets is only
useful if it also predicts where a controller will take the car. Three seeded builders, each
returning :class:`~frugalrl.data.Triplets` in the env's own units (normalize them with the
target's normalizer before computing §4.3.2.1 errors):

- :func:`random_exploration_test_triplets`: the thesis's test set — uniform random actions from
  the env's own initial states (:func:`frugalrl.data.random_exploration_triplets`). On Mountain
  Car these states stay near the valley bottom.
- :func:`uniform_box_triplets`: states uniform over the observation box (for Mountain Car
  ``x ∈ [−1.2, 0.6]``, ``v ∈ [−0.07, 0.07]``, read from ``observation_space``), actions uniform
  over the action box, one real step each from that state (the unwrapped env's ``state`` is set,
  so the step is the env's own dynamics).
- :func:`goal_trajectory_triplets`: states along real trajectories of a controller that reaches
  the goal, by default the energy-pumping controller ``a = sign(v)``
  (:func:`energy_pumping_action`). Every complete episode must end at the goal; a controller
  that times out is refused.

:func:`build_test_sets` draws the three from one seed (independent child streams). Same ``rng``
seed → identical triplets.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray
from frugalrl.data.collect import collect, random_exploration_triplets
from frugalrl.data.types import Triplets
from frugalrl.envs.ids import make_env
from frugalrl.errors import ConfigError, ParameterError

__all__ = [
    "DEFAULT_ENV_ID",
    "TEST_SET_NAMES",
    "box_triplets_of",
    "build_test_sets",
    "energy_pumping_action",
    "goal_trajectory_triplets",
    "random_exploration_test_triplets",
    "simulator_mismatch",
    "state_box",
    "step_from_states",
    "uniform_box_triplets",
]

DEFAULT_ENV_ID = "MountainCarContinuous-v0"
"""The thesis's target task (Appendix A.12-A.17)."""
TEST_SET_NAMES = ("random_exploration", "uniform_box", "goal_trajectories")
"""Names of the three test sets, in the order :func:`build_test_sets` returns them."""

_SEED_HIGH = 2**31 - 1


def _count(name: str, n: object) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or int(n) < 1:
        raise ParameterError(f"{name} must be an integer >= 1, got {n!r}")
    return int(n)


def _check_rng(rng: object) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(
            f"rng must be a numpy.random.Generator (np.random.default_rng(seed)), "
            f"got {type(rng).__name__}"
        )
    return rng


def _make(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> gym.Env[Any, Any]:
    # A registered id only: "module:Env" would import code (frugalrl.envs.ids).
    if not isinstance(env_id, str) or not env_id:
        raise ParameterError(f"env_id must be a Gymnasium id string, got {env_id!r}")
    if env_kwargs is not None and not isinstance(env_kwargs, Mapping):
        raise ParameterError(f"env_kwargs must be a mapping, got {type(env_kwargs).__name__}")
    try:
        return make_env(env_id, **dict(env_kwargs or {}))
    except ConfigError as exc:
        raise ParameterError(str(exc)) from None


def _box(space: spaces.Space[Any], what: str, env_id: str) -> tuple[FloatArray, FloatArray]:
    if not isinstance(space, spaces.Box):
        raise ParameterError(f"{env_id} has a {type(space).__name__} {what} space; a Box is needed")
    low = space.low.reshape(-1).astype(np.float64)
    high = space.high.reshape(-1).astype(np.float64)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ParameterError(
            f"{env_id}'s {what} space {space} is unbounded; pass finite bounds with low=/high="
        )
    return low, high


def state_box(env_id: str = DEFAULT_ENV_ID) -> tuple[FloatArray, FloatArray]:
    """``(low, high)`` of the env's observation box (Mountain Car: ``[−1.2, −0.07]``,
    ``[0.6, 0.07]``)."""
    env = _make(env_id)
    try:
        return _box(env.observation_space, "observation", env_id)
    finally:
        env.close()


def random_exploration_test_triplets(
    n: int,
    *,
    rng: np.random.Generator,
    env_id: str = DEFAULT_ENV_ID,
    episode_length: int | None = None,
) -> Triplets:
    """``n`` random-exploration triplets (the thesis's test set, §4.3.2.1): uniform random
    actions from the env's own initial states, episodes cut at ``episode_length`` steps
    (``None``: the env's time limit)."""
    n = _count("n", n)
    _check_rng(rng)
    env = _make(env_id)
    try:
        return random_exploration_triplets(env, n, rng=rng, episode_length=episode_length)
    finally:
        env.close()


def uniform_box_triplets(
    n: int,
    *,
    rng: np.random.Generator,
    env_id: str = DEFAULT_ENV_ID,
    low: ArrayLike | None = None,
    high: ArrayLike | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
) -> Triplets:
    """``n`` triplets whose states are uniform over the state box, actions uniform over the
    action box, and ``s'`` one real step of the env (``gym.make(env_id, **env_kwargs)``) from
    ``s``.

    The box defaults to the env's ``observation_space`` (Mountain Car: ``x ∈ [−1.2, 0.6]``,
    ``v ∈ [−0.07, 0.07]``); ``low`` / ``high`` override it (needed where the space is unbounded).
    The unwrapped env is put in each drawn state before stepping (its ``state`` attribute, or a
    MuJoCo env's ``set_state(qpos, qvel)``), so this works for envs whose observation is their
    state (Mountain Car, CartPole, InvertedPendulum), not for Pendulum, whose observation
    ``(cos θ, sin θ, θ̇)`` is not its state.
    """
    n = _count("n", n)
    _check_rng(rng)
    env = _make(env_id, env_kwargs)
    try:
        return box_triplets_of(env, n, rng=rng, low=low, high=high)
    finally:
        env.close()


def box_triplets_of(
    env: gym.Env[Any, Any],
    n: int,
    *,
    rng: np.random.Generator,
    low: ArrayLike | None = None,
    high: ArrayLike | None = None,
) -> Triplets:
    """:func:`uniform_box_triplets` on an env you built yourself (e.g. one whose physics a
    factory changed after ``gym.make``): states uniform over ``[low, high]`` (default: the
    observation box), actions uniform over the action box, one step of ``env`` from each."""
    n = _count("n", n)
    _check_rng(rng)
    env_id = _env_name(env)
    if low is None or high is None:
        box_low, box_high = _box(env.observation_space, "observation", env_id)
    if low is not None:
        box_low = np.asarray(low, dtype=np.float64).reshape(-1)
    if high is not None:
        box_high = np.asarray(high, dtype=np.float64).reshape(-1)
    if box_low.shape != box_high.shape or not np.all(box_low <= box_high):
        raise ParameterError(
            f"the state box needs low <= high of equal sizes, got {box_low} and {box_high}"
        )
    if not (np.all(np.isfinite(box_low)) and np.all(np.isfinite(box_high))):
        raise ParameterError("the state box bounds must be finite")
    a_low, a_high = _box(env.action_space, "action", env_id)
    obs = rng.uniform(box_low, box_high, size=(n, box_low.size))
    acts = rng.uniform(a_low, a_high, size=(n, a_low.size))
    env.reset(seed=int(rng.integers(_SEED_HIGH)))
    acts, next_obs = _step_from(env, env_id, obs, acts)
    return Triplets(obs, acts, next_obs)


def step_from_states(env: gym.Env[Any, Any], obs: ArrayLike, acts: ArrayLike) -> Triplets:
    """One real step of ``env`` from each state ``obs[i]`` with action ``acts[i]``: the
    unwrapped env is put in the state (its ``state`` attribute, or MuJoCo's ``set_state(qpos,
    qvel)``), so this works for envs whose observation is their state. Call ``env.reset`` once
    before. Returns the triplets, actions as the env received them."""
    o = np.asarray(obs, dtype=np.float64)
    a = np.asarray(acts, dtype=np.float64)
    if o.ndim != 2 or a.ndim != 2 or o.shape[0] != a.shape[0]:
        raise ParameterError(
            f"obs and acts must be (n, d_s) and (n, d_a) arrays, got {o.shape} and {a.shape}"
        )
    a, next_obs = _step_from(env, _env_name(env), o, a)
    return Triplets(o, a, next_obs)


def _env_name(env: gym.Env[Any, Any]) -> str:
    spec = getattr(env, "spec", None)
    return str(getattr(spec, "id", None) or type(env.unwrapped).__name__)


def _state_setter(
    env: gym.Env[Any, Any], env_id: str, obs: FloatArray
) -> Callable[[FloatArray], None]:
    """A function that puts the unwrapped env in the state whose observation is its argument:
    the ``state`` attribute of a classic-control env, or ``set_state(qpos, qvel)`` of a MuJoCo env
    whose observation is ``(qpos, qvel)`` (InvertedPendulum; checked on ``obs[0]``). Anything
    else is refused."""
    inner: Any = env.unwrapped
    dim = obs.shape[1]
    if hasattr(inner, "state"):
        if np.asarray(inner.state).size != dim:
            raise ParameterError(
                f"{env_id}'s state has {np.asarray(inner.state).size} entries but its "
                f"observation {dim}; uniform-box test sets need observation = state"
            )

        def put_state(s: FloatArray) -> None:
            inner.state = s.copy()

        return put_state
    model = getattr(inner, "model", None)
    if model is not None and callable(getattr(inner, "set_state", None)):
        nq, nv = int(model.nq), int(model.nv)
        if nq + nv == dim and callable(getattr(inner, "_get_obs", None)):

            def put_mujoco(s: FloatArray) -> None:
                inner.set_state(s[:nq], s[nq:])

            if obs.shape[0]:
                put_mujoco(obs[0])
                seen = np.asarray(inner._get_obs(), dtype=np.float64).reshape(-1)
                if seen.shape != obs[0].shape or not np.allclose(seen, obs[0], atol=1e-9):
                    raise ParameterError(
                        f"{env_id}'s observation is not (qpos, qvel) after set_state; "
                        "uniform-box test sets need observation = state"
                    )
            return put_mujoco
        raise ParameterError(
            f"{env_id}'s observation ({dim} entries) is not its MuJoCo state (qpos, qvel: "
            f"{nq} + {nv}); uniform-box test sets need observation = state"
        )
    raise ParameterError(
        f"{env_id} has no settable 'state' attribute; uniform-box test sets need an env "
        "whose observation is its state"
    )


def _step_from(
    env: gym.Env[Any, Any], env_id: str, obs: FloatArray, acts: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """One real step of ``env`` from each state ``obs[i]`` with action ``acts[i]`` (the
    unwrapped env put in that state by :func:`_state_setter`); returns the actions as the env
    received them and the next observations."""
    inner: Any = env.unwrapped
    put = _state_setter(env, env_id, obs)
    act_dtype = env.action_space.dtype
    act_shape = env.action_space.shape
    next_obs = np.empty_like(obs)
    # One real step per row: the env's own dynamics, no vectorized copy of them.
    for i in range(obs.shape[0]):
        put(obs[i])
        raw, *_ = inner.step(acts[i].astype(act_dtype).reshape(act_shape))
        next_obs[i] = np.asarray(raw, dtype=np.float64).reshape(-1)
    # The stored action is exactly the one the env received.
    return acts.astype(act_dtype).astype(np.float64), next_obs


def simulator_mismatch(
    rows: Triplets,
    *,
    env_id: str,
    env_kwargs: Mapping[str, Any] | None = None,
    max_rows: int = 200,
) -> float:
    """How far ``rows`` (env units) are from the simulator ``env_id`` (made with
    ``env_kwargs``): the largest ``|s'_sim − s'| / σ`` over the first ``max_rows`` rows and the
    state columns, where ``s'_sim`` is one real step from each row's ``(s, a)`` and ``σ`` the
    column's standard deviation of ``s'`` in ``rows`` (1 where it is 0). Data recorded from that
    simulator give ≈ 1e-6 (float32 observations); another physics (a changed power, gravity or
    mass) gives ≳ 1e-2. Raises :class:`ParameterError` for an env whose observation is not its
    state."""
    if not isinstance(rows, Triplets):
        raise ParameterError(f"rows must be Triplets, got {type(rows).__name__}")
    rows.require_nonempty()
    part = rows[: _count("max_rows", max_rows)]
    env = _make(env_id, env_kwargs)
    try:
        env.reset(seed=0)
        _, sim = _step_from(env, env_id, part.obs, part.acts)
    finally:
        env.close()
    spread = rows.next_obs.std(axis=0)
    spread = np.where(spread > 0, spread, 1.0)
    return float(np.max(np.abs(sim - part.next_obs) / spread))


def energy_pumping_action(obs: FloatArray) -> FloatArray:
    """The energy-pumping controller of Mountain Car: full throttle along the velocity,
    ``a = +1`` if ``v ≥ 0`` else ``−1`` (``obs = (x, v)``)."""
    v = float(np.asarray(obs, dtype=np.float64).reshape(-1)[1])
    return np.array([1.0 if v >= 0 else -1.0])


def goal_trajectory_triplets(
    n: int,
    *,
    rng: np.random.Generator,
    env_id: str = DEFAULT_ENV_ID,
    policy: Callable[[FloatArray], ArrayLike] | None = None,
    action_noise_std: float = 0.0,
    max_episode_steps: int | None = None,
) -> Triplets:
    """``n`` triplets along real episodes of a controller that reaches the goal.

    ``policy`` maps a ``(d_s,)`` observation to an action (default
    :func:`energy_pumping_action`, which on Mountain Car reaches the goal from every initial
    state in about 100-120 steps); ``action_noise_std`` adds Gaussian noise (clipped to the
    action box). Episodes start from the env's initial states (seeds from ``rng``). Every
    complete episode must terminate (reach the goal) before the env's time limit or
    ``max_episode_steps``; otherwise :class:`~frugalrl.errors.ParameterError`: the controller
    does not reach the goal. The last episode is cut when ``n`` steps are collected.
    """
    n = _count("n", n)
    _check_rng(rng)
    if max_episode_steps is not None:
        max_episode_steps = _count("max_episode_steps", max_episode_steps)
    fn = energy_pumping_action if policy is None else policy
    if not callable(fn):
        raise ParameterError(f"policy must be a callable obs -> action, got {type(fn).__name__}")
    env = _make(env_id)
    try:
        trajs = collect(
            env,
            fn,
            n_steps=n,
            rng=rng,
            action_noise_std=action_noise_std,
            max_episode_steps=max_episode_steps,
        )
    finally:
        env.close()
    episodes = trajs.episodes
    for k, ep in enumerate(episodes):
        complete = k < len(episodes) - 1 or bool(ep.terminated[-1])
        if complete and not bool(ep.terminated[-1]):
            raise ParameterError(
                f"the controller did not reach the goal of {env_id} in episode {k + 1} "
                f"({len(ep)} steps); pass a policy that reaches it"
            )
    return trajs.flatten().triplets()


def build_test_sets(
    n: int,
    *,
    seed: int,
    env_id: str = DEFAULT_ENV_ID,
    episode_length: int | None = None,
) -> dict[str, Triplets]:
    """The three test sets of ``n`` triplets each (names in :data:`TEST_SET_NAMES`), drawn from
    independent child streams of ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
        raise ParameterError(f"seed must be a non-negative integer, got {seed!r}")
    r_rand, r_box, r_goal = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
    )
    return {
        "random_exploration": random_exploration_test_triplets(
            n, rng=r_rand, env_id=env_id, episode_length=episode_length
        ),
        "uniform_box": uniform_box_triplets(n, rng=r_box, env_id=env_id),
        "goal_trajectories": goal_trajectory_triplets(n, rng=r_goal, env_id=env_id),
    }
