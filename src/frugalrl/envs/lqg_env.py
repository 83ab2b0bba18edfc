"""The LQG control problem as a Gymnasium environment (thesis Appendix A.1, eqs. A.1, A.8-A.11).

:class:`LQGEnv` is a thin stateful shell around an :class:`~frugalrl.envs.lqg.LQGSystem`: each
step delegates to :meth:`BatchedLQG.step <frugalrl.envs.lqg.BatchedLQG.step>` on a batch of one
row, with the environment's own ``np_random`` as the generator. The single-environment simulator
and the vectorized one therefore draw initial states and process noise in exactly the same way,
and for the same noise a step of the environment equals :func:`~frugalrl.envs.lqg.lqg_step`.

The simulation always runs in float64 (so the closed forms of :mod:`frugalrl.envs.lqg` stay
exact); only the observations returned, and the spaces, use the env's ``dtype`` (float32 by
default, as Stable-Baselines3 expects; ``dtype=np.float64`` returns the simulated state exactly).
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from frugalrl._registration import DEFAULT_HORIZON
from frugalrl._validation import FloatArray, as_float_array, check_positive
from frugalrl.envs.lqg import BatchedLQG, LQGSystem
from frugalrl.errors import ConfigError, NonFiniteError, ParameterError, ShapeError

__all__ = ["DEFAULT_HORIZON", "LQGEnv", "noise_covariance"]

_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))


def _space_dtype(dtype: Any) -> np.dtype[Any]:
    dt: np.dtype[Any] | None = None
    if dtype is not None:  # np.dtype(None) is float64: refuse None rather than guess
        try:
            dt = np.dtype(dtype)
        except TypeError:
            dt = None
    for allowed in _DTYPES:
        if dt is not None and dt == allowed:
            return allowed
    raise ParameterError(f"dtype must be np.float32 (the default) or np.float64, got {dtype!r}")


def noise_covariance(noise: Any, n: int) -> FloatArray:
    """Process-noise covariance ``V`` (n, n) from a scalar variance (``V = noise · I``) or a matrix.

    Raises :class:`ShapeError` for a matrix of the wrong size and :class:`ParameterError` for a
    negative variance (a non-PSD matrix is rejected later by :class:`LQGSystem`).
    """
    arr = as_float_array("noise", noise, ndim=(0, 2))
    if arr.ndim == 0:
        if arr < 0:
            raise ParameterError(f"the noise variance must be >= 0, got {float(arr)}")
        return np.asarray(float(arr) * np.eye(n), dtype=np.float64)
    if arr.shape != (n, n):
        raise ShapeError(f"the noise covariance must have shape ({n}, {n}), got {arr.shape}")
    return arr


def _init_bound(name: str, value: Any, n: int) -> FloatArray:
    arr = as_float_array(name, value, ndim=(0, 1))
    if arr.ndim == 1 and arr.shape != (n,):
        raise ShapeError(f"{name} must be a scalar or have shape ({n},), got {arr.shape}")
    return np.asarray(np.broadcast_to(arr, (n,)), dtype=np.float64).copy()


def _fmt(x: FloatArray | None) -> str:
    return "None" if x is None else "[" + ", ".join(f"{v:.4f}" for v in x) + "]"


class LQGEnv(gym.Env[NDArray[np.floating[Any]], NDArray[np.floating[Any]]]):
    """Discrete-time linear-quadratic-Gaussian control (thesis Appendix A.1).

    ## Description

    The state follows the linear dynamics ``x' = A x + B u + v`` (A.11) with Gaussian process
    noise ``v ~ N(0, V)``, and the agent is rewarded for holding the state at a goal ``x̄`` with
    little effort (A.10). The goal must be an equilibrium: ``ū`` solves ``x̄ = A x̄ + B ū``.
    Closed forms (optimal gain, exact value and Q-functions of affine policies) are available for
    :attr:`system` in :mod:`frugalrl.envs.lqg`; they are exact as long as neither bound below is
    hit.

    ## Action Space

    A ``Box`` of shape ``(m,)`` and the env's ``dtype`` (float32 by default): the control ``u``.
    Unbounded (``±inf``) by default; with ``action_bound=b`` it is ``[-b, b]^m`` and actions
    outside are **clipped** to it before they are applied. The reward is charged on the applied
    (clipped) action.

    ## Observation Space

    A ``Box`` of shape ``(n,)`` and the env's ``dtype`` (float32 by default): the full state ``x``
    (the system is fully observed, so the output equation A.2 is the identity). The state itself
    is simulated in float64 (:attr:`state`); with float32 the observation is that state rounded
    to float32, and ``dtype=np.float64`` returns it exactly.

    | Num | Observation | Min            | Max           |
    |-----|-------------|----------------|---------------|
    | i   | state ``x_i`` | ``-state_bound`` (or ``-inf``) | ``state_bound`` (or ``inf``) |

    With ``state_bound=s`` the next state is **clipped** to ``[-s, s]^n`` (the dynamics are no
    longer linear there); without it the space is unbounded and a diverging state raises
    :class:`~frugalrl.errors.NonFiniteError` instead of returning inf or NaN.

    ## Rewards

    ``r(x, u) = -(x - x̄)ᵀ Q (x - x̄) - (u - ū)ᵀ R (u - ū)`` (A.10), computed on the state before
    the step, by :func:`~frugalrl.envs.lqg.lqg_reward`.

    ## Starting State

    Uniform in the box ``[init_low, init_high]`` (default ``[-1, 1]^n``), drawn from
    ``self.np_random``; or the state given as ``reset(options={"state": x0})``.

    ## Episode End

    The episode is never terminated (there is no absorbing state). It is truncated after
    ``max_episode_steps`` steps (50 by default) by Gymnasium's ``TimeLimit`` for the registered
    ids (``gymnasium.make(id, max_episode_steps=H)``), and after ``horizon`` steps by the env
    itself when it is built directly.

    ## Arguments

    - ``system``: an :class:`LQGSystem`; or, instead, the matrices ``A, B, Q, R`` (default 1 each,
      the scalar LQG), ``V`` (noise covariance, or a scalar variance ``V·I``; default 0) and
      ``goal`` (default the origin).
    - ``init_low``, ``init_high``: bounds of the initial-state box (scalars or ``(n,)``).
    - ``horizon``: steps after which the env truncates the episode itself (default 50); ``None``
      never truncates. The registered ids set ``None`` and leave the time limit to Gymnasium's
      ``max_episode_steps``: set their horizon with ``gymnasium.make(id, max_episode_steps=H)``
      (a ``horizon`` passed to ``gymnasium.make`` is an extra limit inside the env, and the
      episode ends at the shorter of the two).
    - ``dtype``: ``np.float32`` (default) or ``np.float64``, of the spaces and observations.
    - ``state_bound``, ``action_bound``: optional symmetric bounds, see above. The registered ids
      (``frugalrl/LQG-v0`` and the others) set both, so that ``check_env`` passes without
      warnings; pass ``None`` through ``gymnasium.make`` to remove them.
    - ``render_mode``: ``None`` or ``"ansi"`` (a one-line text description of the state).

    ```python
    >>> import gymnasium as gym
    >>> import frugalrl
    >>> env = gym.make("frugalrl/ScalarLQG-v0")
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, obs.dtype, env.spec.max_episode_steps
    ((1,), dtype('float32'), 50)
    >>> env.unwrapped.system.A
    array([[1.]])
    >>> gym.make("frugalrl/ScalarLQG-v0", dtype=np.float64).reset(seed=0)[0].dtype
    dtype('float64')

    ```

    ## Version History

    - v0: initial version (float32 spaces by default, time limit through ``max_episode_steps``).
    """

    # Gymnasium declares metadata as an instance attribute, so it cannot be a ClassVar here.
    metadata: dict[str, Any] = {"render_modes": ["ansi"], "render_fps": 1}  # noqa: RUF012

    def __init__(
        self,
        *,
        system: LQGSystem | None = None,
        A: Any = None,
        B: Any = None,
        Q: Any = None,
        R: Any = None,
        V: Any = None,
        goal: Any = None,
        init_low: Any = -1.0,
        init_high: Any = 1.0,
        horizon: int | None = DEFAULT_HORIZON,
        state_bound: float | None = None,
        action_bound: float | None = None,
        dtype: Any = np.float32,
        render_mode: str | None = None,
    ) -> None:
        matrices = {"A": A, "B": B, "Q": Q, "R": R, "V": V, "goal": goal}
        if system is None:
            A_ = 1.0 if A is None else A
            n = int(np.atleast_2d(as_float_array("A", A_, ndim=(0, 1, 2))).shape[0])
            system = LQGSystem(
                np.asarray(A_, dtype=np.float64),
                np.asarray(1.0 if B is None else B, dtype=np.float64),
                np.asarray(1.0 if Q is None else Q, dtype=np.float64),
                np.asarray(1.0 if R is None else R, dtype=np.float64),
                noise_covariance(0.0 if V is None else V, n),
                np.zeros(n) if goal is None else np.asarray(goal, dtype=np.float64),
            )
        elif not isinstance(system, LQGSystem):
            raise ConfigError(f"system must be an LQGSystem, got {type(system).__name__}")
        elif any(v is not None for v in matrices.values()):
            given = ", ".join(k for k, v in matrices.items() if v is not None)
            raise ConfigError(
                f"pass either system or the matrices, not both (got system and {given})"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ParameterError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        if horizon is not None and (
            isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1
        ):
            raise ParameterError(f"horizon must be an integer >= 1 or None, got {horizon!r}")
        space_dtype = _space_dtype(dtype)
        n, m = system.state_dim, system.action_dim
        low = _init_bound("init_low", init_low, n)
        high = _init_bound("init_high", init_high, n)
        if state_bound is not None:
            state_bound = check_positive("state_bound", state_bound)
            if np.any(low < -state_bound) or np.any(high > state_bound):
                raise ParameterError(
                    f"the initial-state box [{low.tolist()}, {high.tolist()}] must lie inside "
                    f"[-state_bound, state_bound] = ±{state_bound}; widen state_bound"
                )
        if action_bound is not None:
            action_bound = check_positive("action_bound", action_bound)

        self._sim = BatchedLQG(system, init_low=low, init_high=high, state_bound=state_bound)
        self.horizon = None if horizon is None else int(horizon)
        """Steps after which the env truncates the episode itself, or ``None`` (left to a
        ``TimeLimit``, as for the registered ids)."""
        self.dtype = space_dtype
        """dtype of the spaces and observations (float32 or float64)."""
        self.state_bound = state_bound
        """Symmetric bound of every state coordinate (clipped), or ``None``."""
        self.action_bound = action_bound
        """Symmetric bound of every action coordinate (clipped), or ``None``."""
        self.render_mode = render_mode
        s_lim = np.inf if state_bound is None else state_bound
        a_lim = np.inf if action_bound is None else action_bound
        self.observation_space = spaces.Box(-s_lim, s_lim, shape=(n,), dtype=space_dtype)
        self.action_space = spaces.Box(-a_lim, a_lim, shape=(m,), dtype=space_dtype)
        self._state: FloatArray | None = None
        self._last_action: FloatArray | None = None
        self._last_reward: float | None = None
        self._t = 0

    @property
    def system(self) -> LQGSystem:
        """The :class:`LQGSystem` simulated (dynamics, costs, noise and goal)."""
        return self._sim.system

    @property
    def simulator(self) -> BatchedLQG:
        """The vectorized twin of this environment (same system, initial box and state bound)."""
        return self._sim

    @property
    def state(self) -> FloatArray | None:
        """A copy of the current state, or ``None`` before the first :meth:`reset`."""
        return None if self._state is None else self._state.copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.floating[Any]], dict[str, Any]]:
        """Start an episode; ``options={"state": x0}`` sets the initial state instead of drawing
        it from the initial box."""
        super().reset(seed=seed)
        options = {} if options is None else dict(options)
        unknown = set(options) - {"state"}
        if unknown:
            raise ConfigError(f"unknown reset option(s) {sorted(unknown)}; the only one is 'state'")
        if "state" in options:
            x0 = as_float_array("state", options["state"], ndim=(0, 1)).reshape(-1)
            if x0.shape != (self.system.state_dim,):
                raise ShapeError(
                    f"the initial state must have shape ({self.system.state_dim},), got {x0.shape}"
                )
            if not np.all(np.isfinite(x0)) or (
                self.state_bound is not None and np.any(np.abs(x0) > self.state_bound)
            ):
                raise ParameterError(f"the initial state {x0.tolist()} is outside state_bound")
            x0 = x0.copy()
        else:
            x0 = self._sim.reset(1, self.np_random)[0]
        self._state = x0
        self._t = 0
        self._last_action = None
        self._last_reward = None
        return self._observation(x0), {}

    def _observation(self, x: FloatArray) -> NDArray[np.floating[Any]]:
        """A copy of the state ``x`` in the space dtype."""
        if self.dtype == np.float64:
            return x.copy()
        with np.errstate(over="ignore"):
            obs = x.astype(self.dtype)
        if not np.all(np.isfinite(obs)):
            raise NonFiniteError(
                f"the state diverged beyond the float32 range at step {self._t}; use a "
                "stabilizing policy, a finite state_bound or dtype=np.float64"
            )
        return obs

    def _applied_action(self, action: Any) -> FloatArray:
        m = self.system.action_dim
        u = as_float_array("action", action, ndim=(0, 1, 2))
        if u.size != m:
            raise ShapeError(f"the action must have {m} element(s), got shape {u.shape}")
        u = u.reshape(m)
        if self.action_bound is not None:
            u = np.clip(u, -self.action_bound, self.action_bound)
        return np.asarray(u, dtype=np.float64)

    def step(
        self, action: NDArray[np.floating[Any]]
    ) -> tuple[NDArray[np.floating[Any]], SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply ``action`` (clipped to the action bound if there is one) for one step."""
        if self._state is None:
            raise ParameterError("call reset() before step()")
        u = self._applied_action(action)
        # An unbounded unstable system may overflow; that is reported below, not as a warning.
        with np.errstate(over="ignore", invalid="ignore"):
            x_next, r = self._sim.step(self._state[None, :], u[None, :], self.np_random)
        if not (np.all(np.isfinite(x_next)) and np.all(np.isfinite(r))):
            raise NonFiniteError(
                f"the state diverged to inf/NaN at step {self._t + 1}; use a stabilizing policy, "
                "a shorter horizon or a finite state_bound"
            )
        self._state = x_next[0]
        self._t += 1
        self._last_action = u
        self._last_reward = float(r[0])
        truncated = self.horizon is not None and self._t >= self.horizon
        return self._observation(self._state), float(r[0]), False, truncated, {}

    def render(self) -> str | None:
        """With ``render_mode="ansi"``, a one-line description of the step; otherwise ``None``."""
        if self.render_mode != "ansi":
            return None
        line = f"t={self._t} x={_fmt(self._state)}"
        if self._last_action is not None:
            line += f" u={_fmt(self._last_action)} r={self._last_reward:.4f}"
        return line
