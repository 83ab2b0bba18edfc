"""Sampling-based model-predictive control on learned models (SPEC §6; issue 16).

At every real step the planner searches action sequences ``a_{0:H}`` that maximize the planned
return under the model and applies the first action (receding horizon):

    R(a_{0:H}) = Σ_{t<H} γ^t r(s_t, a_t, s_{t+1}) · alive_t  +  γ^H V(s_H) · alive_H
                 − β Σ_{t<H} u(s_t, a_t),
    s_{t+1} = clip_state(f(s_t, clip(a_t))),

with the task's reward ``r`` and termination (a terminated rollout earns nothing more:
``alive``), the task's terminal value ``V`` only if a shaping was chosen
(:mod:`frugalrl.models.tasks`), and, with an ensemble, PETS' trajectory sampling (each candidate
through one member for the whole horizon, Chua et al. 2018) and the disagreement penalty ``β u``.

- :func:`planned_returns`: R for a batch of N sequences — the whole cost of planning: one model
  call on N rows per horizon step.
- :func:`cem_refit` / :func:`mppi_refit`: the two updates of the sampling distribution.
- :class:`MPCPolicy`: the controller, warm-started by shifting the previous plan; it has
  stable-baselines3's ``predict(obs, state, episode_start, deterministic)``, so SB3's
  ``evaluate_policy`` and :func:`frugalrl.control.run_episodes` run it unchanged.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from frugalrl._validation import FloatArray
from frugalrl.control.config import PlannerConfig
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models.model_env import check_model_fits_task, resolve_task
from frugalrl.models.predictors import Predictor
from frugalrl.models.tasks import TaskSpec

__all__ = ["MPCPolicy", "ModelRollout", "cem_refit", "mppi_refit", "planned_returns"]


def _clip_to(x: FloatArray, low: FloatArray, high: FloatArray) -> FloatArray:
    return np.clip(x, low, high)


MemberFn = Callable[[FloatArray, FloatArray], FloatArray]
"""``(s, a) -> (K, N, d_s)``: every member's next states for N rows (env units)."""
OneFn = Callable[[FloatArray, FloatArray], FloatArray]
"""``(s, a) -> (n, d_s)``: one member's next states (env units)."""


def _affine_of(normalizer: Any, dim: int) -> tuple[FloatArray, FloatArray]:
    """``(m, s)`` with ``normalizer.transform(x) == (x − m) / s`` (z-score and min-max are both
    affine per column), read off the normalizer at 0 and 1."""
    f0 = np.asarray(normalizer.transform(np.zeros((1, dim))), dtype=np.float64)[0]
    f1 = np.asarray(normalizer.transform(np.ones((1, dim))), dtype=np.float64)[0]
    scale = 1.0 / (f1 - f0)
    return -f0 * scale, scale


Float32 = NDArray[np.float32]
_Layer = tuple[Float32, Float32, Callable[[Float32], Float32] | None]

_NUMPY_ACTIVATIONS: dict[str, Callable[[Float32], Float32]] = {
    "ReLU": lambda x: np.maximum(x, 0.0),
    "Tanh": np.tanh,
}


def _numpy_layers(seq: Any) -> list[_Layer] | None:
    import torch

    layers: list[_Layer] = []
    for module in seq:
        if isinstance(module, torch.nn.Linear):
            w = np.ascontiguousarray(module.weight.detach().cpu().numpy().astype(np.float32).T)
            b = module.bias.detach().cpu().numpy().astype(np.float32)
            layers.append((w, b, None))
        elif type(module).__name__ in _NUMPY_ACTIVATIONS and layers:
            w, b, _ = layers[-1]
            layers[-1] = (w, b, _NUMPY_ACTIVATIONS[type(module).__name__])
        else:
            return None
    return layers


def _run_layers(layers: list[_Layer], x: Float32) -> Float32:
    for w, b, act in layers:
        x = x @ w + b
        if act is not None:
            x = act(x)
    return x


def _numpy_net(core: Any) -> Callable[[FloatArray, FloatArray], FloatArray] | None:
    """A small transition network evaluated in numpy (the planner's hot path: one call per
    horizon step on a few hundred rows, where torch's per-call overhead dominates); None for
    activations other than ReLU/tanh. The layers run in float32, the precision the network was
    trained and is saved in (agreeing with its torch forward pass to float32 rounding, ≈ 1e-7
    relative; 1.5–2.3× faster than float64 in ``docs/control.md``'s paired runs), and the delta
    is added to the float64 state."""
    b_s, b_a = (_numpy_layers(b) for b in core.net.branches)
    trunk = _numpy_layers(core.net.trunk)
    if trunk is None or b_s is None or b_a is None:
        return None
    delta = core.predict_delta

    def net(o: FloatArray, a: FloatArray) -> FloatArray:
        o32, a32 = o.astype(np.float32), a.astype(np.float32)
        hidden = np.concatenate([_run_layers(b_s, o32), _run_layers(b_a, a32)], axis=1)
        out = _run_layers(trunk, hidden).astype(np.float64)
        return o + out if delta else out

    return net


