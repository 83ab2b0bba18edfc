"""A learned transition model as an environment (thesis §4.3.2.2; SPEC §6).

:class:`ModelEnv` (a ``gymnasium.Env``) and :class:`ModelVecEnv` (a stable-baselines3 ``VecEnv``
stepping many copies in one forward pass) replace the real target dynamics by a
:class:`~frugalrl.models.Predictor` working on normalized triplets, and keep everything else of
the target task, which §4.3.2.2 assumes known: reward, termination, initial-state distribution,
observation/action spaces, state bounds and the step limit. These pieces are a :class:`TaskSpec`
(:mod:`frugalrl.models.tasks`: Mountain Car, the target of §4.3.2, Pendulum, the LQG envs, your
own). The task is the one given, or the one the model records (``TargetModel.info["task"]``);
a model that records none and is given none is refused, never run as a default task.

One step, from the real (unnormalized) state ``s`` and action ``a``:

1. ``a_c = clip(a, action bounds)`` (the real env clips the force the same way);
2. ``s' = obs_normalizer.inverse_transform(model.predict(obs_normalizer.transform(s),
   act_normalizer.transform(a_c)))``;
3. ``s' ← task.clip_state(s')`` (Mountain Car: bounds, and zero velocity against the left wall);
4. ``terminated = task.terminated(s')``, ``reward = task.reward(s, a, s', terminated)`` — the
   reward sees the action as given, like the real env (−0.1 a² uses the unclipped action);
5. truncated once ``max_episode_steps`` steps have been taken (999, as ``MountainCarContinuous-v0``
   is registered);
6. with an :class:`UncertaintyGuard` (ensemble models only): ``reward −= penalty · u(s, a)`` and
   truncation where the ensemble disagreement ``u`` exceeds ``max_disagreement`` (MOPO-style
   protection against policies that exploit model errors).

A model bundle (:class:`~frugalrl.models.TargetModel`, :meth:`ModelEnv.load`) carries its
normalizer and predicts in the env's units, so it needs none here; a bare network trained on
normalized rows without its normalizers is refused.

Normalizers are any objects with ``transform`` / ``inverse_transform`` on arrays
(:class:`ArrayNormalizer`), e.g. the per-part normalizers of :mod:`frugalrl.data`; without one
the model is assumed to work in real units (:class:`IdentityNormalizer`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models.predictors import Predictor
from frugalrl.models.tasks import TaskSpec, mountain_car_task, task_for

__all__ = [
    "MODEL_ENV_ID",
    "ArrayNormalizer",
    "IdentityNormalizer",
    "ModelEnv",
    "ModelVecEnv",
    "TaskSpec",
    "UncertaintyGuard",
    "check_model_fits_task",
    "mountain_car_task",
    "recorded_task",
    "resolve_task",
]

BoolArray = NDArray[np.bool_]


@runtime_checkable
class ArrayNormalizer(Protocol):
    """Maps real-unit rows (n, d) to normalized rows and back."""

    def transform(self, x: FloatArray) -> FloatArray:
        """Real units → normalized."""
        ...

    def inverse_transform(self, x: FloatArray) -> FloatArray:
        """Normalized → real units."""
        ...


class IdentityNormalizer:
    """The normalizer that changes nothing (for models trained in real units)."""

    def transform(self, x: FloatArray) -> FloatArray:
        """Return ``x``."""
        return x

    def inverse_transform(self, x: FloatArray) -> FloatArray:
        """Return ``x``."""
        return x


@dataclass(frozen=True)
class UncertaintyGuard:
    """Protection against a policy exploiting model errors (MOPO, Yu et al. 2020, eq. 6):
    with an ensemble's disagreement ``u(s, a)`` (see
    :meth:`frugalrl.models.TargetModel.predict_with_disagreement`, normalized units), the
    reward becomes ``r − penalty · u`` and an episode is truncated as soon as ``u`` exceeds
    ``max_disagreement``."""

    penalty: float = 0.0
    """Weight λ of the disagreement subtracted from every reward (0: no penalty)."""
    max_disagreement: float | None = None
    """Truncate the episode (``truncated=True``, ``info["uncertain"]=True``) where ``u`` exceeds
    this (None: never)."""

    def __post_init__(self) -> None:
        p = self.penalty
        if isinstance(p, bool) or not isinstance(p, int | float) or not np.isfinite(p) or p < 0:
            raise ParameterError(f"penalty must be a finite number >= 0, got {p!r}")
        m = self.max_disagreement
        if m is not None and (
            isinstance(m, bool) or not isinstance(m, int | float) or not np.isfinite(m) or m <= 0
        ):
            raise ParameterError(f"max_disagreement must be a finite number > 0 or None, got {m!r}")

    @classmethod
    def calibrated(
        cls, model: Predictor, obs: Any, acts: Any, *, quantile: float, penalty: float = 0.0
    ) -> UncertaintyGuard:
        """A guard whose truncation threshold is the ``quantile`` of the model's own
        disagreement on the rows ``(obs, acts)`` (env units) — its training or validation data,
        never the test set: rollouts are cut where the ensemble disagrees more than it does on
        (almost all of) the data it was fitted to. ``quantile`` lies in (0, 1]."""
        q = quantile
        if isinstance(q, bool) or not isinstance(q, int | float) or not 0.0 < q <= 1.0:
            raise ParameterError(f"quantile must lie in (0, 1], got {q!r}")
        fn = getattr(model, "predict_with_disagreement", None)
        if not callable(fn):
            raise ParameterError(
                "calibrating a guard needs a model with predict_with_disagreement (a bundle from "
                "fit_predictor with ensemble_size >= 2)"
            )
        o = as_float_array("obs", obs, ndim=2)
        a = as_float_array("acts", acts)
        if o.shape[0] == 0:
            raise ParameterError("calibrating a guard needs at least one row")
        _, spread = fn(o, a)
        u = np.asarray(spread, dtype=np.float64)
        if u.size == 0 or not np.all(np.isfinite(u)):
            raise NonFiniteError("the model's disagreement on the calibration rows is not finite")
        threshold = float(np.quantile(u, q))
        if not threshold > 0.0:
            raise ParameterError(
                "the model's disagreement on the calibration rows is 0 (a single model, or "
                "identical members): a disagreement guard cannot be calibrated"
            )
        return cls(penalty=penalty, max_disagreement=threshold)


def _check_normalizers(
    model: Predictor, obs_normalizer: object | None, act_normalizer: object | None
) -> None:
    """A bundle carries its normalizer; a bare network trained on normalized rows needs one."""
    from frugalrl.models.networks import TransitionModel
    from frugalrl.models.target_models import EnsembleCore, ResidualCore, TargetModel

    given = obs_normalizer is not None or act_normalizer is not None
    if isinstance(model, TargetModel):
        if given:
            raise ParameterError(
                "this model is a bundle that carries its own normalizer and predicts in the "
                "env's units; pass no obs_normalizer/act_normalizer"
            )
        return
    if isinstance(model, TransitionModel | ResidualCore | EnsembleCore) and (
        obs_normalizer is None or act_normalizer is None
    ):
        raise ParameterError(
            f"a bare {type(model).__name__} works on normalized rows and was given no "
            "normalizer, so its dynamics would be wrong: use a bundle (ModelEnv.load(dir), or "
            "fit_predictor), pass obs_normalizer= and act_normalizer= (the ones it was trained "
            "with), or IdentityNormalizer() for both if it was trained in env units"
        )


def _check_dims(model: Any, task: TaskSpec) -> None:
    for attr, want in (("obs_dim", task.obs_dim), ("act_dim", task.act_dim)):
        have = getattr(model, attr, want)
        if isinstance(have, int) and have != want:
            raise ShapeError(
                f"the model has {attr}={have} but the task {task.name!r} has {attr}={want}; "
                "use a model trained for this task"
            )


def check_model_fits_task(
    model: Predictor,
    task: TaskSpec,
    obs_normalizer: ArrayNormalizer | None = None,
    act_normalizer: ArrayNormalizer | None = None,
) -> None:
    """Refuse a model whose ``obs_dim`` / ``act_dim`` (where it has them) or whose one-row
    prediction (on zeros, through the normalizers if given) does not fit ``task``.

    Raises:
        ShapeError: one line naming what differs.
    """
    _check_dims(model, task)
    o, a = np.zeros((1, task.obs_dim)), np.zeros((1, task.act_dim))
    if obs_normalizer is not None:
        o = obs_normalizer.transform(o)
    if act_normalizer is not None:
        a = act_normalizer.transform(a)
    probe = model.predict(o, a)
    if np.shape(probe) != (1, task.obs_dim):
        raise ShapeError(
            f"the model predicts next states of shape {np.shape(probe)[1:]} for the task's "
            f"{task.obs_dim}-dimensional states and {task.act_dim}-dimensional actions; "
            "use a model trained for this task"
        )


# ---- the shared batched step ------------------------------------------------------------------


class _ModelDynamics:
    """Batched step of a learned model inside a :class:`TaskSpec` (steps 1-4 of the module doc)."""

    def __init__(
        self,
        model: Predictor,
        task: TaskSpec,
        obs_normalizer: ArrayNormalizer | None,
        act_normalizer: ArrayNormalizer | None,
        guard: UncertaintyGuard | None = None,
    ) -> None:
        if guard is not None:
            if not isinstance(guard, UncertaintyGuard):
                raise ParameterError(f"guard must be an UncertaintyGuard, got {type(guard)}")
            if not callable(getattr(model, "predict_with_disagreement", None)):
                raise ParameterError(
                    "an UncertaintyGuard needs a model with predict_with_disagreement (a "
                    "bootstrap ensemble: fit_predictor(PredictorSpec(..., ensemble_size=5), ...))"
                )
        self.guard = guard
        if not isinstance(model, Predictor):
            raise ParameterError(f"model must have predict(obs, acts), got {type(model).__name__}")
        if not isinstance(task, TaskSpec):
            raise ParameterError(f"task must be a TaskSpec, got {type(task).__name__}")
        _check_dims(model, task)
        self.model = model
        self.task = task
        _check_normalizers(model, obs_normalizer, act_normalizer)
        self.obs_norm = obs_normalizer if obs_normalizer is not None else IdentityNormalizer()
        self.act_norm = act_normalizer if act_normalizer is not None else IdentityNormalizer()
        for name, norm in (("obs_normalizer", self.obs_norm), ("act_normalizer", self.act_norm)):
            if not isinstance(norm, ArrayNormalizer):
                raise ParameterError(
                    f"{name} needs transform and inverse_transform methods, got "
                    f"{type(norm).__name__}"
                )
        # The real env computes in float64 and returns float32; clip to the float32 bounds.
        self.obs_low = task.obs_low.astype(np.float32).astype(np.float64)
        self.obs_high = task.obs_high.astype(np.float32).astype(np.float64)
        check_model_fits_task(model, task, self.obs_norm, self.act_norm)

    def observation_space(self) -> spaces.Box:
        return spaces.Box(
            self.task.obs_low.astype(np.float32),
            self.task.obs_high.astype(np.float32),
            dtype=np.float32,
        )

    def action_space(self) -> spaces.Box:
        return spaces.Box(
            self.task.act_low.astype(np.float32),
            self.task.act_high.astype(np.float32),
            dtype=np.float32,
        )

    def initial(self, rng: np.random.Generator, n: int) -> FloatArray:
        s0 = np.asarray(self.task.initial_state(rng, n), dtype=np.float64)
        if s0.shape != (n, self.task.obs_dim):
            raise ShapeError(
                f"initial_state returned shape {s0.shape}, expected {(n, self.task.obs_dim)}"
            )
        return self.clip(s0)

    def clip(self, s: FloatArray) -> FloatArray:
        if self.task.clip_state is not None:
            s = np.asarray(self.task.clip_state(s), dtype=np.float64)
        return np.clip(s, self.obs_low, self.obs_high)

    def step(
        self, obs: FloatArray, acts: Any
    ) -> tuple[FloatArray, FloatArray, BoolArray, BoolArray]:
        """``(next states, rewards, terminated, uncertain)`` for a batch."""
        n, d_a = obs.shape[0], self.task.act_dim
        a = as_float_array("action", acts)
        if a.size != n * d_a:
            raise ShapeError(f"expected {n} action(s) of dimension {d_a}, got shape {a.shape}")
        a = a.reshape(n, d_a)
        a_clipped = np.clip(a, self.task.act_low, self.task.act_high)
        o_in, a_in = self.obs_norm.transform(obs), self.act_norm.transform(a_clipped)
        spread = np.zeros(n)
        if self.guard is not None:
            pred, spread = self.model.predict_with_disagreement(o_in, a_in)  # type: ignore[attr-defined]
            spread = np.asarray(spread, dtype=np.float64).reshape(n)
        else:
            pred = self.model.predict(o_in, a_in)
        nxt = np.asarray(self.obs_norm.inverse_transform(np.asarray(pred)), dtype=np.float64)
        if not np.all(np.isfinite(nxt)):
            raise NonFiniteError(
                "the transition model predicted NaN or infinite next states; retrain it or "
                "check the normalizers"
            )
        nxt = self.clip(nxt)
        terminated = np.asarray(self.task.terminated(nxt), dtype=np.bool_).reshape(n)
        reward = np.asarray(self.task.reward(obs, a, nxt, terminated), dtype=np.float64)
        reward = reward.reshape(n)
        uncertain = np.zeros(n, dtype=np.bool_)
        if self.guard is not None:
            reward = reward - self.guard.penalty * spread
            if self.guard.max_disagreement is not None:
                uncertain = spread > self.guard.max_disagreement
        return nxt, reward, terminated, uncertain


class ModelEnv(gym.Env[NDArray[Any], NDArray[Any]]):
    """A ``gymnasium.Env`` whose dynamics are a learned model (see the module docstring).

    ``model``: a :class:`~frugalrl.models.Predictor` on normalized rows (e.g. a
    :class:`~frugalrl.models.TransitionModel`); ``task``: reward, termination, start states and
    bounds (default: the task the model records, :func:`resolve_task`; a model that records none
    needs one); ``max_episode_steps`` overrides the task's.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - gymnasium's convention

    def __init__(
        self,
        model: Predictor,
        *,
        task: TaskSpec | None = None,
        obs_normalizer: ArrayNormalizer | None = None,
        act_normalizer: ArrayNormalizer | None = None,
        max_episode_steps: int | None = None,
        guard: UncertaintyGuard | None = None,
    ) -> None:
        task = resolve_task(model, task)
        if max_episode_steps is not None:
            task = task.with_steps(max_episode_steps)
        self._dyn = _ModelDynamics(model, task, obs_normalizer, act_normalizer, guard)
        self.task = task
        self.max_episode_steps = task.max_episode_steps
        self.observation_space = self._dyn.observation_space()
        self.action_space = self._dyn.action_space()
        self.render_mode = None
        self._state: FloatArray | None = None
        self._elapsed = 0

    @property
    def guard(self) -> UncertaintyGuard | None:
        """The uncertainty guard of this env (None: unguarded)."""
        return self._dyn.guard

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        *,
        task: TaskSpec | None = None,
        max_episode_steps: int | None = None,
        guard: UncertaintyGuard | None = None,
    ) -> ModelEnv:
        """The env of a saved model bundle (:func:`frugalrl.models.save_predictor`), with the
        bundle's own normalizer: correct dynamics in the env's units."""
        from frugalrl.models.target_models import load_predictor

        model = load_predictor(path)
        task = resolve_task(model, task, where=f"the model bundle {os.fspath(path)}")
        return cls(model, task=task, max_episode_steps=max_episode_steps, guard=guard)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Draw a start state from the task's initial-state distribution."""
        super().reset(seed=seed)
        self._state = self._dyn.initial(self.np_random, 1)
        self._elapsed = 0
        return self._state[0].astype(np.float32), {}

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """One model step: ``(obs, reward, terminated, truncated, info)``."""
        if self._state is None:
            raise ResetNeeded("call reset() before step()")
        nxt, reward, terminated, uncertain = self._dyn.step(self._state, action)
        self._elapsed += 1
        self._state = nxt.astype(np.float32).astype(np.float64)
        truncated = self._elapsed >= self.max_episode_steps or bool(uncertain[0])
        return (
            self._state[0].astype(np.float32),
            float(reward[0]),
            bool(terminated[0]),
            truncated,
            {"uncertain": True} if uncertain[0] else {},
        )


