"""``tl-control``: DDPG trained inside learned Mountain Car models, with and without transfer,
then tested in the real env (thesis §4.3.2.2, Figs 4.6-4.7, Table 4.3; SPEC §7).

The generative models are ``T_300``, ``T_5000``, ``T_pend_300^5000``, ``T_cp_300^5000`` and
``T_multi_300^10000`` (built as in ``tl-prediction`` with 300 target triplets), each wrapped as a
:class:`~frugalrl.models.ModelEnv` with the real task's reward, termination, start states and
bounds (:func:`~frugalrl.models.mountain_car_task`); DDPG (the Table 4.3 preset,
:data:`~frugalrl.rl.ddpg.THESIS_DDPG`: 20 iterations × 600 transitions) is trained in each and in
the real ``MountainCarContinuous-v0``. Fig 4.6: per iteration, the mean return of the last (up to)
100 training episodes (RLlib's ``episode_reward_mean``). Fig 4.7: each policy runs 500 real
episodes of at most 450 steps; the time to goal is recorded with failures kept as 450
(``reached = False``).

Units (per seed): ``train=real``, ``train=T_300``, ``train=T_5000`` (one DDPG run each) and
``train=transfer`` (two GAAN fits, then the three transfer models). All data and target-only
models derive from the run seed, so the ``T_300`` inside ``train=transfer`` is the same network
as in ``train=T_300``. Compute (full settings, here): ≈ 45-60 s per DDPG run and ≈ 215 s per GAAN
fit, so ≈ 13 min per seed, ≈ 1.1 CPU-hours for the 5 seeds.

MPC arms (issue 16 item 4, not in the thesis; ``mpc = true`` by default): CEM model-predictive
control (:class:`frugalrl.control.MPCPolicy`) with ``control-budget``'s planner (horizon 10,
300 × 4, the ``height`` shaping; :meth:`ControlConfig.planner`) runs ``mpc_episodes`` real
episodes (at most ``eval_max_steps`` steps) per unit on

- the experiment's own models: units ``mpc/model=T_300/seed=s``, ``mpc/model=T_5000/seed=s``
  and ``mpc/model=transfer/seed=s`` (the GAAN fits again, then the three transfer models), the
  same networks as the DDPG units' (same rows and seeds);
- each target-only class of ``mpc_classes`` (:data:`MPC_CLASSES`: linear LS, linear + MLP
  residual, Δs MLP, ensemble of 5 Δs MLPs; the specs of ``frugalrl control --data``) fitted on
  the first ``L`` rows of the run's target pool: units ``mpc/model=CLASS/L=L/seed=s`` for ``L``
  in ``mpc_real_sizes`` (20, 50, 100, 300).

They are separate units, so the DDPG units and their results do not change (their RNG streams
derive from their own keys). The aggregate adds the per-arm table (``results["arms"]``,
``arms.csv``, ``arms.png``: every DDPG and MPC arm with the real transitions it used, real
success, steps to goal, return, planning time) and puts first in the measured text the arm
that reaches ≥ 90 % real success with the fewest real transitions
(:func:`fewest_real_transitions_arm`); the thesis's verdict (:func:`control_verdict`) is
untouched. Cost of the MPC arms at the defaults (one core, the 2-core machine at load ≈ 5; one
real episode per arm measured): a control step takes ≈ 3.5 ms on linear LS, ≈ 50-65 ms on the
MLP models and ≈ 260 ms on the 5-member ensemble, so 21 arm × L combinations × 5 seeds × 50
episodes of 120-450 steps would be ≈ 20-60 CPU-hours, more than half of it the ensemble, so
the default is 10 episodes per seed (50 per arm, as ``control-budget``): ≈ 4-12 CPU-hours.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal

import gymnasium as gym
import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.config import (
    Count,
    Iterations,
    NonNegativeFloat,
    PositiveFloat,
    Rows,
    RowsOrZero,
    Samples,
    UnitInterval,
)
from frugalrl.envs.ids import EnvId, make_env
from frugalrl.errors import ConfigError, FrugalError
from frugalrl.evaluation.plotting import band_figure, box_figure, new_figure
from frugalrl.evaluation.stats import CurveStats
from frugalrl.experiments.base import (
    Aggregation,
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    register,
)
from frugalrl.experiments.control_budget import REACH_SUCCESS, ControlBudgetConfig
from frugalrl.experiments.transfer_common import (
    TargetData,
    TimeToGoal,
    TransferConfig,
    check_target_sizes,
    derive_seed,
    evaluate_time_to_goal,
    gaan_config,
    mixed_training_set,
    model_label,
    seed_ci,
    settings_note,
    short_name,
    source_data,
    target_data,
)
from frugalrl.experiments.verdicts import Verdict

if TYPE_CHECKING:  # torch and stable-baselines3 load when a unit runs, not on `frugalrl list`
    from frugalrl.control import PlannerConfig
    from frugalrl.data.types import Triplets
    from frugalrl.models.model_env import ModelEnv
    from frugalrl.models.networks import TransitionModel
    from frugalrl.models.target_models import TargetModel
    from frugalrl.rl.ddpg import DDPGConfig, DDPGTrainingCurve

__all__ = [
    "MPC_CLASSES",
    "ArmResult",
    "ControlConfig",
    "ControlStats",
    "control_groups",
    "control_verdict",
    "curve_point",
    "fewest_real_transitions_arm",
    "iteration_curve",
    "mpc_arms",
    "transfer_metric_rows",
]

REAL = "real env"
_MC = "MountainCarContinuous-v0"

MpcClass = Literal["linear", "linear_residual", "mlp_delta", "ensemble"]
MPC_CLASSES: tuple[str, ...] = ("linear", "linear_residual", "mlp_delta", "ensemble")
"""Target-only model classes of the MPC arms (issue 16 item 4), each fitted on the first ``L``
real rows with :func:`frugalrl.models.fit_predictor` and the specs of
:func:`frugalrl.models.recommend.target_only_specs` (the candidates of ``frugalrl control
--data``): linear least squares, linear + MLP residual, Δs MLP, bootstrap ensemble of 5 Δs
MLPs."""
_MPC_SPEC = {
    "linear": "linear LS",
    "linear_residual": "target only [linear_residual]",
    "mlp_delta": "target only [mlp_delta]",
    "ensemble": "target only [ensemble]",
}
""":data:`MPC_CLASSES` → the label of its spec in ``target_only_specs``."""
_SHAPINGS = ("none", "height", "energy")
_CB = ControlBudgetConfig()
"""The planner setting of ``control-budget`` (CEM, horizon 10, height shaping): the MPC arms'
defaults are its defaults, not copies of its numbers."""


@dataclass(frozen=True)
class ControlConfig(TransferConfig):
    """Settings of Figs 4.6-4.7 (defaults: the thesis's; see :class:`TransferConfig` for the
    data and GAAN settings)."""

    sources: tuple[EnvId, ...] = ("Pendulum-v1", "CartPole-v1")
    """Source domains (the thesis's inverted pendulum and cart-pole)."""
    small_target: Rows = 300
    """Target triplets of the low-data models and of the GAAN fits (``T_300``)."""
    large_target: Rows = 5000
    """Target triplets of the benchmark model ``T_5000``."""
    ddpg_iterations: Iterations = 20
    """DDPG training iterations (§4.3.2.2: 20)."""
    ddpg_steps_per_iteration: Samples = 600
    """Transitions per iteration (§4.3.2.2: 600)."""
    ddpg_learning_starts: RowsOrZero = 1000
    """Uniform random warm-up steps before training (RLlib 2.2.0 default, see THESIS_DDPG)."""
    ddpg_gradient_steps: Count = 3
    """Gradient steps per env step (Table 4.3 "Q-learning steps")."""
    ddpg_noise_sigma: NonNegativeFloat = 0.5
    """Ornstein-Uhlenbeck exploration noise σ in normalized action units. The thesis does not
    state it; RLlib 2.2.0's default, 0.04 (:data:`frugalrl.rl.ddpg.THESIS_DDPG`), does not solve
    even the real Mountain Car in 20 × 600 steps (0 % success), σ = 0.5 does (100 %, median 73
    steps; docs/transfer.md), so 0.5 is the default and ``--set ddpg_noise_sigma=0.04`` gives
    the preset's."""
    train_episode_steps: Count = 999
    """Step limit of training episodes, in the models and in the real env (the real env's)."""
    eval_episodes: Count = 500
    """Real-env test episodes per policy (Fig 4.7: 500)."""
    eval_max_steps: Count = 450
    """Step limit of a test episode (Fig 4.7: 450); not reaching the goal counts as this."""
    curve_eval_episodes: Count = 20
    """Real-env episodes (at most ``eval_max_steps`` steps, the same start states every time)
    per point of the real-env learning curve: the untrained actor (iteration 0) and the policy
    after each DDPG iteration (not in the thesis; the §4.2.3 transfer metrics need it)."""
    success_threshold: UnitInterval = 0.9
    """Real-env success rate of the "time to threshold" metric (§4.2.3): the first DDPG
    iteration whose curve point reaches it."""
    ultimate_last: Count = 3
    """Curve points (the last ones) averaged by the "ultimate performance" metric (§4.2.3)."""
    smoothing_window: Count = 100
    """Training episodes averaged per point of Fig 4.6 (RLlib's ``episode_reward_mean``)."""
    ensemble_size: Count = 1
    """Members of each generative model (1: a single network, the thesis's). With more, every
    model (``T_300``, ``T_5000``, the transfer models) is a bootstrap ensemble of the same
    class (:func:`frugalrl.models.fit_predictor`), needed by the guard below."""
    guard_penalty: NonNegativeFloat = 0.0
    """MOPO-style reward penalty λ: DDPG sees ``r − λ·u(s, a)`` inside a model, ``u`` the
    ensemble disagreement (:class:`frugalrl.models.UncertaintyGuard`; needs
    ``ensemble_size > 1``)."""
    guard_max_disagreement: PositiveFloat | None = None
    """Truncate model rollouts where the disagreement exceeds this (None: never; needs
    ``ensemble_size > 1``)."""
    guard_quantile: UnitInterval | None = None
    """Calibrate the truncation threshold instead of fixing it: cut model rollouts where the
    ensemble disagrees more than the given quantile of its disagreement on the model's own
    training rows (:meth:`frugalrl.models.UncertaintyGuard.calibrated`; e.g. 0.99; needs
    ``ensemble_size > 1``; excludes ``guard_max_disagreement``). None: no calibration."""
    fail_below: UnitInterval = 0.5
    """A policy "fails" (the claim about ``T_300``) if its success rate is below this."""
    like_within: UnitInterval = 0.1
    """A transfer model "reaches the goal like ``T_5000``" if its success rate is at least
    ``fail_below`` and at least ``T_5000``'s minus this."""
    mpc: bool = True
    """Run the model-predictive-control arms (issue 16 item 4; not in the thesis): CEM MPC
    (:class:`frugalrl.control.MPCPolicy`) on the real env with each of the experiment's models
    (``T_300``, ``T_5000``, the transfer models; see ``mpc_experiment_models``) and with each
    target-only class of ``mpc_classes`` fitted on ``L`` real rows for every ``L`` in
    ``mpc_real_sizes``. They are separate units (``mpc/...``); the DDPG units do not change."""
    mpc_experiment_models: bool = True
    """With ``mpc``: also plan on the experiment's own models (``T_300``, ``T_5000`` and the
    transfer models, the same networks DDPG trains in; the transfer unit repeats the GAAN
    fits)."""
    mpc_classes: tuple[MpcClass, ...] = MPC_CLASSES  # type: ignore[assignment]
    """Target-only classes planned on (:data:`MPC_CLASSES`): ``linear``, ``linear_residual``,
    ``mlp_delta``, ``ensemble``; MLPs train like the experiment's transition models."""
    mpc_real_sizes: tuple[Rows, ...] = (20, 50, 100, 300)
    """Real rows ``L`` of the target-only MPC models (the first ``L`` of the target pool, also
    their normalizer's rows), strictly increasing, each ≥ 2 and ≤ ``target_pool_size``."""
    mpc_episodes: Count = 10
    """Real MPC episodes per unit (at most ``eval_max_steps`` steps; the same seeded starts for
    every MPC arm of a seed): 5 seeds × 10 = 50 per arm, as in ``control-budget``."""
    mpc_shaping: Literal["none", "height", "energy"] = _CB.shaping
    """Planning shaping of the task (:func:`frugalrl.models.task_for`), control-budget's
    default; recorded as the objective."""
    mpc_horizon: Count = _CB.horizon
    """CEM planning horizon (control-budget's default, chosen there; ``PlannerConfig``'s 60
    plans through a few-row model's wrong hill)."""
    mpc_samples: Count = _CB.samples
    """CEM candidate sequences per iteration (control-budget's default; elites: a tenth)."""
    mpc_iterations: Count = _CB.iterations
    """CEM refinements per control step (control-budget's default)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.target_env != _MC:
            raise ConfigError(
                f"tl-control uses the Mountain Car task (reward, termination, start states); "
                f"target_env must be {_MC!r}, got {self.target_env!r}"
            )
        if not self.sources:
            raise ConfigError("sources must name at least one source env")
        check_target_sizes("small_target", [self.small_target], self.target_pool_size)
        check_target_sizes("large_target", [self.large_target], self.target_pool_size)
        for name in (
            "ddpg_iterations",
            "ddpg_steps_per_iteration",
            "ddpg_gradient_steps",
            "train_episode_steps",
            "eval_episodes",
            "eval_max_steps",
            "curve_eval_episodes",
            "ultimate_last",
            "smoothing_window",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")
        if isinstance(self.ddpg_learning_starts, bool) or self.ddpg_learning_starts < 0:
            raise ConfigError("ddpg_learning_starts must be an integer >= 0")
        if not self.ddpg_noise_sigma >= 0:
            raise ConfigError(f"ddpg_noise_sigma must be >= 0, got {self.ddpg_noise_sigma!r}")
        k = self.ensemble_size
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ConfigError(f"ensemble_size must be an integer >= 1, got {k!r}")
        guarded = (
            self.guard_penalty != 0.0
            or self.guard_max_disagreement is not None
            or self.guard_quantile is not None
        )
        if guarded and k < 2:
            raise ConfigError(
                "guard_penalty / guard_max_disagreement / guard_quantile need an ensemble: set "
                "ensemble_size >= 2"
            )
        if self.guard_quantile is not None:
            if self.guard_max_disagreement is not None:
                raise ConfigError(
                    "set either guard_quantile (a calibrated threshold) or "
                    "guard_max_disagreement (a fixed one), not both"
                )
            if not 0.0 < float(self.guard_quantile) <= 1.0:
                raise ConfigError(f"guard_quantile must lie in (0, 1], got {self.guard_quantile}")
        if guarded:
            from frugalrl.models.model_env import UncertaintyGuard

            try:
                UncertaintyGuard(self.guard_penalty, self.guard_max_disagreement)
            except FrugalError as exc:
                raise ConfigError(str(exc)) from None
        if self.ultimate_last > self.ddpg_iterations + 1:
            raise ConfigError(
                f"ultimate_last = {self.ultimate_last} exceeds the {self.ddpg_iterations + 1} "
                "real-env curve points (iterations 0..ddpg_iterations); lower it"
            )
        for name in ("fail_below", "like_within", "success_threshold"):
            if not 0.0 <= float(getattr(self, name)) <= 1.0:
                raise ConfigError(f"{name} must lie in [0, 1]")
        for name in ("mpc", "mpc_experiment_models"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be true or false, got {getattr(self, name)!r}")
        for name in ("mpc_episodes", "mpc_horizon", "mpc_samples", "mpc_iterations"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")
        if self.mpc_samples < 2:
            raise ConfigError("mpc_samples must be >= 2 (CEM keeps a tenth of them as elites)")
        if self.mpc_shaping not in _SHAPINGS:
            raise ConfigError(
                f"mpc_shaping must be one of {list(_SHAPINGS)}, got {self.mpc_shaping!r}"
            )
        classes = list(self.mpc_classes)
        unknown = [c for c in classes if c not in MPC_CLASSES]
        if unknown:
            raise ConfigError(f"unknown mpc_classes {unknown!r}; use some of {list(MPC_CLASSES)}")
        if len(set(classes)) != len(classes):
            raise ConfigError(f"mpc_classes must not repeat: {self.mpc_classes!r}")
        sizes = list(self.mpc_real_sizes)
        if classes:
            check_target_sizes("mpc_real_sizes", sizes, self.target_pool_size)
        if sizes != sorted(set(sizes)) or any(
            isinstance(n, bool) or not isinstance(n, int) or n < 2 for n in sizes
        ):
            raise ConfigError(
                f"mpc_real_sizes must be strictly increasing integers >= 2: {self.mpc_real_sizes!r}"
            )
        if self.mpc and not classes and not self.mpc_experiment_models:
            raise ConfigError(
                "mpc is on but plans on nothing: name some mpc_classes, set "
                "mpc_experiment_models = true, or set mpc = false"
            )

    def ddpg(self) -> DDPGConfig:
        """The DDPG preset of Table 4.3 with this config's iterations and warm-up."""
        from frugalrl.rl.ddpg import THESIS_DDPG

        return replace(
            THESIS_DDPG,
            n_iterations=self.ddpg_iterations,
            steps_per_iteration=self.ddpg_steps_per_iteration,
            learning_starts=self.ddpg_learning_starts,
            gradient_steps=self.ddpg_gradient_steps,
            noise_sigma=self.ddpg_noise_sigma,
        )

    def planner(self) -> PlannerConfig:
        """The CEM planner of every MPC arm: control-budget's
        (:meth:`ControlBudgetConfig.planner`) with this config's horizon, samples and
        iterations."""
        planner: PlannerConfig = ControlBudgetConfig(
            shaping=self.mpc_shaping,
            horizon=self.mpc_horizon,
            samples=self.mpc_samples,
            iterations=self.mpc_iterations,
        ).planner()
        return planner


def control_groups(config: ControlConfig) -> dict[str, list[str]]:
    """Unit groups and the policies (model labels) each trains."""
    L, big, S = config.small_target, config.large_target, config.source_size
    names = [short_name(e) for e in config.sources]
    transfer = [model_label(L, S, n) for n in names]
    if len(names) > 1:
        transfer.append(model_label(L, S * len(names), "multi"))
    return {
        "real": [REAL],
        model_label(L): [model_label(L)],
        model_label(big): [model_label(big)],
        "transfer": transfer,
    }


def iteration_curve(
    curve: DDPGTrainingCurve, n_iterations: int, steps_per_iteration: int, window: int
) -> FloatArray:
    """Fig 4.6's points: after each iteration, the mean return of the last ``window`` episodes
    finished so far (NaN before the first finished episode)."""
    out = np.full(int(n_iterations), np.nan)
    for k in range(int(n_iterations)):
        done = curve.returns[curve.timesteps <= (k + 1) * steps_per_iteration]
        if done.size:
            out[k] = float(np.mean(done[-int(window) :]))
    return out


def mpc_arms(config: ControlConfig) -> dict[str, list[str]]:
    """MPC unit name → the arm labels it plans with: one unit per experiment model group
    (``T_300``, ``T_5000``, ``transfer`` with its transfer models) and one per target-only
    class (run at every ``L`` of ``mpc_real_sizes``); empty with ``mpc`` off."""
    if not config.mpc:
        return {}
    out: dict[str, list[str]] = {}
    if config.mpc_experiment_models:
        for g, labels in control_groups(config).items():
            if g != "real":
                out[g] = [f"MPC on {lab}" for lab in labels]
    for c in config.mpc_classes:
        out[c] = [f"MPC on {c}"]
    return out


def _units(config: ControlConfig, seeds: Sequence[int]) -> list[Unit]:
    units = [
        Unit(key=f"train={g}/seed={s}", seed=s, params={"group": g})
        for g in control_groups(config)
        for s in seeds
    ]
    for g in mpc_arms(config):
        sizes = list(config.mpc_real_sizes) if g in MPC_CLASSES else [None]
        for L in sizes:
            for s in seeds:
                if L is None:
                    units.append(Unit(key=f"mpc/model={g}/seed={s}", seed=s, params={"mpc": g}))
                else:
                    units.append(
                        Unit(
                            key=f"mpc/model={g}/L={L}/seed={s}",
                            seed=s,
                            params={"mpc": g, "L": int(L)},
                        )
                    )
    return units


def _model_env(config: ControlConfig, model: TransitionModel, tgt: TargetData) -> ModelEnv:
    from frugalrl.models.model_env import ModelEnv, mountain_car_task

    return ModelEnv(
        model,
        task=mountain_car_task(max_episode_steps=config.train_episode_steps),
        obs_normalizer=tgt.normalizer.obs,
        act_normalizer=tgt.normalizer.acts,
    )


def _fit_model(
    config: ControlConfig, train: Any, tgt: TargetData, seed: int
) -> tuple[Any, ModelEnv]:
    """The generative model of one policy and its env: a single transition model (the
    thesis's), or, with ``ensemble_size > 1``, a bootstrap ensemble bundle with the guard."""
    from frugalrl.models.model_env import ModelEnv, UncertaintyGuard, mountain_car_task
    from frugalrl.models.target_models import PredictorSpec, fit_predictor
    from frugalrl.models.training import fit_transition_model

    t_cfg = gaan_config(config).transition
    if config.ensemble_size == 1:
        model, _ = fit_transition_model(train, t_cfg, seed=seed)
        return model, _model_env(config, model, tgt)
    bundle = fit_predictor(
        PredictorSpec(
            "mlp_delta" if t_cfg.predict_delta else "mlp",
            transition=t_cfg,
            ensemble_size=config.ensemble_size,
        ),
        train,
        seed=seed,
        normalizer=tgt.normalizer,
        train_is_normalized=True,
    )
    guard: UncertaintyGuard | None = None
    if config.guard_quantile is not None:
        raw = tgt.normalizer.inverse_transform(train)  # the bundle works in env units
        guard = UncertaintyGuard.calibrated(
            bundle,
            raw.obs,
            raw.acts,
            quantile=float(config.guard_quantile),
            penalty=config.guard_penalty,
        )
    elif config.guard_penalty != 0.0 or config.guard_max_disagreement is not None:
        guard = UncertaintyGuard(config.guard_penalty, config.guard_max_disagreement)
    env = ModelEnv(
        bundle,
        task=mountain_car_task(max_episode_steps=config.train_episode_steps),
        guard=guard,
    )
    return bundle.normalized(), env


def curve_point(config: ControlConfig, policy: Any, run_seed: int) -> tuple[float, float]:
    """One point of the real-env learning curve: success rate and mean return of ``policy`` over
    ``curve_eval_episodes`` real episodes of at most ``eval_max_steps`` steps, all run together
    (a vector env, one batched ``predict`` per step), from start states fixed by ``run_seed``."""
    ttg = evaluate_time_to_goal(
        policy,
        config.target_env,
        config.curve_eval_episodes,
        max_steps=config.eval_max_steps,
        seed=derive_seed(run_seed, "curve_eval"),
    )
    returns = np.zeros(1) if ttg.returns is None else ttg.returns  # always recorded there
    return ttg.success_rate, float(np.mean(returns))


def _train_and_test(
    config: ControlConfig, env: gym.Env[Any, Any], seed: int, run_seed: int, progress: bool
) -> tuple[FloatArray, TimeToGoal, DDPGTrainingCurve, FloatArray]:
    """Train DDPG in ``env``; return Fig 4.6's points, the Fig 4.7 test and the real-env curve
    ``(iterations + 1, 2)``: success rate and mean return at iterations 0..n."""
    from frugalrl.rl.ddpg import train_ddpg

    ddpg = config.ddpg()
    real_curve = np.full((ddpg.n_iterations + 1, 2), np.nan)

    def on_iteration(model: Any, k: int) -> None:
        if k <= ddpg.n_iterations:
            real_curve[k] = curve_point(config, model, run_seed)

    model, curve = train_ddpg(env, ddpg, seed=seed, progress=progress, on_iteration=on_iteration)
    points = iteration_curve(
        curve, ddpg.n_iterations, ddpg.steps_per_iteration, config.smoothing_window
    )
    ttg = evaluate_time_to_goal(
        model,
        config.target_env,
        config.eval_episodes,
        max_steps=config.eval_max_steps,
        seed=derive_seed(run_seed, "eval"),
    )
    return points, ttg, curve, real_curve


def _transfer_sets(
    config: ControlConfig,
    tgt: TargetData,
    t_n: Any,
    seed: int,
    labels: Sequence[str],
    progress: bool,
) -> Iterator[tuple[str, Triplets]]:
    """The training sets of the transfer models (``labels``, in order), yielded one at a time
    (the caller fits each before the next is built): two GAAN fits (Algorithm 3, with ``T_300``
    ``t_n`` as T̂_T), then ``L`` target rows plus each source's synthetic rows."""
    from frugalrl.models.networks import TransitionModel as TransitionModelCls
    from frugalrl.models.training import fit_transition_model
    from frugalrl.transfer.train import fit_multi_source

    gcfg = gaan_config(config)
    n = config.small_target
    if not isinstance(t_n, TransitionModelCls):
        # Algorithm 3 needs one network as T̂_T: the thesis's T_300.
        t_n, _ = fit_transition_model(
            tgt.pool[:n], gcfg.transition, seed=derive_seed(seed, "model", n)
        )
    L = config.small_target
    sources = [source_data(config, e, seed) for e in config.sources]
    fits = fit_multi_source(
        sources,
        tgt.pool[:L],
        gcfg,
        seed=derive_seed(seed, "gaan", L),
        transition_model=t_n,
        progress=progress,
    )
    synthetic = [f.mapping.to_target(s) for f, s in zip(fits, sources, strict=True)]
    groups = [[i] for i in range(len(sources))]
    if len(sources) > 1:
        groups.append(list(range(len(sources))))
    for label, idx in zip(labels, groups, strict=True):
        yield (
            label,
            mixed_training_set(tgt.pool, L, [synthetic[i] for i in idx], config.source_size),
        )


def _run_unit(config: ControlConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    if "mpc" in unit.params:
        return _run_mpc_unit(config, unit, ctx)
    seed, group = unit.seed, str(unit.params["group"])
    labels = control_groups(config)[group]
    envs: list[gym.Env[Any, Any]] = []
    if group == "real":
        envs.append(make_env(config.target_env, max_episode_steps=config.train_episode_steps))
    else:
        tgt = target_data(config, seed, include_test=False)
        big = group == model_label(config.large_target)
        n = config.large_target if big else config.small_target
        t_n, t_env = _fit_model(config, tgt.pool[:n], tgt, derive_seed(seed, "model", n))
        if group != "transfer":
            envs.append(t_env)
        else:
            t_env.close()
            for label, train in _transfer_sets(config, tgt, t_n, seed, labels, ctx.progress):
                _, mix_env = _fit_model(config, train, tgt, derive_seed(seed, "model", label))
                envs.append(mix_env)
    out: UnitResult = {"labels": labels}
    for i, env in enumerate(envs):
        points, ttg, curve, real_curve = _train_and_test(
            config, env, derive_seed(ctx.seed, "ddpg", i), seed, ctx.progress
        )
        env.close()
        guard = getattr(env, "guard", None)
        threshold = getattr(guard, "max_disagreement", None)
        if threshold is not None:
            out[f"p{i}_guard_threshold"] = float(threshold)
        out[f"p{i}_curve"] = points
        out[f"p{i}_steps"] = ttg.steps
        out[f"p{i}_reached"] = ttg.reached
        out[f"p{i}_train_returns"] = curve.returns
        out[f"p{i}_train_timesteps"] = curve.timesteps.astype(np.float64)
        iters = np.arange(real_curve.shape[0], dtype=np.float64)
        out[f"p{i}_eval_iteration"] = iters
        out[f"p{i}_eval_samples"] = iters * config.ddpg_steps_per_iteration
        out[f"p{i}_eval_success"] = real_curve[:, 0]
        out[f"p{i}_eval_return"] = real_curve[:, 1]
    return out


def _planning_model(
    config: ControlConfig, train: Triplets, tgt: TargetData, seed: int
) -> TargetModel:
    """The generative model :func:`_fit_model` fits (same class, rows, seed: the same network
    DDPG trains in), as a bundle in env units for the planner."""
    from frugalrl.models.target_models import PredictorSpec, TargetModel, fit_predictor
    from frugalrl.models.training import fit_transition_model

    t_cfg = gaan_config(config).transition
    kind: Literal["mlp", "mlp_delta"] = "mlp_delta" if t_cfg.predict_delta else "mlp"
    if config.ensemble_size == 1:
        model, _ = fit_transition_model(train, t_cfg, seed=seed)
        spec = PredictorSpec(kind, transition=t_cfg)
        return TargetModel(spec, model, train.obs_dim, train.act_dim, tgt.normalizer)
    return fit_predictor(
        PredictorSpec(kind, transition=t_cfg, ensemble_size=config.ensemble_size),
        train,
        seed=seed,
        normalizer=tgt.normalizer,
        train_is_normalized=True,
    )


def _class_model(config: ControlConfig, cls: str, L: int, seed: int) -> TargetModel:
    """Target-only class ``cls`` fitted on the first ``L`` real rows of run ``seed``'s target
    pool (env units, normalizer fitted on those rows only), MLPs trained like the
    experiment's transition models."""
    from frugalrl.data.cache import exploration_triplets
    from frugalrl.models.recommend import target_only_specs
    from frugalrl.models.target_models import fit_predictor

    env = config.target_env
    rows = exploration_triplets(  # the rows of target_data's pool, in env units
        env,
        config.target_pool_size,
        derive_seed(seed, "target-train", env),
        episode_length=config.episode_length,
        use_cache=config.use_cache,
    )[:L]
    spec = target_only_specs(gaan_config(config).transition)[_MPC_SPEC[cls]]
    return fit_predictor(
        spec,
        rows,
        seed=derive_seed(seed, "mpc-model", cls, L),
        normalizer=config.normalization,
        task=env,
    )


def _run_mpc_unit(config: ControlConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    """One MPC unit: fit its model(s) from the run seed's data, then ``mpc_episodes`` real
    episodes of CEM MPC on each (starts seeded by the run seed alone, so every MPC arm of a
    seed faces the same starts)."""
    from frugalrl.control import MPCPolicy, run_episodes, summarize_episodes
    from frugalrl.models import task_for

    seed, name = unit.seed, str(unit.params["mpc"])
    labels = mpc_arms(config)[name]
    t0 = time.perf_counter()
    models: list[tuple[int, TargetModel]] = []
    if name in MPC_CLASSES:
        L = int(unit.params["L"])
        models.append((L, _class_model(config, name, L, seed)))
    else:
        tgt = target_data(config, seed, include_test=False)
        n = config.large_target if name == model_label(config.large_target) else config.small_target
        if name != "transfer":
            models.append(
                (n, _planning_model(config, tgt.pool[:n], tgt, derive_seed(seed, "model", n)))
            )
        else:
            t_n, t_env = _fit_model(config, tgt.pool[:n], tgt, derive_seed(seed, "model", n))
            t_env.close()
            for label, train in _transfer_sets(
                config, tgt, t_n, seed, control_groups(config)["transfer"], ctx.progress
            ):
                model = _planning_model(config, train, tgt, derive_seed(seed, "model", label))
                models.append((config.small_target, model))
    fit_seconds = time.perf_counter() - t0
    task = task_for(config.target_env, shaping=config.mpc_shaping)
    planner = config.planner()
    out: UnitResult = {
        "mpc_labels": labels,
        "mpc_model": name,
        "objective": task.objective,
        "real_transitions": [n for n, _ in models],
        "fit_seconds": fit_seconds,
    }
    for i, (label, (_, model)) in enumerate(zip(labels, models, strict=True)):
        t1 = time.perf_counter()
        policy = MPCPolicy(model, task, planner, seed=derive_seed(seed, "mpc-plan", label))
        env = make_env(config.target_env, max_episode_steps=config.eval_max_steps)
        try:
            batch = run_episodes(
                policy, env, config.mpc_episodes, seed=derive_seed(seed, "mpc-eval")
            )
        finally:
            env.close()
        summary = summarize_episodes(batch, can_terminate=True, seed=derive_seed(seed, "mpc-ci"))
        out[f"m{i}_steps"] = batch.steps
        out[f"m{i}_reached"] = batch.terminated
        out[f"m{i}_returns"] = batch.returns
        out[f"m{i}_return_ci_over_episodes"] = summary["mean_return_ci95"]
        out[f"m{i}_plan_seconds_median"] = float(np.median(batch.plan_seconds))
        out[f"m{i}_plan_seconds_p95"] = float(np.percentile(batch.plan_seconds, 95))
        out[f"m{i}_seconds"] = time.perf_counter() - t1
    return out


_METRICS = (
    "jumpstart",
    "ultimate_policy",
    "ultimate_baseline",
    "auc_policy",
    "auc_baseline",
    "transfer_efficiency",
    "ttt_policy",
    "ttt_baseline",
)


def _summary(
    values: Sequence[float | None],
) -> tuple[float | None, float | None, float | None, int]:
    """Mean over the runs where the value is defined, its bootstrap CI (n >= 2) and that n."""
    v = [float(x) for x in values if x is not None]
    if not v:
        return None, None, None, 0
    m, lo, hi = seed_ci(v)
    return m, lo, hi, len(v)


def _metric_pairs(config: ControlConfig) -> list[tuple[str, str]]:
    """(policy, baseline) pairs of the transfer metrics: every transfer model and ``T_5000``
    against ``T_300`` (same target data, no transfer), and every model policy against the policy
    trained in the real env."""
    small, big = model_label(config.small_target), model_label(config.large_target)
    transfer = control_groups(config)["transfer"]
    return [(p, small) for p in [*transfer, big]] + [(p, REAL) for p in [*transfer, big, small]]


def transfer_metric_rows(
    config: ControlConfig, curves: Mapping[str, Mapping[int, FloatArray]]
) -> dict[tuple[str, str], dict[str, Any]]:
    """Per (policy, baseline) pair, the §4.2.3 metrics of the real-env success curves
    (``curves[label][seed]``, points at iterations 0..n), computed per seed on pairs of runs with
    the same seed (same target data), then averaged over seeds with a 95 % bootstrap CI.
    Times to threshold and efficiencies average the seeds where they are defined."""
    from frugalrl.evaluation.transfer_metrics import TransferMetrics

    out: dict[tuple[str, str], dict[str, Any]] = {}
    for pol, base in _metric_pairs(config):
        seeds = sorted(set(curves.get(pol, {})) & set(curves.get(base, {})))
        per: list[TransferMetrics] = []
        for sd in seeds:
            yp, yb = curves[pol][sd], curves[base][sd]
            ok = np.isfinite(yp) & np.isfinite(yb)
            if ok.sum() < 2:
                continue
            x = np.arange(yp.size, dtype=np.float64)[ok]
            per.append(
                TransferMetrics.from_curves(
                    x,
                    yp[ok],
                    yb[ok],
                    threshold=config.success_threshold,
                    last=min(config.ultimate_last, int(ok.sum())),
                )
            )
        if not per:
            continue
        raw: dict[str, list[float | None]] = {
            "jumpstart": [m.jumpstart for m in per],
            "ultimate_policy": [m.ultimate_transfer for m in per],
            "ultimate_baseline": [m.ultimate_baseline for m in per],
            "auc_policy": [m.auc_transfer for m in per],
            "auc_baseline": [m.auc_baseline for m in per],
            "transfer_efficiency": [m.transfer_efficiency for m in per],
            "ttt_policy": [m.time_to_threshold_transfer for m in per],
            "ttt_baseline": [m.time_to_threshold_baseline for m in per],
        }
        row: dict[str, Any] = {"n_runs": len(per), "per_run": [m.to_dict() for m in per]}
        for name in _METRICS:
            m_, lo, hi, k = _summary(raw[name])
            row[name] = {"mean": m_, "ci": [lo, hi], "n_defined": k}
        out[(pol, base)] = row
    return out


def _seed_of(key: str, default: int) -> int:
    try:
        return int(key.rsplit("seed=", 1)[1])
    except (IndexError, ValueError):
        return default


@dataclass(frozen=True)
class ControlStats:
    """The real-env success rates (pooled over runs and episodes) that :func:`control_verdict`
    uses; ``None`` where a policy was not measured."""

    small_success: float | None
    """Policy trained in the small target-only model (``T_300``)."""
    large_success: float | None
    """Policy trained in the large target-only model (``T_5000``)."""
    transfer_success: tuple[float | None, ...]
    """Policies trained in the transfer models (``T_pend``, ``T_cp``, ``T_multi``)."""
    real_success: float | None
    """The reference: DDPG trained in the real env."""


def control_verdict(stats: ControlStats, config: ControlConfig) -> Verdict:
    """Whether Fig 4.7's claim (thesis §4.3.2.2) holds: ``T_300``'s policy fails in the real env
    while every transfer model's policy reaches the goal consistently, like ``T_5000``'s.

    Rule: with all of the small, large and transfer policies measured, reproduced iff the small
    model's success rate is below ``fail_below`` and every transfer model's is at least
    ``max(fail_below, large - like_within)``; otherwise (some policy missing) no verdict. A failed
    reference (the real-env policy's success below ``fail_below``) is no verdict either: a
    failing model policy then says nothing about its model.
    """
    reproduced: bool | None = None
    small_fails = mixed_like_big = False
    if (
        stats.small_success is not None
        and stats.large_success is not None
        and all(t is not None for t in stats.transfer_success)
    ):
        small_fails = stats.small_success < config.fail_below
        # "Reach the goal consistently, like T_5000": not failing, and close to T_5000.
        target = max(config.fail_below, stats.large_success - config.like_within)
        mixed_like_big = all(t is not None and t >= target for t in stats.transfer_success)
        reproduced = bool(small_fails and mixed_like_big)
        reason = (
            f"small model fails: {small_fails}; every transfer model like the large one: "
            f"{mixed_like_big}"
        )
    else:
        reason = "not every policy the claim compares was measured"
    reference_failed = stats.real_success is not None and stats.real_success < config.fail_below
    if reference_failed:
        reproduced = None
        reason = "the reference policy trained in the real env fails"
    return Verdict(
        reproduced=reproduced,
        reason=reason,
        checks={
            "small_target_fails": small_fails,
            "transfer_like_large": mixed_like_big,
            "reference_failed": reference_failed,
        },
    )


# --------------------------------------------------------------------------------------------
# the thesis's part (DDPG units): summarize, decide, render


@dataclass
class _DDPGRuns:
    """The DDPG unit results regrouped per policy label (lists over runs, in unit order)."""

    curves: dict[str, list[FloatArray]]
    """Fig 4.6's training curve of each run."""
    steps: dict[str, list[np.ndarray]]
    """Fig 4.7's steps to goal of each run's real episodes."""
    reached: dict[str, list[np.ndarray]]
    """Whether each of those episodes reached the goal."""
    success: dict[str, dict[int, FloatArray]]
    """Seed → the real-env success curve (iterations 0..n), where the unit recorded it."""
    returns: dict[str, dict[int, FloatArray]]
    """Seed → the real-env mean-return curve, where the unit recorded it."""
    thresholds: dict[str, list[float]]
    """The calibrated guard threshold of each run, where there is one."""


def _collect_runs(config: ControlConfig, results: Mapping[str, UnitResult]) -> _DDPGRuns:
    """The DDPG unit results regrouped per policy label."""
    order = [lab for labs in control_groups(config).values() for lab in labs]
    runs = _DDPGRuns(
        curves={lab: [] for lab in order},
        steps={lab: [] for lab in order},
        reached={lab: [] for lab in order},
        success={lab: {} for lab in order},
        returns={lab: {} for lab in order},
        thresholds={},
    )
    for j, (key, r) in enumerate(results.items()):
        for i, lab in enumerate(r["labels"]):
            if f"p{i}_eval_success" in r:  # absent in runs made before the real-env curves
                sd = _seed_of(key, j)
                runs.success[lab][sd] = np.asarray(r[f"p{i}_eval_success"], dtype=np.float64)
                runs.returns[lab][sd] = np.asarray(r[f"p{i}_eval_return"], dtype=np.float64)
            runs.curves[lab].append(np.asarray(r[f"p{i}_curve"], dtype=np.float64))
            runs.steps[lab].append(np.asarray(r[f"p{i}_steps"]))
            runs.reached[lab].append(np.asarray(r[f"p{i}_reached"], dtype=bool))
            if f"p{i}_guard_threshold" in r:
                runs.thresholds.setdefault(lab, []).append(float(r[f"p{i}_guard_threshold"]))
    return runs


def _training_bands(
    config: ControlConfig, runs: _DDPGRuns, labels: Sequence[str]
) -> dict[str, CurveStats]:
    """Fig 4.6: per policy, the training curve over runs (its finite points)."""
    iters = np.arange(1, config.ddpg_iterations + 1, dtype=np.float64)
    bands: dict[str, CurveStats] = {}
    for lab in labels:
        xs, ys = [], []
        for c in runs.curves[lab]:
            ok = np.isfinite(c)
            if ok.any():
                xs.append(iters[ok])
                ys.append(c[ok])
        if xs:
            try:
                bands[lab] = CurveStats.from_runs(xs, ys, allow_single=True)
            except FrugalError:  # the runs' finished-episode ranges do not overlap
                continue
    return bands


def _real_bands(
    runs: _DDPGRuns, labels: Sequence[str]
) -> tuple[dict[str, CurveStats], dict[str, CurveStats]]:
    """Per policy, the real-env success and mean-return curves over the runs whose curve is
    finite."""
    real_bands: dict[str, CurveStats] = {}
    return_bands: dict[str, CurveStats] = {}
    for lab in labels:
        for src, dst, bounds in (
            (runs.success, real_bands, (0.0, 1.0)),
            (runs.returns, return_bands, None),
        ):
            finite = [c for c in src[lab].values() if np.all(np.isfinite(c))]
            if finite:
                x0 = np.arange(finite[0].size, dtype=np.float64)
                dst[lab] = CurveStats.from_runs(
                    [x0] * len(finite), finite, allow_single=True, bounds=bounds
                )
    return real_bands, return_bands


def _policy_stats(runs: _DDPGRuns, labels: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Fig 4.7's numbers per policy: success rate and median steps, pooled and per run."""
    stats: dict[str, dict[str, Any]] = {}
    for lab in labels:
        reached = np.concatenate(runs.reached[lab])
        steps = np.concatenate(runs.steps[lab])
        per_run = [float(np.mean(r)) for r in runs.reached[lab]]
        _, sr_lo, sr_hi = seed_ci(per_run)
        med_runs = [float(np.median(s)) for s in runs.steps[lab]]
        ms_m, ms_lo, ms_hi = seed_ci(med_runs)
        stats[lab] = {
            "success_rate": float(np.mean(reached)),
            "success_rate_ci": [sr_lo, sr_hi],
            "median_steps_mean_over_runs": ms_m,
            "median_steps_ci": [ms_lo, ms_hi],
            "success_rate_per_run": per_run,
            "median_steps": float(np.median(steps)),
            "median_steps_per_run": [float(np.median(s)) for s in runs.steps[lab]],
            "median_success_steps": float(np.median(steps[reached])) if reached.any() else None,
            "episodes": int(steps.size),
            "failures": int(steps.size - reached.sum()),
        }
        if lab in runs.thresholds:
            stats[lab]["guard_threshold_per_run"] = runs.thresholds[lab]
    return stats


@dataclass(frozen=True)
class DDPGSummary:
    """What :func:`summarize_ddpg` computes from the DDPG units: the statistics the verdict and
    the rendering of the thesis's part use."""

    labels: list[str]
    """The policies (model labels) with results, in :func:`control_groups` order."""
    small_label: str
    """The small target-only model's label (``T_300``)."""
    large_label: str
    """The large target-only model's label (``T_5000``)."""
    transfer_labels: list[str]
    """The transfer models' labels."""
    all_measured: bool
    """Whether the small, the large and every transfer model's policy have results."""
    n_runs: int
    """The fewest runs of any policy with results."""
    policies: dict[str, dict[str, Any]]
    """Policy → its real-env success rate and steps to goal (pooled, per run, with CIs), as
    written to ``results.json``."""
    pooled_steps: Mapping[str, np.ndarray]
    """Policy → steps to goal of all its real episodes (failures kept as the step limit)."""
    guard_threshold_medians: Mapping[str, float]
    """Policy → the median over runs of its calibrated guard threshold (policies with one)."""
    training_bands: Mapping[str, CurveStats]
    """Fig 4.6: policy → the training curve over runs."""
    success_bands: Mapping[str, CurveStats]
    """Policy → the real-env success rate per DDPG iteration over runs."""
    return_bands: Mapping[str, CurveStats]
    """Policy → the real-env mean return per DDPG iteration over runs."""
    transfer_metrics: Mapping[tuple[str, str], dict[str, Any]]
    """(policy, baseline) → the §4.2.3 metrics (:func:`transfer_metric_rows`)."""

    def verdict_stats(self) -> ControlStats:
        """The numbers :func:`control_verdict` decides on."""

        def rate(lab: str) -> float | None:
            return self.policies[lab]["success_rate"] if lab in self.policies else None

        return ControlStats(
            small_success=rate(self.small_label),
            large_success=rate(self.large_label),
            transfer_success=tuple(rate(t) for t in self.transfer_labels),
            real_success=rate(REAL),
        )

    def metrics_vs_small(self) -> list[tuple[str, dict[str, Any]]]:
        """(policy, metrics) of the §4.2.3 pairs whose baseline is the small model."""
        return [(p, row) for (p, b), row in self.transfer_metrics.items() if b == self.small_label]


def summarize_ddpg(config: ControlConfig, results: Mapping[str, UnitResult]) -> DDPGSummary:
    """Figs 4.6-4.7's statistics and the §4.2.3 metrics of the DDPG units."""
    runs = _collect_runs(config, results)
    order = [lab for labs in control_groups(config).values() for lab in labs]
    labels = [lab for lab in order if runs.steps[lab]]
    policies = _policy_stats(runs, labels)
    small, big = model_label(config.small_target), model_label(config.large_target)
    transfer = control_groups(config)["transfer"]
    real_bands, return_bands = _real_bands(runs, labels)
    return DDPGSummary(
        labels=labels,
        small_label=small,
        large_label=big,
        transfer_labels=transfer,
        all_measured=small in policies and big in policies and all(t in policies for t in transfer),
        n_runs=min(len(v) for v in runs.steps.values() if v),
        policies=policies,
        pooled_steps={lab: np.concatenate(runs.steps[lab]) for lab in labels},
        guard_threshold_medians={
            lab: float(np.median(v)) for lab, v in runs.thresholds.items() if v
        },
        training_bands=_training_bands(config, runs, labels),
        success_bands=real_bands,
        return_bands=return_bands,
        transfer_metrics=transfer_metric_rows(config, runs.success),
    )


def decide_ddpg(config: ControlConfig, summary: DDPGSummary) -> Verdict:
    """:func:`control_verdict` on the summary's success rates."""
    return control_verdict(summary.verdict_stats(), config)


_DDPG_MEASURED = (
    "over {n_runs} run(s) × {episodes} real episodes (max {max_steps} steps; [95% bootstrap CI "
    "over runs]): {policies}."
)
"""The DDPG policies' measured prose; :func:`render_ddpg` fills it and appends the sentences
below that apply."""
_DDPG_POLICY = "{label}: success {success:.0%}{success_ci}, median steps {steps:.0f}{steps_ci}"
"""One policy in :data:`_DDPG_MEASURED`."""
_ENSEMBLE = " Models are {size}-member bootstrap ensembles; guard penalty {penalty}, {truncation}"
"""With ensembles: how the model environments guard against disagreement."""
_TRUNCATION_CALIBRATED = (
    "truncation above the {quantile} quantile of each model's disagreement on its own training "
    "rows (calibrated thresholds: {thresholds}, median over runs)."
)
_TRUNCATION_FIXED = "truncation above disagreement {max_disagreement}."
"""The two truncations of :data:`_ENSEMBLE`: a calibrated threshold or a fixed one."""
_CLAIM = (
    " {small} fails (success < {fail_below:.0%}): {small_fails}; every transfer model succeeds "
    "in at least {fail_below:.0%} and within {like_within:.0%} of {large}'s success rate: "
    "{like_large}."
)
"""The claim's two checks, when every policy it compares was measured."""
_CURVES = (
    " Real-env success curves ({episodes} episodes per iteration 0..{iterations}; §4.2.3 metrics "
    "vs {small}, mean over runs): {pairs}."
)
"""The §4.2.3 metrics against the small model, when there are any."""
_CURVE_PAIR = (
    "{policy}: jumpstart {jumpstart}, AUC {auc_policy} vs {auc_baseline}, efficiency "
    "{efficiency}, iterations to {threshold:.0%} {ttt}"
)
"""One policy in :data:`_CURVES`."""
_NO_VERDICT = (
    " No verdict: the reference policy trained in the real env also fails (success "
    "{real_success:.0%} < {fail_below:.0%}), so a failing model policy says nothing about its "
    "model; train longer (e.g. more ddpg_iterations)."
)
"""When the reference failed."""
_DDPG_NOTES = (
    "Failures are kept as the step limit (not dropped); median steps count them, "
    "median_success_steps does not. DDPG is stable-baselines3 with the Table 4.3 preset and "
    "RLlib 2.2.0 defaults elsewhere (frugalrl.rl.ddpg). tl_metrics: thesis §4.2.3 metrics "
    "of the real-env success curves (x = DDPG iteration, 0 = untrained actor; time to "
    "threshold = first iteration with success >= {threshold:.0%}, averaged "
    "over the runs that reach it; efficiency (4.28) over runs with a non-zero baseline area)."
)
"""The thesis part's notes (after the settings caveat, if any)."""


def _ci(pair: Sequence[float | None], fmt: str) -> str:
    lo, hi = pair
    return "" if lo is None or hi is None else f" [{lo:{fmt}}, {hi:{fmt}}]"


def _metric(row: Mapping[str, Any], name: str, fmt: str) -> str:
    m = row[name]["mean"]
    return "n/a" if m is None else f"{m:{fmt}}"


def _ttt(row: Mapping[str, Any]) -> str:
    d = row["ttt_policy"]
    if d["mean"] is None:
        return "never"
    return f"{d['mean']:.1f} ({d['n_defined']}/{row['n_runs']} runs)"


def _ensemble_sentence(config: ControlConfig, summary: DDPGSummary) -> str:
    """The guard of the ensemble models (empty without ensembles)."""
    if config.ensemble_size <= 1:
        return ""
    if config.guard_quantile is not None:
        truncation = _TRUNCATION_CALIBRATED.format(
            quantile=config.guard_quantile,
            thresholds=", ".join(
                f"{lab} {m:.3g}" for lab, m in summary.guard_threshold_medians.items()
            ),
        )
    else:
        truncation = _TRUNCATION_FIXED.format(max_disagreement=config.guard_max_disagreement)
    return _ENSEMBLE.format(
        size=config.ensemble_size, penalty=config.guard_penalty, truncation=truncation
    )


def _ddpg_measured(config: ControlConfig, summary: DDPGSummary, verdict: Verdict) -> str:
    """The DDPG policies' measured prose: Fig 4.7's numbers, then the sentences that apply."""
    stats = summary.policies
    measured = _DDPG_MEASURED.format(
        n_runs=summary.n_runs,
        episodes=config.eval_episodes,
        max_steps=config.eval_max_steps,
        policies="; ".join(
            _DDPG_POLICY.format(
                label=lab,
                success=stats[lab]["success_rate"],
                success_ci=_ci(stats[lab]["success_rate_ci"], ".0%"),
                steps=stats[lab]["median_steps"],
                steps_ci=_ci(stats[lab]["median_steps_ci"], ".0f"),
            )
            for lab in summary.labels
        ),
    )
    measured += _ensemble_sentence(config, summary)
    if summary.all_measured:
        measured += _CLAIM.format(
            small=summary.small_label,
            fail_below=config.fail_below,
            small_fails=verdict.checks["small_target_fails"],
            like_within=config.like_within,
            large=summary.large_label,
            like_large=verdict.checks["transfer_like_large"],
        )
    vs_small = summary.metrics_vs_small()
    if vs_small:
        measured += _CURVES.format(
            episodes=config.curve_eval_episodes,
            iterations=config.ddpg_iterations,
            small=summary.small_label,
            pairs="; ".join(
                _CURVE_PAIR.format(
                    policy=p,
                    jumpstart=_metric(row, "jumpstart", "+.2f"),
                    auc_policy=_metric(row, "auc_policy", ".2f"),
                    auc_baseline=_metric(row, "auc_baseline", ".2f"),
                    efficiency=_metric(row, "transfer_efficiency", "+.2f"),
                    threshold=config.success_threshold,
                    ttt=_ttt(row),
                )
                for p, row in vs_small
            ),
        )
    if verdict.checks["reference_failed"]:
        measured += _NO_VERDICT.format(
            real_success=stats[REAL]["success_rate"], fail_below=config.fail_below
        )
    return measured


def _ddpg_figures(config: ControlConfig, summary: DDPGSummary) -> dict[str, Any]:
    """Fig 4.6 (training curves), the real-env curves and Fig 4.7 (time to goal)."""
    figures: dict[str, Any] = {}
    if summary.training_bands:
        figures["training_curves"] = band_figure(
            [
                (
                    "Fig 4.6: DDPG training",
                    dict(summary.training_bands),
                    "training iteration",
                    "episode mean reward",
                )
            ]
        )
    if summary.success_bands:
        figures["real_success_curves"] = band_figure(
            [
                (
                    "real-env success rate per DDPG iteration",
                    dict(summary.success_bands),
                    "DDPG iteration",
                    "success rate",
                ),
                (
                    "real-env mean return per DDPG iteration",
                    dict(summary.return_bands),
                    "DDPG iteration",
                    "mean return",
                ),
            ],
            suptitle=f"{config.curve_eval_episodes} real episodes per point (max "
            f"{config.eval_max_steps} steps); iteration 0 = untrained actor",
        )
        figures["real_success_curves"].axes[0].set_ylim(-0.03, 1.03)
    figures["time_to_goal"] = box_figure(
        dict(summary.pooled_steps),
        ylabel="steps to goal",
        title=f"Fig 4.7: {config.eval_episodes} real episodes per policy, "
        f"max {config.eval_max_steps} steps (failures = {config.eval_max_steps})",
        log=False,
        reference={"not reached": float(config.eval_max_steps)},
    )
    return figures


_TL_HEADER = (
    "policy",
    "baseline",
    "runs",
    *(f"{name}{suf}" for name in _METRICS for suf in ("", "_lo", "_hi")),
    "efficiency_runs_defined",
    "ttt_policy_runs_reached",
    "ttt_baseline_runs_reached",
)
"""Columns of the ``tl_metrics`` table."""


def _ddpg_tables(summary: DDPGSummary) -> dict[str, tuple[Sequence[str], Sequence[Any]]]:
    """The ``time_to_goal``, ``training_curves`` and (with real-env curves) ``tl_metrics``
    tables."""
    rows = [
        (
            lab,
            s["success_rate"],
            s["median_steps"],
            s["median_success_steps"],
            s["failures"],
            s["episodes"],
        )
        for lab, s in summary.policies.items()
    ]
    curve_rows = [
        (lab, int(x), float(m), float(lo), float(hi))
        for lab, c in summary.training_bands.items()
        for x, m, lo, hi in zip(c.x, c.mean, c.lo, c.hi, strict=True)
    ]
    tl_rows = [
        (
            p,
            b,
            row["n_runs"],
            *(
                v
                for name in _METRICS
                for v in (row[name]["mean"], row[name]["ci"][0], row[name]["ci"][1])
            ),
            row["transfer_efficiency"]["n_defined"],
            row["ttt_policy"]["n_defined"],
            row["ttt_baseline"]["n_defined"],
        )
        for (p, b), row in summary.transfer_metrics.items()
    ]
    time_header = (
        "policy",
        "success_rate",
        "median_steps",
        "median_success_steps",
        "failures",
        "episodes",
    )
    return {
        "time_to_goal": (time_header, rows),
        "training_curves": (("policy", "iteration", "mean", "lo", "hi"), curve_rows),
        **({"tl_metrics": (_TL_HEADER, tl_rows)} if tl_rows else {}),
    }


def _ddpg_key_numbers(config: ControlConfig, summary: DDPGSummary) -> dict[str, Any]:
    """Success rate and median steps per policy, the §4.2.3 metrics against the small model."""
    key_numbers: dict[str, Any] = {}
    for lab in summary.labels:
        key_numbers[f"{lab} success rate"] = summary.policies[lab]["success_rate"]
        key_numbers[f"{lab} median steps"] = summary.policies[lab]["median_steps"]
    small = summary.small_label
    threshold = f"{config.success_threshold:.0%}"
    for p, row in summary.metrics_vs_small():
        key_numbers[f"{p} real-env success AUC"] = row["auc_policy"]["mean"]
        key_numbers[f"{small} real-env success AUC"] = row["auc_baseline"]["mean"]
        key_numbers[f"{p} vs {small} jumpstart"] = row["jumpstart"]["mean"]
        key_numbers[f"{p} vs {small} transfer efficiency"] = row["transfer_efficiency"]["mean"]
        key_numbers[f"{p} iterations to {threshold}"] = row["ttt_policy"]["mean"]
    return key_numbers


def _ddpg_results(config: ControlConfig, summary: DDPGSummary, verdict: Verdict) -> dict[str, Any]:
    """The thesis part's ``results.json`` entries."""
    return {
        "policies": summary.policies,
        "training_curves": {lab: c.to_dict() for lab, c in summary.training_bands.items()},
        "real_curves": {
            "x_iterations": list(range(config.ddpg_iterations + 1)),
            "samples_per_iteration": config.ddpg_steps_per_iteration,
            "episodes_per_point": config.curve_eval_episodes,
            "success": {lab: c.to_dict() for lab, c in summary.success_bands.items()},
            "mean_return": {lab: c.to_dict() for lab, c in summary.return_bands.items()},
        },
        "transfer_metrics": {
            "curve": "real-env success rate, x in DDPG iterations",
            "success_threshold": config.success_threshold,
            "ultimate_last": config.ultimate_last,
            "pairs": [
                {"policy": p, "baseline": b, **row}
                for (p, b), row in summary.transfer_metrics.items()
            ],
        },
        "claims": {
            "small_target_fails": verdict.checks["small_target_fails"],
            "transfer_like_large": verdict.checks["transfer_like_large"],
            "reference_failed": bool(verdict.checks["reference_failed"]),
        },
    }


def render_ddpg(config: ControlConfig, summary: DDPGSummary, verdict: Verdict) -> Outcome:
    """The thesis's part: Figs 4.6-4.7, the real-env curves, the §4.2.3 metrics, their tables,
    key numbers, the measured prose and the notes."""
    notes = _DDPG_NOTES.format(threshold=config.success_threshold)
    caveat = settings_note(config)
    return Outcome(
        results=_ddpg_results(config, summary, verdict),
        measured=_ddpg_measured(config, summary, verdict),
        figures=_ddpg_figures(config, summary),
        tables=_ddpg_tables(summary),
        key_numbers=_ddpg_key_numbers(config, summary),
        reproduced=verdict.reproduced,
        notes=caveat + " " + notes if caveat else notes,
    )


# --------------------------------------------------------------------------------------------
# the MPC arms and the fewest-real-transitions line (issue 16 item 4)


@dataclass(frozen=True)
class ArmResult:
    """One row of the per-arm table: a controller, the real transitions it used, its real
    success."""

    arm: str
    """Label, e.g. ``"MPC on linear"``, ``"DDPG in T_300"``, ``"DDPG in real env"``."""
    real_transitions: int
    """Real (target) transitions the controller used: the model's real rows ``L`` (model-based
    arms; synthetic source rows are not real target transitions), or the real-env DDPG steps."""
    success_rate: float
    """Real-env success rate, pooled over runs × episodes."""


def fewest_real_transitions_arm(
    rows: Sequence[ArmResult], level: float = REACH_SUCCESS
) -> ArmResult | None:
    """The arm reaching real success ≥ ``level`` (default control-budget's 90 %) with the
    fewest real transitions; ties: the higher success rate, then the label in alphabetical
    order. None if no arm reaches it."""
    hits = [r for r in rows if r.success_rate >= level]
    if not hits:
        return None
    return min(hits, key=lambda r: (int(r.real_transitions), -float(r.success_rate), r.arm))


def _fewest_line(best: ArmResult | None, level: float) -> str:
    if best is None:
        return f"Fewest real transitions to ≥ {level:.0%} real success: no arm reaches it."
    return (
        f"Fewest real transitions to ≥ {level:.0%} real success: {best.arm} from "
        f"{best.real_transitions} real transitions ({best.success_rate:.0%})."
    )


def _ddpg_arm_rows(
    config: ControlConfig,
    policies: Mapping[str, Mapping[str, Any]],
    results: Mapping[str, UnitResult],
) -> list[dict[str, Any]]:
    """Per-arm rows of the DDPG policies: in a model (its real rows ``L``) and in the real env
    (all its training steps; and, from its real-env curve, the first iteration whose success
    averaged over runs reaches :data:`REACH_SUCCESS`)."""
    small, big = model_label(config.small_target), model_label(config.large_target)
    sizes = {small: config.small_target, big: config.large_target}
    sizes.update({t: config.small_target for t in control_groups(config)["transfer"]})
    rows: list[dict[str, Any]] = []
    for lab, st in policies.items():
        real = lab == REAL
        rows.append(
            {
                "arm": "DDPG in real env" if real else f"DDPG in {lab}",
                "method": "DDPG in real env" if real else "DDPG in model",
                "model": lab,
                "real_transitions": (
                    config.ddpg_iterations * config.ddpg_steps_per_iteration
                    if real
                    else sizes.get(lab, config.small_target)
                ),
                "success_rate": st["success_rate"],
                "success_rate_ci": st["success_rate_ci"],
                "runs": len(st["success_rate_per_run"]),
                "episodes": st["episodes"],
                "median_steps": st["median_steps"],
                "median_steps_to_goal": st["median_success_steps"],
                "mean_return": None,
                "mean_return_ci": [None, None],
                "plan_ms_per_step": None,
                "objective": "the task's reward (DDPG)",
            }
        )
    curves = [
        np.asarray(r[f"p{i}_eval_success"], dtype=np.float64)
        for r in results.values()
        for i, lab in enumerate(r["labels"])
        if lab == REAL and f"p{i}_eval_success" in r
    ]
    curves = [c for c in curves if np.all(np.isfinite(c))]
    if curves and len({c.size for c in curves}) == 1:
        mean = np.mean(curves, axis=0)
        hit = np.flatnonzero(mean >= REACH_SUCCESS)
        if hit.size:
            k = int(hit[0])
            rows.append(
                {
                    "arm": f"DDPG in real env, iteration {k}",
                    "method": "DDPG in real env",
                    "model": REAL,
                    "real_transitions": k * config.ddpg_steps_per_iteration,
                    "success_rate": float(mean[k]),
                    "success_rate_ci": list(seed_ci([c[k] for c in curves])[1:]),
                    "runs": len(curves),
                    "episodes": len(curves) * config.curve_eval_episodes,
                    "median_steps": None,
                    "median_steps_to_goal": None,
                    "mean_return": None,
                    "mean_return_ci": [None, None],
                    "plan_ms_per_step": None,
                    "objective": "the task's reward (DDPG)",
                }
            )
    return rows


def _mpc_arm_rows(
    config: ControlConfig, results: Mapping[str, UnitResult]
) -> tuple[list[dict[str, Any]], str | None]:
    """Per-arm rows of the MPC units (one per arm and ``L``, pooled over seeds) and the
    planning objective."""
    groups: dict[tuple[str, int], list[tuple[UnitResult, int]]] = {}
    model_of: dict[str, str] = {}
    objective = None
    for r in results.values():
        objective = str(r["objective"])
        for i, (lab, n) in enumerate(zip(r["mpc_labels"], r["real_transitions"], strict=True)):
            groups.setdefault((str(lab), int(n)), []).append((r, i))
            model_of[str(lab)] = str(lab).removeprefix("MPC on ")
    order = [lab for labs in mpc_arms(config).values() for lab in labs]
    rank = {lab: j for j, lab in enumerate(order)}
    rows: list[dict[str, Any]] = []
    for lab, n in sorted(groups, key=lambda k: (rank.get(k[0], len(rank)), k[0], k[1])):
        runs = groups[(lab, n)]
        reached = [np.asarray(r[f"m{i}_reached"], dtype=bool) for r, i in runs]
        steps = np.concatenate([np.asarray(r[f"m{i}_steps"]) for r, i in runs])
        returns = [np.asarray(r[f"m{i}_returns"], dtype=np.float64) for r, i in runs]
        hit = np.concatenate(reached)
        _, sr_lo, sr_hi = seed_ci([float(np.mean(x)) for x in reached])
        _, ret_lo, ret_hi = seed_ci([float(np.mean(x)) for x in returns])
        plan = [float(r[f"m{i}_plan_seconds_median"]) for r, i in runs]
        rows.append(
            {
                "arm": lab,
                "method": "MPC",
                "model": model_of[lab],
                "real_transitions": n,
                "success_rate": float(np.mean(hit)),
                "success_rate_ci": [sr_lo, sr_hi],
                "runs": len(runs),
                "episodes": int(hit.size),
                "median_steps": float(np.median(steps)),
                "median_steps_to_goal": float(np.median(steps[hit])) if hit.any() else None,
                "mean_return": float(np.mean(np.concatenate(returns))),
                "mean_return_ci": [ret_lo, ret_hi],
                "plan_ms_per_step": 1e3 * float(np.median(plan)),
                "objective": objective,
            }
        )
    return rows, objective


def _arms_figure(rows: Sequence[Mapping[str, Any]], level: float) -> Any:
    """Real success against real transitions (log x) of every arm in the per-arm table: MPC
    arms as circles (a line across ``L``), DDPG arms as squares; bars: 95 % CI over runs."""
    fig, (ax,) = new_figure(width=6.5, height=4.6)
    by_arm: dict[str, list[Mapping[str, Any]]] = {}
    for r in rows:
        by_arm.setdefault(str(r["arm"]), []).append(r)
    import matplotlib

    cmap = matplotlib.colormaps["tab20"]
    colors = [cmap(k) for k in range(cmap.N)]
    for j, (arm, rs) in enumerate(by_arm.items()):
        rs = sorted(rs, key=lambda r: int(r["real_transitions"]))
        x = np.asarray([r["real_transitions"] for r in rs], dtype=np.float64)
        y = np.asarray([r["success_rate"] for r in rs], dtype=np.float64)
        lo = np.asarray(
            [
                y_ if r["success_rate_ci"][0] is None else r["success_rate_ci"][0]
                for r, y_ in zip(rs, y, strict=True)
            ]
        )
        hi = np.asarray(
            [
                y_ if r["success_rate_ci"][1] is None else r["success_rate_ci"][1]
                for r, y_ in zip(rs, y, strict=True)
            ]
        )
        mpc = rs[0]["method"] == "MPC"
        ax.errorbar(
            x,
            y,
            yerr=np.stack([y - lo, hi - y]),
            marker="o" if mpc else "s",
            ls="-" if mpc and x.size > 1 else "none",
            ms=4,
            lw=1,
            capsize=2,
            color=colors[j % len(colors)],
            label=arm,
        )
    ax.axhline(level, color="grey", ls=":", lw=1, label=f"{level:.0%} real success")
    ax.set_xscale("log")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("real transitions used (model rows L; real-env DDPG: training steps)")
    ax.set_ylabel("real success")
    ax.set_title("tl-control: real success per real transition, MPC and DDPG arms")
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


_ARM_COLUMNS = (
    "arm",
    "method",
    "model",
    "real_transitions",
    "success_rate",
    "success_rate_ci",
    "runs",
    "episodes",
    "median_steps",
    "median_steps_to_goal",
    "mean_return",
    "mean_return_ci",
    "plan_ms_per_step",
    "objective",
)


def _arms_header() -> list[str]:
    """The ``arms`` table's columns: :data:`_ARM_COLUMNS` with each CI split into lo and hi."""
    return [
        h
        for c in _ARM_COLUMNS
        for h in (
            (f"{c.removesuffix('_ci')}_lo", f"{c.removesuffix('_ci')}_hi")
            if c.endswith("_ci")
            else (c,)
        )
    ]


@dataclass(frozen=True)
class ControlSummary:
    """What :func:`summarize` computes from all units: the thesis's DDPG part and the per-arm
    table of every DDPG and MPC arm."""

    ddpg: DDPGSummary | None
    """The thesis's part (:func:`summarize_ddpg`); None without DDPG units."""
    arm_rows: list[dict[str, Any]]
    """The per-arm table: the DDPG arms (:func:`_ddpg_arm_rows`), then the MPC arms."""
    mpc_rows: list[dict[str, Any]]
    """The MPC arms' rows (:func:`_mpc_arm_rows`; one per arm and ``L``, pooled over seeds)."""
    mpc_runs: int | None
    """The fewest runs of any MPC row (None: no MPC rows)."""
    objective: str | None
    """The MPC arms' planning objective (None: no MPC units)."""
    fewest: ArmResult | None
    """The arm reaching :data:`REACH_SUCCESS` real success with the fewest real transitions
    (:func:`fewest_real_transitions_arm`); None if none does."""

    def verdict_stats(self) -> ControlStats:
        """The numbers :func:`control_verdict` decides on (none measured without DDPG units)."""
        if self.ddpg is None:
            return ControlStats(
                small_success=None, large_success=None, transfer_success=(), real_success=None
            )
        return self.ddpg.verdict_stats()


def summarize(config: ControlConfig, results: Mapping[str, UnitResult]) -> ControlSummary:
    """The DDPG units' statistics (:func:`summarize_ddpg`), the per-arm rows of the DDPG and
    MPC arms and the arm with the fewest real transitions to ≥ 90 % real success."""
    ddpg = {k: r for k, r in results.items() if "mpc_labels" not in r}
    mpc = {k: r for k, r in results.items() if "mpc_labels" in r}
    ddpg_summary = summarize_ddpg(config, ddpg) if ddpg else None
    rows = _ddpg_arm_rows(config, ddpg_summary.policies if ddpg_summary else {}, ddpg)
    mpc_rows, objective = _mpc_arm_rows(config, mpc)
    rows += mpc_rows
    return ControlSummary(
        ddpg=ddpg_summary,
        arm_rows=rows,
        mpc_rows=mpc_rows,
        mpc_runs=min(r["runs"] for r in mpc_rows) if mpc_rows else None,
        objective=objective,
        fewest=fewest_real_transitions_arm(
            [
                ArmResult(r["arm"], int(r["real_transitions"]), float(r["success_rate"]))
                for r in rows
            ]
        ),
    )


def decide(config: ControlConfig, summary: ControlSummary) -> Verdict:
    """:func:`control_verdict` on the DDPG part's success rates (no verdict without it)."""
    return control_verdict(summary.verdict_stats(), config)


_MPC_MEASURED = (
    " MPC arms (CEM, horizon {horizon}, {samples} samples × {iterations} iterations; {runs} "
    "run(s) × {episodes} real episodes of at most {max_steps} steps; real success [95% "
    "bootstrap CI over runs]): {arms}."
)
"""The MPC arms' measured prose, after the DDPG policies'."""
_MPC_ARM = "{arm} (L = {L}): {success:.0%}{ci}"
"""One MPC arm and ``L`` in :data:`_MPC_MEASURED`."""
_MPC_NOTES = (
    " MPC arms (issue 16 item 4, not in the thesis): CEM model-predictive control "
    "(frugalrl.control.MPCPolicy) with control-budget's planner on the objective "
    "`{objective}`, on the real env, {episodes} episodes per run from starts "
    "seeded by the run seed (the same for every MPC arm of a run); failures count as "
    "{max_steps} steps in median_steps. Target-only classes are fitted on the "
    "first L rows of the run's target pool (their normalizer too); the MPC arms on "
    "{small}, {large} and the "
    "transfer models plan on the networks DDPG trains in (the pool's normalizer, as "
    "there). The §4.2.3 curve metrics need a learning curve and do not apply to MPC (no "
    "training iterations); its arms report success, steps to goal and return."
)
"""Appended to the notes when there are MPC arms."""


def _mpc_measured(config: ControlConfig, summary: ControlSummary) -> str:
    """The MPC arms' real success per arm and ``L``."""
    return _MPC_MEASURED.format(
        horizon=config.mpc_horizon,
        samples=config.mpc_samples,
        iterations=config.mpc_iterations,
        runs=summary.mpc_runs,
        episodes=config.mpc_episodes,
        max_steps=config.eval_max_steps,
        arms="; ".join(
            _MPC_ARM.format(
                arm=r["arm"],
                L=r["real_transitions"],
                success=r["success_rate"],
                ci=_ci(r["success_rate_ci"], ".0%"),
            )
            for r in summary.mpc_rows
        ),
    )


def _arms_results(config: ControlConfig, summary: ControlSummary) -> dict[str, Any]:
    """``results["arms"]``: the fewest-transitions arm, the planner and the per-arm table."""
    best = summary.fewest
    return {
        "reach_success": REACH_SUCCESS,
        "fewest_real_transitions": (
            None
            if best is None
            else {
                "arm": best.arm,
                "real_transitions": best.real_transitions,
                "success_rate": best.success_rate,
            }
        ),
        "objective": summary.objective,
        "planner": {
            "planner": "cem",
            "horizon": config.mpc_horizon,
            "samples": config.mpc_samples,
            "iterations": config.mpc_iterations,
            "shaping": config.mpc_shaping,
        },
        "table": [
            {
                **{k: v for k, v in r.items() if k != "plan_ms_per_step"},
                "planning_seconds_per_step": (
                    None if r["plan_ms_per_step"] is None else r["plan_ms_per_step"] / 1e3
                ),
            }
            for r in summary.arm_rows
        ],
    }


def render(config: ControlConfig, summary: ControlSummary, verdict: Verdict) -> Outcome:
    """The thesis's part (:func:`render_ddpg`) plus the MPC arms, the per-arm table and, first
    in the measured text, the arm that reaches ≥ 90 % real success with the fewest real
    transitions."""
    base = (
        render_ddpg(config, summary.ddpg, verdict)
        if summary.ddpg is not None
        else Outcome(results={}, measured="")
    )
    measured = _fewest_line(summary.fewest, REACH_SUCCESS)
    if base.measured:
        measured += " DDPG policies " + base.measured
    notes = base.notes
    key_numbers = dict(base.key_numbers)
    tables = dict(base.tables)
    figures = dict(base.figures)
    if summary.arm_rows:
        tables["arms"] = (
            _arms_header(),
            [
                tuple(
                    v for c in _ARM_COLUMNS for v in (tuple(r[c]) if c.endswith("_ci") else (r[c],))
                )
                for r in summary.arm_rows
            ],
        )
    if summary.mpc_rows:
        measured += _mpc_measured(config, summary)
        for r in summary.mpc_rows:
            key_numbers[f"{r['arm']} L={r['real_transitions']} real success"] = r["success_rate"]
        notes += _MPC_NOTES.format(
            objective=summary.objective,
            episodes=config.mpc_episodes,
            max_steps=config.eval_max_steps,
            small=model_label(config.small_target),
            large=model_label(config.large_target),
        )
        notes = notes.lstrip()
        figures["arms"] = _arms_figure(summary.arm_rows, REACH_SUCCESS)
    best = summary.fewest
    key_numbers["fewest real transitions to 90 % real success"] = (
        None if best is None else [best.arm, best.real_transitions]
    )
    return Outcome(
        results={**base.results, "arms": _arms_results(config, summary)},
        measured=measured,
        figures=figures,
        tables=tables,
        key_numbers=key_numbers,
        reproduced=verdict.reproduced,
        notes=notes,
    )


register(
    Experiment(
        name="tl-control",
        title="Transfer: DDPG trained in learned Mountain Car models",
        thesis_ref="Figs 4.6-4.7",
        claim="DDPG trained in T_300 (300 target triplets, no transfer) does not learn to reach "
        "the goal, while the policies trained in T_pend_300^5000, T_cp_300^5000 and "
        "T_multi_300^10000 reach it consistently, like the policy trained in T_5000.",
        config_cls=ControlConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "test_size": 1000,
            "transition_epochs": 3,
            "disc_pretrain_epochs": 2,
            "disc_adversarial_epochs": 1,
            "autoencoder_epochs": 1,
            "adversarial_iterations": 2,
            "ddpg_iterations": 2,
            "ddpg_steps_per_iteration": 200,
            "ddpg_learning_starts": 100,
            "ddpg_gradient_steps": 1,
            "train_episode_steps": 100,
            "eval_episodes": 20,
            "curve_eval_episodes": 5,
            "mpc_real_sizes": (20,),
            "mpc_episodes": 1,
            "mpc_samples": 20,
            "mpc_iterations": 1,
        },
        default_seeds=5,
        quick_seeds=1,
    )
)