def _core_fn(core: Any) -> Callable[[FloatArray, FloatArray], FloatArray] | None:
    """A check-free ``(s, a) -> s'`` of one model core on normalized rows, or None."""
    from frugalrl.models.networks import TransitionModel
    from frugalrl.models.predictors import LinearPredictor, PersistencePredictor
    from frugalrl.models.target_models import CorrectedCore, ResidualCore

    if isinstance(core, PersistencePredictor):
        return lambda o, a: o
    if isinstance(core, LinearPredictor):
        w = np.asarray(core.weights)
        ws, wa, c = w[: core.obs_dim], w[core.obs_dim : -1], w[-1]
        return lambda o, a: o @ ws + a @ wa + c
    if isinstance(core, TransitionModel):
        fast = _numpy_net(core)
        if fast is not None:
            return fast
        import torch

        def net(o: FloatArray, a: FloatArray) -> FloatArray:
            with torch.inference_mode():
                out = core(
                    torch.from_numpy(o.astype(np.float32)), torch.from_numpy(a.astype(np.float32))
                )
            result: FloatArray = out.numpy().astype(np.float64)
            return result

        return net
    if isinstance(core, ResidualCore):
        lin, res = _core_fn(core.linear), _core_fn(core.net)
        if lin is None or res is None:
            return None
        scale = np.asarray(core.scale)
        return lambda o, a: lin(o, a) + scale * (res(o, a) - o)
    if isinstance(core, CorrectedCore):
        return _corrected_fn(core)
    return None


def _corrected_fn(core: Any) -> Callable[[FloatArray, FloatArray], FloatArray] | None:
    """The check-free form of a :class:`~frugalrl.models.CorrectedCore`: the source's function,
    its linear correction (``W`` split by input block) and the optional residual network."""
    base = _core_fn(core.base)
    if base is None:
        return None
    w = np.asarray(core.weights)
    ds = w.shape[1]
    da = w.shape[0] - 2 * ds - 1
    w_s, w_a, w_f, c = w[:ds], w[ds : ds + da], w[ds + da : -1], w[-1]
    net = None if core.net is None else _core_fn(core.net)
    if core.net is not None and net is None:
        return None
    scale = None if core.scale is None else np.asarray(core.scale)

    def fn(o: FloatArray, a: FloatArray) -> FloatArray:
        f = base(o, a)
        out: FloatArray = f + o @ w_s + a @ w_a + f @ w_f + c
        if net is not None and scale is not None:
            out = out + scale * (net(o, a) - o)
        return out

    return fn


def _affine_members(
    members: Any, om: FloatArray, osc: FloatArray, am: FloatArray, asc: FloatArray
) -> tuple[MemberFn, list[OneFn]]:
    """Linear members with their normalizer folded in: ``s' = s Wₛ + a Wₐ + c`` in env units
    (the same map as normalize → ``[s, a, 1] W`` → denormalize, in two matrix products); the
    stacked function and one per member."""
    ws, wa, cs = [], [], []
    for m in members:
        w = np.asarray(m.weights)
        w_s, w_a, c = w[: m.obs_dim], w[m.obs_dim : -1], w[-1]
        ws.append(w_s / osc[:, None] * osc[None, :])
        wa.append(w_a / asc[:, None] * osc[None, :])
        cs.append((c - (om / osc) @ w_s - (am / asc) @ w_a) * osc + om)
    ones: list[OneFn] = [_affine_one(*m) for m in zip(ws, wa, cs, strict=True)]
    if len(members) == 1:
        one = ones[0]
        return (lambda s, a: one(s, a)[None]), ones
    w_sk, w_ak, ck = np.stack(ws), np.stack(wa), np.stack(cs)[:, None, :]
    return (lambda s, a: s @ w_sk + a @ w_ak + ck), ones


def _affine_one(w_s: FloatArray, w_a: FloatArray, c: FloatArray) -> OneFn:
    return lambda s, a: s @ w_s + a @ w_a + c