def recorded_task(model: Any) -> str | None:
    """The task name a model records (``TargetModel.info["task"]``, set when it was fitted or
    saved for a task), or None."""
    info = getattr(model, "info", None)
    name = info.get("task") if isinstance(info, Mapping) else None
    return name if isinstance(name, str) and name else None


def resolve_task(model: Any, task: TaskSpec | None, *, where: str = "the model") -> TaskSpec:
    """``task`` if given, else the built-in spec of the task ``model`` records.

    Raises:
        ParameterError: no task is given and the model records none, or one with no built-in
            spec (one line, never a silent default).
    """
    if task is not None:
        if not isinstance(task, TaskSpec):
            raise ParameterError(f"task must be a TaskSpec, got {type(task).__name__}")
        return task
    name = recorded_task(model)
    if name is None:
        raise ParameterError(
            f"{where} records no task: pass task=TaskSpec(...) (e.g. "
            "frugalrl.models.task_for('MountainCarContinuous-v0'))"
        )
    try:
        return task_for(name)
    except ParameterError:
        raise ParameterError(
            f"{where} records the task {name!r}, which has no built-in spec: pass "
            "task=TaskSpec(...) or frugalrl.models.register_task it"
        ) from None


class ModelVecEnv(VecEnv):
    """``num_envs`` copies of :class:`ModelEnv` stepped in one batched model call, as a
    stable-baselines3 ``VecEnv`` (SB3 algorithms take it unchanged).

    Finished environments are reset automatically, SB3-style: their last observation is in
    ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` tells a time
    limit from a terminal state. All copies share one random generator, seeded by ``seed`` or by
    :meth:`seed` (SB3 gives env ``i`` the seed ``seed + i``; here the list seeds the shared
    generator) at the next :meth:`reset`.
    """

    def __init__(
        self,
        model: Predictor,
        num_envs: int | None = None,
        *,
        n_envs: int | None = None,
        task: TaskSpec | None = None,
        obs_normalizer: ArrayNormalizer | None = None,
        act_normalizer: ArrayNormalizer | None = None,
        max_episode_steps: int | None = None,
        seed: int | None = None,
        guard: UncertaintyGuard | None = None,
    ) -> None:
        num_envs = _env_count(num_envs, n_envs)
        task = resolve_task(model, task)
        if max_episode_steps is not None:
            task = task.with_steps(max_episode_steps)
        self._dyn = _ModelDynamics(model, task, obs_normalizer, act_normalizer, guard)
        self.task = task
        self.max_episode_steps = task.max_episode_steps
        self.render_mode = None
        super().__init__(num_envs, self._dyn.observation_space(), self._dyn.action_space())
        self._rng = np.random.default_rng(seed)
        self._state = self._dyn.initial(self._rng, num_envs)
        self._elapsed = np.zeros(num_envs, dtype=np.int64)
        self._actions: NDArray[Any] | None = None

    def reset(self) -> NDArray[np.float32]:
        """Reset every copy; returns (num_envs, d_s) observations."""
        if any(s is not None for s in self._seeds):
            self._rng = np.random.default_rng([0 if s is None else int(s) for s in self._seeds])
        self._reset_seeds()
        self._reset_options()
        self._state = self._dyn.initial(self._rng, self.num_envs)
        self._elapsed[:] = 0
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._state.astype(np.float32)

    def step_async(self, actions: NDArray[Any]) -> None:
        """Store the (num_envs, d_a) actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step all copies at once; returns ``(obs, rewards, dones, infos)``."""
        if self._actions is None:
            raise ParameterError("step_wait() called without step_async(actions)")
        nxt, reward, terminated, uncertain = self._dyn.step(self._state, self._actions)
        self._actions = None
        self._elapsed += 1
        truncated = (self._elapsed >= self.max_episode_steps) | uncertain
        dones = terminated | truncated
        nxt = nxt.astype(np.float32).astype(np.float64)
        obs = nxt.astype(np.float32)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        done_idx = np.flatnonzero(dones)
        if done_idx.size:
            for i in done_idx:
                infos[i]["terminal_observation"] = obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                if uncertain[i]:
                    infos[i]["uncertain"] = True
            fresh = self._dyn.initial(self._rng, done_idx.size)
            nxt[done_idx] = fresh
            obs[done_idx] = fresh.astype(np.float32)
            self._elapsed[done_idx] = 0
        self._state = nxt
        return obs, reward.astype(np.float32), dones, infos

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        n_envs: int = 1,
        *,
        task: TaskSpec | None = None,
        max_episode_steps: int | None = None,
        seed: int | None = None,
        guard: UncertaintyGuard | None = None,
    ) -> ModelVecEnv:
        """``n_envs`` copies of the env of a saved model bundle (its own normalizer)."""
        from frugalrl.models.target_models import load_predictor

        model = load_predictor(path)
        return cls(
            model,
            n_envs=n_envs,
            task=resolve_task(model, task, where=f"the model bundle {os.fspath(path)}"),
            max_episode_steps=max_episode_steps,
            seed=seed,
            guard=guard,
        )

    def close(self) -> None:
        """Nothing to release."""

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute of this (shared) environment, once per index."""
        value = getattr(self, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the attribute on the shared environment (all copies)."""
        setattr(self, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of the shared environment once per index."""
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(
        self,
        wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]],
        indices: VecEnvIndices = None,
    ) -> list[bool]:
        """Model envs are never gymnasium-wrapped."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[NDArray[Any] | None]:
        """No rendering."""
        return [None for _ in range(self.num_envs)]


def _env_count(num_envs: int | None, n_envs: int | None) -> int:
    """``num_envs`` (gymnasium/VecEnv) or ``n_envs`` (SB3's ``make_vec_env``); default 1."""
    if num_envs is not None and n_envs is not None and num_envs != n_envs:
        raise ParameterError(f"num_envs={num_envs!r} and n_envs={n_envs!r} differ; give one")
    n = num_envs if num_envs is not None else (n_envs if n_envs is not None else 1)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ParameterError(f"num_envs (n_envs) must be a positive integer, got {n!r}")
    return n


MODEL_ENV_ID = "frugalrl/ModelEnv-v0"
"""Gymnasium id of :class:`ModelEnv`: ``gymnasium.make(MODEL_ENV_ID, model=..., ...)``."""

if MODEL_ENV_ID not in gym.registry:
    gym.register(id=MODEL_ENV_ID, entry_point="frugalrl.models.model_env:ModelEnv")
