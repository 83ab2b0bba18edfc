"""Tasks: the known reward, termination, start states and bounds of a system (SPEC §6).

A learned model replaces only the dynamics; everything else of the task is known (thesis
§4.3.2.2) and is a :class:`TaskSpec` of small batched callables. :class:`~frugalrl.models.ModelEnv`
steps a model inside one, and the planners of :mod:`frugalrl.control` optimize its reward.

Built-in specs, by Gymnasium id (:func:`task_for`):

- ``MountainCarContinuous-v0``: :func:`mountain_car_task` (thesis Appendix A.2, eqs. A.12-A.17);
- ``Pendulum-v1``: :func:`pendulum_task` (gymnasium ``pendulum.py``);
- ``InvertedPendulum-v5``: :func:`inverted_pendulum_task` (MuJoCo; reward 1 per balanced step);
- frugalrl's LQG ids (``frugalrl/ScalarLQG-v0``, ``frugalrl/PitchControl-v0``, …) and any
  :class:`~frugalrl.envs.LQGEnv`: :func:`lqg_task` of the env's system (App. A.1).

**Shaping is a named option, off unless chosen.** ``shaping="none"`` plans with the task's own
reward. A shaping adds a *terminal value* ``V(s_H)`` to a planned trajectory's return (never to
the rewards a :class:`~frugalrl.models.ModelEnv` hands a learner); it is recorded in
:attr:`TaskSpec.shaping` and in :attr:`TaskSpec.objective`, which every control result reports.
Mountain Car offers ``"height"`` (``V(s) = 10·sin(3x)``, the car's height on the hill, A.12) and
``"energy"`` (its mechanical energy in the same units), so that a horizon shorter than the
swing-up sees progress; :func:`mountain_car_task` defines both.

Your own task: build a :class:`TaskSpec` directly (bounds, ``initial_state(rng, n)``,
``reward(s, a, s', terminated)``, ``terminated(s')``, optionally ``clip_state`` and
``terminal_value``), or :func:`register_task` a factory under the env id so that
:func:`task_for` (and ``frugalrl control --env ID``) find it.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import FrugalError, ParameterError, ShapeError

__all__ = [
    "SHAPINGS",
    "TaskSpec",
    "inverted_pendulum_task",
    "known_tasks",
    "lqg_task",
    "mountain_car_task",
    "pendulum_task",
    "register_task",
    "task_for",
]

BoolArray = NDArray[np.bool_]
InitialStateFn = Callable[[np.random.Generator, int], FloatArray]
RewardFn = Callable[[FloatArray, FloatArray, FloatArray, BoolArray], FloatArray]
TerminationFn = Callable[[FloatArray], BoolArray]
ClipStateFn = Callable[[FloatArray], FloatArray]
ValueFn = Callable[[FloatArray], FloatArray]


@dataclass(frozen=True, eq=False)
class TaskSpec:
    """The known parts of a task. Every callable works on batches of rows."""

    obs_low: FloatArray
    """(d_s,) lower state bounds (also the observation space's; ``-inf``: unbounded)."""
    obs_high: FloatArray
    """(d_s,) upper state bounds."""
    act_low: FloatArray
    """(d_a,) lower action bounds (also the action space's)."""
    act_high: FloatArray
    """(d_a,) upper action bounds."""
    initial_state: InitialStateFn
    """``(rng, n) -> (n, d_s)`` draws of the initial-state distribution."""
    reward: RewardFn
    """``(s, a, s', terminated) -> (n,)`` rewards; ``a`` as given by the agent (unclipped)."""
    terminated: TerminationFn
    """``s' -> (n,)`` bool, True where the episode ends in a terminal state."""
    clip_state: ClipStateFn | None = None
    """``s' -> s'`` projection onto valid states; None clips to ``[obs_low, obs_high]``."""
    max_episode_steps: int = 999
    """Steps after which an episode is truncated."""
    name: str = "custom"
    """The task's name (the Gymnasium id of a built-in spec); recorded in model bundles."""
    terminal_value: ValueFn | None = None
    """``s -> (n,)`` value added to a planned trajectory's return at its last state (shaping);
    None: plan with the reward alone."""
    shaping: str = "none"
    """Name of the shaping in :attr:`terminal_value` (``"none"`` without one)."""
    terminates: bool = True
    """Whether the task has terminal states (a goal): then an episode that ends in one is a
    success. False for tasks judged by return alone (Pendulum, LQG)."""

    def __post_init__(self) -> None:
        for name in ("obs_low", "obs_high", "act_low", "act_high"):
            arr = as_float_array(name, getattr(self, name), ndim=(0, 1), finite=False)
            arr = arr.reshape(-1).copy()
            if np.isnan(arr).any():
                raise ParameterError(f"{name} holds NaN; bounds are numbers or ±inf")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.obs_low.shape != self.obs_high.shape or np.any(self.obs_low > self.obs_high):
            raise ShapeError("obs_low and obs_high must have equal shapes with low <= high")
        if self.act_low.shape != self.act_high.shape or np.any(self.act_low > self.act_high):
            raise ShapeError("act_low and act_high must have equal shapes with low <= high")
        for name in ("initial_state", "reward", "terminated"):
            if not callable(getattr(self, name)):
                raise ParameterError(f"{name} must be callable")
        for name in ("clip_state", "terminal_value"):
            if getattr(self, name) is not None and not callable(getattr(self, name)):
                raise ParameterError(f"{name} must be callable or None")
        steps = self.max_episode_steps
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ParameterError(f"max_episode_steps must be a positive integer, got {steps!r}")
        if not isinstance(self.terminates, bool):
            raise ParameterError(f"terminates must be True or False, got {self.terminates!r}")
        for name in ("name", "shaping"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise ParameterError(f"{name} must be a non-empty string")
        if (self.terminal_value is None) != (self.shaping == "none"):
            raise ParameterError(
                "shaping names the terminal value: give both (shaping='height', "
                "terminal_value=...) or neither"
            )

    @property
    def obs_dim(self) -> int:
        """State dimension."""
        return int(self.obs_low.size)

    @property
    def act_dim(self) -> int:
        """Action dimension."""
        return int(self.act_low.size)

    @property
    def objective(self) -> str:
        """What a planner on this task optimizes, e.g. ``"MountainCarContinuous-v0 reward"`` or
        ``"MountainCarContinuous-v0 reward + terminal height"``."""
        extra = "" if self.shaping == "none" else f" + terminal {self.shaping}"
        return f"{self.name} reward{extra}"

    def with_steps(self, steps: int) -> TaskSpec:
        """The same task truncated after ``steps`` steps."""
        return dataclasses.replace(self, max_episode_steps=steps)


# ---- continuous Mountain Car (gymnasium continuous_mountain_car.py; thesis A.12-A.17) ---------

MOUNTAIN_CAR_ID = "MountainCarContinuous-v0"
PENDULUM_ID = "Pendulum-v1"
_MC_MIN_POSITION, _MC_MAX_POSITION, _MC_MAX_SPEED = -1.2, 0.6, 0.07
_MC_SHAPINGS = ("none", "height", "energy")


def _f32(x: float) -> float:
    return float(np.float32(x))  # the real env's bounds are float32


def _mc_initial_state(rng: np.random.Generator, n: int, *, low: float, high: float) -> FloatArray:
    out = np.zeros((n, 2))
    out[:, 0] = rng.uniform(low=low, high=high, size=n)
    return out


_MC_LOW = np.array([_f32(_MC_MIN_POSITION), _f32(-_MC_MAX_SPEED)])
_MC_HIGH = np.array([_f32(_MC_MAX_POSITION), _f32(_MC_MAX_SPEED)])


def _mc_clip_state(next_obs: FloatArray) -> FloatArray:
    out: FloatArray = np.minimum(np.maximum(next_obs, _MC_LOW), _MC_HIGH)  # both bounds
    wall = (out[:, 0] <= _MC_LOW[0]) & (out[:, 1] < 0)
    if wall.any():
        out[wall, 1] = 0.0  # the real env stops the car against the left wall
    return out


def _mc_terminated(
    next_obs: FloatArray, *, goal_position: float, goal_velocity: float
) -> BoolArray:
    return np.asarray((next_obs[:, 0] >= goal_position) & (next_obs[:, 1] >= goal_velocity))


def _mc_reward(
    obs: FloatArray, acts: FloatArray, next_obs: FloatArray, terminated: BoolArray
) -> FloatArray:
    # (A.16): +100 on reaching the goal, −0.1 a² every step.
    return np.asarray(100.0 * terminated - 0.1 * acts[:, 0] ** 2, dtype=np.float64)


def _mc_height(states: FloatArray, *, weight: float) -> FloatArray:
    return np.asarray(weight * np.sin(3.0 * states[:, 0]), dtype=np.float64)


def _mc_energy(states: FloatArray, *, weight: float) -> FloatArray:
    # The car's mechanical energy per unit mass: the force −0.0025 cos(3x) (A.13) has the
    # potential (0.0025/3) sin(3x); scaled so that the potential part is weight·sin(3x).
    x, v = states[:, 0], states[:, 1]
    return np.asarray(weight * (np.sin(3.0 * x) + 0.5 * v**2 * 3.0 / 0.0025), dtype=np.float64)


def mountain_car_task(
    *,
    goal_position: float = 0.45,
    goal_velocity: float = 0.0,
    initial_low: float = -0.6,
    initial_high: float = -0.4,
    max_episode_steps: int = 999,
    shaping: str = "none",
    height_weight: float = 10.0,
) -> TaskSpec:
    """Continuous Mountain Car as in gymnasium's ``MountainCarContinuous-v0``.

    States ``(x, v) ∈ [−1.2, 0.6] × [−0.07, 0.07]`` (A.14), action ``a ∈ [−1, 1]`` (A.15); start at
    ``x ~ U[−0.6, −0.4]``, ``v = 0``; terminated when ``x ≥ 0.45`` and ``v ≥ goal_velocity``
    (A.17; the printed "≠" is a typo for reaching the goal); reward ``100·1[terminated] − 0.1 a²``
    (A.16); velocity and position clipped to their bounds, velocity zeroed against the left wall.

    Planning shapings (terminal values, see the module docstring): ``"none"`` (default) plans
    with the reward alone; ``"height"`` adds ``w·sin(3x)``, the car's height on the hill;
    ``"energy"`` adds ``w·(sin(3x) + 600 v²)``, its mechanical energy (potential of the force
    ``−0.0025 cos(3x)`` of A.13 plus kinetic energy, in the same units), which rewards pumping
    even where more height is not reachable within the horizon. ``w`` is ``height_weight``.
    """
    if shaping not in _MC_SHAPINGS:
        raise ParameterError(
            f"Mountain Car's shaping is one of {list(_MC_SHAPINGS)}, got {shaping!r}"
        )
    terminal = {"none": None, "height": _mc_height, "energy": _mc_energy}[shaping]
    return TaskSpec(
        obs_low=np.array([_MC_MIN_POSITION, -_MC_MAX_SPEED], dtype=np.float32),
        obs_high=np.array([_MC_MAX_POSITION, _MC_MAX_SPEED], dtype=np.float32),
        act_low=np.array([-1.0]),
        act_high=np.array([1.0]),
        initial_state=functools.partial(_mc_initial_state, low=initial_low, high=initial_high),
        reward=_mc_reward,
        terminated=functools.partial(
            _mc_terminated, goal_position=goal_position, goal_velocity=goal_velocity
        ),
        clip_state=_mc_clip_state,
        max_episode_steps=max_episode_steps,
        name=MOUNTAIN_CAR_ID,
        terminal_value=None
        if terminal is None
        else functools.partial(terminal, weight=height_weight),
        shaping={
            "none": "none",
            "height": f"height ({height_weight:g}·sin 3x)",
            "energy": f"energy ({height_weight:g}·(sin 3x + 600 v²))",
        }[shaping],
    )


def _never(next_obs: FloatArray) -> BoolArray:
    # a task without terminal states (Pendulum, LQG)
    return np.zeros(next_obs.shape[0], dtype=np.bool_)


# ---- Pendulum-v1 (gymnasium pendulum.py) -------------------------------------------------------

_PEND_MAX_SPEED, _PEND_MAX_TORQUE = 8.0, 2.0


def _pend_initial_state(rng: np.random.Generator, n: int) -> FloatArray:
    th = rng.uniform(-np.pi, np.pi, size=n)
    thdot = rng.uniform(-1.0, 1.0, size=n)
    return np.stack([np.cos(th), np.sin(th), thdot], axis=1)


def _pend_clip_state(next_obs: FloatArray) -> FloatArray:
    out = np.array(next_obs, dtype=np.float64, copy=True)
    norm = np.hypot(out[:, 0], out[:, 1])
    norm = np.where(norm > 1e-12, norm, 1.0)
    out[:, 0] /= norm  # a model's (cos θ, sin θ) back onto the unit circle
    out[:, 1] /= norm
    out[:, 2] = np.clip(out[:, 2], -_PEND_MAX_SPEED, _PEND_MAX_SPEED)
    return out


def _pend_reward(
    obs: FloatArray, acts: FloatArray, next_obs: FloatArray, terminated: BoolArray
) -> FloatArray:
    # −(θ² + 0.1 θ̇² + 0.001 u²) on the state before the step and the clipped torque.
    th = np.arctan2(obs[:, 1], obs[:, 0])
    u = np.clip(acts[:, 0], -_PEND_MAX_TORQUE, _PEND_MAX_TORQUE)
    return np.asarray(-(th**2 + 0.1 * obs[:, 2] ** 2 + 0.001 * u**2), dtype=np.float64)


def pendulum_task(*, max_episode_steps: int = 200) -> TaskSpec:
    """Gymnasium's ``Pendulum-v1``: observation ``(cos θ, sin θ, θ̇)``, ``θ̇ ∈ [−8, 8]``, torque in
    ``[−2, 2]``; start ``θ ~ U[−π, π]``, ``θ̇ ~ U[−1, 1]``; reward ``−(θ² + 0.1 θ̇² + 0.001 u²)``
    with ``θ`` normalized to ``[−π, π)``; never terminated, truncated after 200 steps. A model's
    ``(cos θ, sin θ)`` are projected back onto the unit circle."""
    return TaskSpec(
        obs_low=np.array([-1.0, -1.0, -_PEND_MAX_SPEED], dtype=np.float32),
        obs_high=np.array([1.0, 1.0, _PEND_MAX_SPEED], dtype=np.float32),
        act_low=np.array([-_PEND_MAX_TORQUE]),
        act_high=np.array([_PEND_MAX_TORQUE]),
        initial_state=_pend_initial_state,
        reward=_pend_reward,
        terminated=_never,
        clip_state=_pend_clip_state,
        max_episode_steps=max_episode_steps,
        name=PENDULUM_ID,
        terminates=False,
    )


# ---- InvertedPendulum-v5 (gymnasium mujoco/inverted_pendulum_v5.py) ---------------------------

INVERTED_PENDULUM_ID = "InvertedPendulum-v5"
_IP_MAX_FORCE, _IP_MAX_ANGLE, _IP_RESET_NOISE = 3.0, 0.2, 0.01


def _ip_initial_state(rng: np.random.Generator, n: int) -> FloatArray:
    # qpos = qvel = 0 (the model's init) plus U(−0.01, 0.01) noise on each entry
    return np.asarray(rng.uniform(-_IP_RESET_NOISE, _IP_RESET_NOISE, size=(n, 4)))


def _ip_terminated(next_obs: FloatArray) -> BoolArray:
    finite = np.isfinite(next_obs).all(axis=1)
    return np.asarray(~finite | (np.abs(next_obs[:, 1]) > _IP_MAX_ANGLE), dtype=np.bool_)


def _ip_reward(
    obs: FloatArray, acts: FloatArray, next_obs: FloatArray, terminated: BoolArray
) -> FloatArray:
    # v5: reward = int(not terminated), one per step the pole stays within 0.2 rad
    return np.asarray(~np.asarray(terminated, dtype=np.bool_), dtype=np.float64)


def inverted_pendulum_task(*, max_episode_steps: int = 1000) -> TaskSpec:
    """Gymnasium's ``InvertedPendulum-v5`` (MuJoCo): observation ``(x, θ, ẋ, θ̇)`` (unbounded),
    force in ``[−3, 3]``; start at rest upright plus ``U(−0.01, 0.01)`` on each entry; reward 1
    per step while ``|θ| ≤ 0.2`` (v5: ``int(not terminated)``), terminated when ``|θ| > 0.2`` or
    the state is not finite, truncated after 1000 steps. Termination is a failure here, so
    ``terminates`` is False: the task is judged by return (steps balanced)."""
    inf = np.full(4, np.inf)
    return TaskSpec(
        obs_low=-inf,
        obs_high=inf,
        act_low=np.array([-_IP_MAX_FORCE]),
        act_high=np.array([_IP_MAX_FORCE]),
        initial_state=_ip_initial_state,
        reward=_ip_reward,
        terminated=_ip_terminated,
        max_episode_steps=max_episode_steps,
        name=INVERTED_PENDULUM_ID,
        terminates=False,
    )


# ---- LQG (App. A.1) ----------------------------------------------------------------------------


def _lqg_initial_state(
    rng: np.random.Generator, n: int, *, low: FloatArray, high: FloatArray
) -> FloatArray:
    return np.asarray(rng.uniform(low, high, size=(n, low.size)), dtype=np.float64)


def _lqg_reward(
    obs: FloatArray,
    acts: FloatArray,
    next_obs: FloatArray,
    terminated: BoolArray,
    *,
    reward_fn: Callable[[Any, FloatArray, FloatArray], FloatArray],
    system: Any,
    bound: float,
) -> FloatArray:
    return reward_fn(system, obs, np.clip(acts, -bound, bound))  # charged on the applied action


def lqg_task(
    system: Any,
    *,
    action_bound: float | None = None,
    state_bound: float | None = None,
    init_low: Any = -1.0,
    init_high: Any = 1.0,
    max_episode_steps: int = 50,
    name: str = "frugalrl/LQG-v0",
) -> TaskSpec:
    """The task of an :class:`~frugalrl.envs.LQGSystem` as :class:`~frugalrl.envs.LQGEnv` poses
    it: reward ``−(x−x̄)ᵀQ(x−x̄) − (u−ū)ᵀR(u−ū)`` (A.10) on the applied (clipped) action, start
    uniform on ``[init_low, init_high]``, never terminated, states clipped to ``±state_bound``."""
    from frugalrl.envs.lqg import LQGSystem, lqg_reward

    if not isinstance(system, LQGSystem):
        raise ParameterError(f"system must be an LQGSystem, got {type(system).__name__}")
    n, m = system.state_dim, system.action_dim
    s_lim = np.inf if state_bound is None else float(state_bound)
    a_lim = np.inf if action_bound is None else float(action_bound)
    low = np.broadcast_to(np.asarray(init_low, dtype=np.float64).reshape(-1), (n,)).copy()
    high = np.broadcast_to(np.asarray(init_high, dtype=np.float64).reshape(-1), (n,)).copy()
    return TaskSpec(
        obs_low=np.full(n, -s_lim),
        obs_high=np.full(n, s_lim),
        act_low=np.full(m, -a_lim),
        act_high=np.full(m, a_lim),
        initial_state=functools.partial(_lqg_initial_state, low=low, high=high),
        reward=functools.partial(_lqg_reward, reward_fn=lqg_reward, system=system, bound=a_lim),
        terminated=_never,
        max_episode_steps=max_episode_steps,
        name=name,
        terminates=False,
    )


def _lqg_task_of_env(env: Any, name: str) -> TaskSpec:
    base = env.unwrapped
    steps = getattr(getattr(env, "spec", None), "max_episode_steps", None) or base.horizon or 50
    return lqg_task(
        base.system,
        action_bound=base.action_bound,
        state_bound=base.state_bound,
        init_low=base.simulator.init_low,
        init_high=base.simulator.init_high,
        max_episode_steps=int(steps),
        name=name,
    )


# ---- the registry -------------------------------------------------------------------------------

TaskFactory = Callable[..., TaskSpec]

SHAPINGS: dict[str, tuple[str, ...]] = {
    MOUNTAIN_CAR_ID: _MC_SHAPINGS,
    PENDULUM_ID: ("none",),
    INVERTED_PENDULUM_ID: ("none",),
}
"""The shaping names each built-in task offers (``"none"`` everywhere)."""

_FACTORIES: dict[str, TaskFactory] = {
    MOUNTAIN_CAR_ID: mountain_car_task,
    PENDULUM_ID: pendulum_task,
    INVERTED_PENDULUM_ID: inverted_pendulum_task,
}
_LQG_PREFIX = "frugalrl/"


def register_task(
    env_id: str, factory: TaskFactory, *, shapings: tuple[str, ...] = ("none",)
) -> None:
    """Make :func:`task_for` return ``factory(shaping=...)`` for ``env_id`` (a factory that
    offers only ``"none"`` may take no arguments)."""
    if not isinstance(env_id, str) or not env_id:
        raise ParameterError("env_id must be a non-empty string")
    if not callable(factory):
        raise ParameterError("factory must be callable")
    _FACTORIES[env_id] = factory
    SHAPINGS[env_id] = tuple(shapings)


def known_tasks() -> list[str]:
    """The env ids :func:`task_for` knows (the LQG ids and registered ones included)."""
    from frugalrl._registration import ENV_DESCRIPTIONS

    return sorted({*_FACTORIES, *ENV_DESCRIPTIONS})


def task_for(env: Any, *, shaping: str = "none") -> TaskSpec:
    """The :class:`TaskSpec` of a Gymnasium env id or env (see the module docstring).

    Raises:
        ParameterError: no spec is known for the env, or it has no shaping of that name.
    """
    if isinstance(env, str):
        env_id = env
        instance = None
    else:
        spec = getattr(env, "spec", None)
        env_id = getattr(spec, "id", None) or type(getattr(env, "unwrapped", env)).__name__
        instance = env
    if env_id in _FACTORIES:
        allowed = SHAPINGS.get(env_id, ("none",))
        if shaping not in allowed:
            raise ParameterError(f"{env_id} offers the shaping(s) {list(allowed)}, not {shaping!r}")
        factory = _FACTORIES[env_id]
        return factory(shaping=shaping) if len(allowed) > 1 else factory()
    from frugalrl.envs.lqg_env import LQGEnv

    if instance is None and env_id.startswith(_LQG_PREFIX):
        from frugalrl.envs.ids import make_env

        try:
            instance = make_env(env_id)
        except FrugalError:  # an unknown id is reported below
            instance = None
    if instance is not None and isinstance(getattr(instance, "unwrapped", None), LQGEnv):
        if shaping != "none":
            raise ParameterError(f"{env_id} offers only the shaping 'none', not {shaping!r}")
        return _lqg_task_of_env(instance, env_id)
    raise ParameterError(
        f"no task is known for {env_id!r} (known: {', '.join(known_tasks())}); pass a "
        "TaskSpec (task=...) or frugalrl.models.register_task one"
    )