def _in_env_units(
    f: OneFn, om: FloatArray, osc: FloatArray, am: FloatArray, asc: FloatArray
) -> OneFn:
    return lambda s, a: f((s - om) / osc, (a - am) / asc) * osc + om


def _member_fn(model: Any) -> tuple[MemberFn, int, list[OneFn] | None]:
    """``(s, a) -> (K, N, d_s)`` member predictions in env units, K, and the K members'
    own ``(s, a) -> (n, d_s)`` (env units) where the model is compiled, else None.

    A :class:`~frugalrl.models.TargetModel` with continuous actions is compiled into check-free
    array code (the same arithmetic as its ``predict``); anything else is called as it is."""
    from frugalrl.models.predictors import LinearPredictor
    from frugalrl.models.target_models import EnsembleCore, TargetModel

    if isinstance(model, TargetModel) and model.action_encoding.scheme == "identity":
        members = model.core.members if isinstance(model.core, EnsembleCore) else (model.core,)
        fns = [_core_fn(m) for m in members]
        if all(f is not None for f in fns):
            if model.normalizer is None:
                om, osc = np.zeros(model.obs_dim), np.ones(model.obs_dim)
                am, asc = np.zeros(model.act_dim), np.ones(model.act_dim)
            else:
                om, osc = _affine_of(model.normalizer.obs, model.obs_dim)
                am, asc = _affine_of(model.normalizer.acts, model.act_dim)
            ready = [f for f in fns if f is not None]
            if all(isinstance(m, LinearPredictor) for m in members):
                stacked, ones = _affine_members(members, om, osc, am, asc)
                return stacked, len(members), ones

            def compiled(s: FloatArray, a: FloatArray) -> FloatArray:
                o_n, a_n = (s - om) / osc, (a - am) / asc
                return np.stack([f(o_n, a_n) for f in ready]) * osc + om

            return compiled, len(ready), [_in_env_units(f, om, osc, am, asc) for f in ready]
    if callable(getattr(model, "member_predictions", None)):
        k = getattr(model, "members", 1)
        return model.member_predictions, (k if isinstance(k, int) and k >= 1 else 1), None
    return (lambda s, a: np.asarray(model.predict(s, a), dtype=np.float64)[None]), 1, None


class ModelRollout:
    """A model inside a task, stepped for N candidates at once (env units throughout).

    ``model`` predicts next states in the env's units (a :class:`~frugalrl.models.TargetModel`,
    an ensemble, or any ``predict(obs, acts)`` in env units); ``task`` gives reward,
    termination, bounds and the optional terminal value."""

    def __init__(self, model: Predictor, task: TaskSpec) -> None:
        self.model = model
        self.task = task
        self._fn, self.members, self._member_fns = _member_fn(model)
        self._obs_low = task.obs_low.astype(np.float64)
        self._obs_high = task.obs_high.astype(np.float64)

    def step(
        self,
        s: FloatArray,
        a: FloatArray,
        member: NDArray[np.intp] | None,
        *,
        disagreement: bool = True,
    ) -> tuple[FloatArray, FloatArray]:
        """Next states (N, d_s) and disagreement (N,) (zeros for a single model) for actions
        ``a`` already inside the bounds. Non-finite predictions are not checked here (they
        propagate into the returns, which :func:`planned_returns` checks once).

        With ``member`` and ``disagreement=False`` a compiled ensemble runs each member on its
        own candidates only (one member's cost per candidate instead of K) and the returned
        disagreement is zeros; the next states are the same."""
        if member is not None and not disagreement and self._member_fns is not None:
            nxt = self._assigned(s, a, np.asarray(member))
            if nxt is not None:
                return self._clip(nxt), np.zeros(s.shape[0])
        preds = self._fn(s, a)
        if self.members > 1:
            spread = np.linalg.norm(preds.std(axis=0), axis=1)
            nxt = preds.mean(axis=0) if member is None else preds[member, np.arange(s.shape[0])]
        else:
            nxt, spread = preds[0], np.zeros(s.shape[0])
        return self._clip(nxt), spread

    def _assigned(
        self, s: FloatArray, a: FloatArray, member: NDArray[np.intp]
    ) -> FloatArray | None:
        """``f_{member[i]}(s_i, a_i)`` (N, d_s): the rows grouped by member, one call each;
        None for anything but N integers in ``0..K-1`` (left to the full computation)."""
        fns = self._member_fns
        assert fns is not None
        if len(fns) == 1:
            return fns[0](s, a)
        if member.shape != (s.shape[0],) or member.dtype.kind not in "iu":
            return None
        order = np.argsort(member, kind="stable")
        bounds = np.searchsorted(member[order], np.arange(len(fns) + 1))
        if bounds[0] != 0 or bounds[-1] != s.shape[0]:
            return None
        s_o, a_o = s[order], a[order]
        out = np.empty_like(s, dtype=np.float64)
        for k, fn in enumerate(fns):
            lo, hi = int(bounds[k]), int(bounds[k + 1])
            if hi > lo:
                out[order[lo:hi]] = fn(s_o[lo:hi], a_o[lo:hi])
        return out

    def _clip(self, nxt: FloatArray) -> FloatArray:
        if self.task.clip_state is not None:
            return np.asarray(self.task.clip_state(nxt), dtype=np.float64)
        return np.minimum(np.maximum(nxt, self._obs_low), self._obs_high)


