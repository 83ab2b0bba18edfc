"""A small stochastic gridworld, the finite MDP on which the tabular baselines are tested.

States are the cells of a ``size × size`` grid (row-major index ``r·size + c``); actions are
right, up, left, down and stay; a move succeeds with probability ``1 - slip`` and otherwise a
uniformly random one of the five actions is taken; moves into a wall stay put. The reward is a
state reward (``R[s, a] = r(s)``), by default 1 in the goal cell and 0 elsewhere.
:func:`sample_tabular_trajectories` draws trajectories of a (time-varying) stochastic policy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.errors import ParameterError, ShapeError
from frugalrl.rl.tabular import FiniteMDP

__all__ = ["gridworld_mdp", "sample_tabular_trajectories"]

_MOVES = np.array([[0, 1], [-1, 0], [0, -1], [1, 0], [0, 0]])


def gridworld_mdp(
    size: int,
    *,
    gamma: float = 0.9,
    slip: float = 0.1,
    state_reward: ArrayLike | None = None,
) -> FiniteMDP:
    """The gridworld MDP (module docstring); ``state_reward`` (size²,) defaults to a goal of 1 in
    the last cell."""
    n = int(size)
    if n < 2:
        raise ParameterError(f"size must be >= 2, got {size}")
    if not 0.0 <= float(slip) < 1.0:
        raise ParameterError(f"slip must lie in [0, 1), got {slip}")
    g = check_discount(gamma)
    S, A = n * n, len(_MOVES)
    rc = np.stack(np.divmod(np.arange(S), n), axis=1)  # (S, 2)
    dest = np.clip(rc[:, None, :] + _MOVES[None, :, :], 0, n - 1)
    nxt = dest[..., 0] * n + dest[..., 1]  # (S, A)
    T = np.zeros((S, A, S))
    T[np.arange(S)[:, None], np.arange(A)[None, :], nxt] = 1.0
    P = (1 - slip) * T + slip * T.mean(axis=1, keepdims=True)
    if state_reward is None:
        r = np.zeros(S)
        r[-1] = 1.0
    else:
        r = as_float_array("state_reward", state_reward, ndim=1)
        if r.shape != (S,):
            raise ShapeError(f"state_reward must have {S} entries, got {r.shape}")
    return FiniteMDP(P, np.repeat(r[:, None], A, axis=1), g)


def sample_tabular_trajectories(
    mdp: FiniteMDP,
    policy: ArrayLike,
    init_dist: ArrayLike,
    horizon: int,
    n: int,
    rng: np.random.Generator,
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``n`` trajectories of ``horizon`` steps: state and action indices, each (n, horizon).

    ``policy`` is (S, A) stationary or (T, S, A) time-varying action probabilities.
    """
    pol = as_float_array("policy", policy, ndim=(2, 3))
    T = int(horizon)
    pol = np.broadcast_to(pol, (T, *pol.shape)) if pol.ndim == 2 else pol
    if pol.shape[0] < T:
        raise ShapeError(f"a time-varying policy needs >= {T} steps, got {pol.shape[0]}")
    d0: FloatArray = as_float_array("init_dist", init_dist, ndim=1)
    states = np.empty((int(n), T), dtype=np.int64)
    actions = np.empty((int(n), T), dtype=np.int64)
    s = rng.choice(mdp.n_states, size=int(n), p=d0 / d0.sum())
    for t in range(T):
        a = _draw(pol[t][s], rng)
        states[:, t], actions[:, t] = s, a
        s = _draw(mdp.P[s, a], rng)
    return states, actions


def _draw(probs: FloatArray, rng: np.random.Generator) -> NDArray[np.int64]:
    c = np.cumsum(probs, axis=1)
    u = rng.random((probs.shape[0], 1)) * c[:, -1:]
    return np.asarray(np.minimum((u > c).sum(axis=1), probs.shape[1] - 1), dtype=np.int64)