def planned_returns(
    rollout: ModelRollout,
    s0: FloatArray,
    actions: FloatArray,
    *,
    discount: float = 1.0,
    member: NDArray[np.intp] | None = None,
    disagreement_penalty: float = 0.0,
) -> FloatArray:
    """The planned return R (module docstring) of N action sequences ``actions`` (N, H, d_a)
    from the state ``s0`` (d_s,); ``member`` (N,) assigns each sequence an ensemble member
    (None: the ensemble mean)."""
    n, horizon, _ = actions.shape
    task = rollout.task
    actions = np.minimum(np.maximum(actions, task.act_low), task.act_high)
    s = np.repeat(np.asarray(s0, dtype=np.float64).reshape(1, -1), n, axis=0)
    alive = np.ones(n)
    total = np.zeros(n)
    weight = 1.0
    for t in range(horizon):
        a = actions[:, t]
        nxt, spread = rollout.step(s, a, member, disagreement=bool(disagreement_penalty))
        term = task.terminated(nxt)
        r = task.reward(s, a, nxt, term)
        if disagreement_penalty:
            r = r - disagreement_penalty * spread
        total += (weight * alive) * r
        alive = alive * ~term
        s = nxt
        weight *= discount
    if task.terminal_value is not None:
        total += weight * alive * np.asarray(task.terminal_value(s), dtype=np.float64).reshape(n)
    if not (np.isfinite(total).all() and np.isfinite(s).all()):  # NaN states propagate to s_H
        raise NonFiniteError(
            "the planned returns are NaN or infinite: the model predicted NaN or infinite next "
            "states (retrain it or check its inputs), or the task's reward is not finite"
        )
    return total


def cem_refit(
    samples: FloatArray, returns: FloatArray, elites: int
) -> tuple[FloatArray, FloatArray]:
    """Mean and standard deviation (H, d_a) of the ``elites`` best sequences."""
    chosen = samples[_best(returns, elites)]
    return chosen.mean(axis=0), chosen.std(axis=0)


def _best(returns: FloatArray, k: int) -> NDArray[np.intp]:
    """Indices of the ``k`` largest returns (in no particular order)."""
    k = min(int(k), returns.size)
    return np.argpartition(-returns, k - 1)[:k]


def mppi_refit(samples: FloatArray, returns: FloatArray, temperature: float) -> FloatArray:
    """The return-weighted mean sequence (H, d_a): weights ``exp((R − max R) / (λ·std R))``."""
    spread = float(returns.std())
    scale = temperature * (spread if spread > 1e-12 else 1.0)
    w = np.exp((returns - returns.max()) / scale)
    w /= w.sum()
    out: FloatArray = np.tensordot(w, samples, axes=1)
    return out


class MPCPolicy:
    """A receding-horizon controller that plans on a learned model (see the module docstring).

    Args:
        model: predicts next states in the env's units (a :class:`~frugalrl.models.TargetModel`
            bundle, an ensemble for trajectory sampling, or any ``predict(obs, acts)``).
        task: the task planned for; None takes the task the model records.
        config: the planner's settings (:class:`PlannerConfig`).
        seed: seed of the sampling (same seed → same actions).
    """

    def __init__(
        self,
        model: Predictor,
        task: TaskSpec | None = None,
        config: PlannerConfig | None = None,
        *,
        seed: int | np.random.Generator | None = 0,
    ) -> None:
        if not isinstance(model, Predictor):
            raise ParameterError(f"model must have predict(obs, acts), got {type(model).__name__}")
        self.task = resolve_task(model, task)
        self.config = config if config is not None else PlannerConfig()
        if not isinstance(self.config, PlannerConfig):
            raise ParameterError(f"config must be a PlannerConfig, got {type(config).__name__}")
        self.rollout = ModelRollout(model, self.task)
        check_model_fits_task(model, self.task)  # the model predicts in env units
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        low, high = self.task.act_low, self.task.act_high
        finite = np.isfinite(low) & np.isfinite(high)
        with np.errstate(invalid="ignore"):  # inf − inf where a bound is infinite
            self._center = np.where(finite, (low + high) / 2, 0.0)
            self._scale = np.where(finite, (high - low) / 2, 1.0)
        self._means: list[FloatArray | None] = []
        self.plan_seconds: list[float] = []
        """Wall time of every :meth:`plan` call (seconds)."""
        self.last_planned_return: float = float("nan")
        """Planned return of the last plan's mean sequence (its model's estimate)."""

    # -- SB3 policy interface ---------------------------------------------------------------------

    def reset(self) -> None:
        """Forget the warm starts (call at the start of every episode)."""
        self._means = []

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """SB3's policy call: ``(actions, None)`` for one observation (d_s,) or a batch
        (n, d_s); ``episode_start[i]`` restarts env ``i``'s warm start. The plan is stochastic
        through the planner's own generator either way; ``deterministic`` is accepted for SB3."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs.reshape(1, -1) if single else obs
        if batch.ndim != 2 or batch.shape[1] != self.task.obs_dim:
            raise ShapeError(
                f"expected observations with {self.task.obs_dim} entries, got shape {obs.shape}"
            )
        if len(self._means) != batch.shape[0]:
            self._means = [None] * batch.shape[0]
        starts = (
            np.zeros(batch.shape[0], dtype=bool)
            if episode_start is None
            else np.asarray(episode_start, dtype=bool).reshape(-1)
        )
        acts = np.empty((batch.shape[0], self.task.act_dim), dtype=np.float32)
        for i, s in enumerate(batch):
            if starts.size == batch.shape[0] and starts[i]:
                self._means[i] = None
            acts[i], self._means[i] = self._plan_from(s, self._means[i])
        return (acts[0] if single else acts), None

    def plan(self, obs: Any) -> NDArray[np.float32]:
        """The action for one observation, continuing the current episode's warm start."""
        action, _ = self.predict(np.asarray(obs, dtype=np.float64).reshape(-1))
        return action

    # -- one control step -----------------------------------------------------------------------

    def _plan_from(
        self, s: FloatArray, warm: FloatArray | None
    ) -> tuple[NDArray[np.float32], FloatArray]:
        if not np.all(np.isfinite(s)):
            raise NonFiniteError(f"the observation {s.tolist()} is NaN or infinite")
        cfg, task = self.config, self.task
        t0 = time.perf_counter()
        h, d_a = cfg.horizon, task.act_dim
        if warm is None:
            mean = np.broadcast_to(self._center, (h, d_a)).copy()
        else:
            mean = np.concatenate([warm[1:], warm[-1:]], axis=0)
        std = np.broadcast_to(cfg.init_std * self._scale, (h, d_a)).copy()
        floor = cfg.min_std * self._scale
        member = None
        if self.rollout.members > 1 and cfg.trajectory_sampling:
            member = self.rng.integers(0, self.rollout.members, size=cfg.samples)
        a = cfg.smoothing
        kept: FloatArray | None = None
        for _ in range(cfg.iterations):
            noise = self.rng.standard_normal((cfg.samples, h, d_a))
            seqs = _clip_to(mean + std * noise, task.act_low, task.act_high)
            seqs[0] = _clip_to(mean, task.act_low, task.act_high)  # the current mean competes
            if kept is not None:  # CEM: last iteration's elites compete again (iCEM)
                seqs[1 : 1 + kept.shape[0]] = kept
            ret = planned_returns(
                self.rollout,
                s,
                seqs,
                discount=cfg.discount,
                member=member,
                disagreement_penalty=cfg.disagreement_penalty,
            )
            if cfg.planner == "cem":
                elite = seqs[_best(ret, cfg.elites)]
                new_mean, new_std = elite.mean(axis=0), elite.std(axis=0)
                # the elites compete again, in the slots after the mean (all but one sample)
                kept = elite if cfg.elites < cfg.samples else seqs[_best(ret, cfg.samples - 1)]
                std = np.maximum(a * std + (1 - a) * new_std, floor)
            else:
                new_mean = mppi_refit(seqs, ret, cfg.temperature)
            mean = a * mean + (1 - a) * new_mean
            self.last_planned_return = float(ret[0])
        mean = _clip_to(mean, task.act_low, task.act_high)
        self.plan_seconds.append(time.perf_counter() - t0)
        return mean[0].astype(np.float32), mean
