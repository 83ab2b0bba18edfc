"""``irl-sample-efficiency``: the IRL reward and discount against the real reward with longer
horizons, REINFORCE on the scalar LQG (thesis §3.4.3.1, Fig 3.3; SPEC §7).

Per run (seed), one unit per setting:

- ``irl``: solve (3.55) at x̄ = 0 (N = 200, c = 0.01, M = ∞; Fig 3.1's grid, then the outer loop
  3.57) from this unit's seeded ``D_LSTD``/``D_IRL``, giving ``(γ*, θ*)`` (γ* = 0, θ* = (0, 1),
  i.e. ``r = Q^{π^E}``, in every seed measured); then REINFORCE with horizon H = 1 on
  ``r_θ* = φᵀθ*`` with discount γ*;
- ``real_H{h}``: REINFORCE on the real reward ``-s² - a²`` with γ^E = 0.9 and horizon
  h ∈ {2, 6, 10}.

Each REINFORCE run starts at η = 0 and uses 20 fixed initial states U[-1, 1] (one trajectory each
per update, "we randomly select 20 initial states"); the curve records the learned gain and the
mean policy's discounted return under the real reward. Reported: the samples from which the gain
stays within 5 % of the expert's (-0.588), per run, with CIs, and the sample ratios real-H / IRL.
A short horizon biases REINFORCE on the real reward: its objective ``J_H(η)`` peaks away from the
expert's gain (:func:`~frugalrl.experiments.irl_common.scalar_reinforce_optimum`, reported as the
limit each setting converges to).

Step-size robustness (issue 9): the ratio above rests on one step size (α₀ = 0.1, inv_sqrt). With
``step_size_grid`` on (the default), every setting is also run on a grid of ``learning_rates`` ×
``lr_schedules``; each arm's step size is chosen on ``n_train_seeds`` training seeds (seeds
``train_seed_offset + i``, disjoint from the reported ones) by the median samples to ±5 %, and
the best-vs-best ratio real-H / IRL is reported on the held-out (run) seeds, beside the full
sensitivity table (every grid point, both splits). The thesis-literal reproduction — the single
configured step size — is the ``eta``/``eval_return`` curves and the figure, as before, and
``--set step_size_grid=false`` runs only it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.config import Count, LearningRate, Seed
from frugalrl.envs.lqg import optimal_gain
from frugalrl.envs.scalar import scalar_lqg_system
from frugalrl.errors import ConfigError, NonFiniteError
from frugalrl.evaluation.plotting import band_figure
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
from frugalrl.experiments.irl_common import (
    ScalarReinforceFields,
    StateActionReward,
    behavioural_cloning_gain,
    ci_text,
    curves_table,
    fmt_samples,
    run_scalar_reinforce,
    samples_to_reach,
    scalar_irl_problem,
    scalar_reinforce_optimum,
    solve_on_grid,
)
from frugalrl.experiments.verdicts import Verdict

__all__ = [
    "SampleEfficiencyConfig",
    "SampleEfficiencyStats",
    "reach_ratios",
    "sample_efficiency_verdict",
]


@dataclass(frozen=True)
class SampleEfficiencyConfig(ScalarReinforceFields):
    """Settings of Fig 3.3 (see ScalarReinforceFields for the REINFORCE and IRL fields)."""

    real_horizons: tuple[Count, ...] = (2, 6, 10)
    """Horizons H of REINFORCE on the real reward ("H ∈ 2, 6, 10")."""
    step_size_grid: bool = True
    """Also run every setting on the grid ``learning_rates`` × ``lr_schedules`` and report the
    step sizes chosen on training seeds and the best-vs-best ratio on the held-out seeds."""
    learning_rates: tuple[LearningRate, ...] = (0.03, 0.1, 0.3, 1.0, 3.0)
    """Initial step sizes α₀ of the grid."""
    lr_schedules: tuple[str, ...] = ("constant", "inv_sqrt")
    """Schedules of the grid."""
    n_train_seeds: Count = 5
    """Training seeds on which each arm's step size is chosen (not reported as results)."""
    train_seed_offset: Seed = 10_000
    """Training seeds are ``train_seed_offset + i``; keep them disjoint from the run seeds."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.step_size_grid:
            if not self.learning_rates or any(
                not (math.isfinite(a) and a > 0) for a in self.learning_rates
            ):
                raise ConfigError(f"learning_rates must be > 0, got {self.learning_rates}")
            bad = [k for k in self.lr_schedules if k not in ("constant", "inv_sqrt", "exponential")]
            if not self.lr_schedules or bad:
                raise ConfigError(
                    f"lr_schedules must be among constant, inv_sqrt, exponential; got {bad}"
                )
            if int(self.n_train_seeds) < 1:
                raise ConfigError(f"n_train_seeds must be >= 1, got {self.n_train_seeds}")
        if not self.real_horizons or any(h < 1 for h in self.real_horizons):
            raise ConfigError(f"real_horizons must be integers >= 1, got {self.real_horizons}")
        if len(set(self.real_horizons)) != len(self.real_horizons):
            raise ConfigError(f"real_horizons lists a horizon twice: {self.real_horizons}")
        self.check_update_budget(max(self.real_horizons), "max(real_horizons)")


def _settings(config: SampleEfficiencyConfig) -> list[str]:
    return ["irl", *(f"real_H{h}" for h in config.real_horizons)]


def _grid(config: SampleEfficiencyConfig) -> list[tuple[float, str]]:
    """The step-size grid ``(α₀, schedule)``, empty when ``step_size_grid`` is off."""
    if not config.step_size_grid:
        return []
    return [(float(a), str(k)) for k in config.lr_schedules for a in config.learning_rates]


def _train_seeds(config: SampleEfficiencyConfig) -> list[int]:
    if not config.step_size_grid:
        return []
    return [config.train_seed_offset + i for i in range(config.n_train_seeds)]


def _units(config: SampleEfficiencyConfig, seeds: Sequence[int]) -> list[Unit]:
    overlap = set(seeds) & set(_train_seeds(config))
    if overlap:
        raise ConfigError(
            f"run seeds {sorted(overlap)} are also training seeds of the step-size grid; "
            "change train_seed_offset"
        )
    # Training units first: the step-size choice needs them, and a partial run has them.
    units = [
        Unit(
            key=f"setting={k}/split=train/seed={s}",
            seed=s,
            params={"setting": k, "split": "train"},
        )
        for s in _train_seeds(config)
        for k in _settings(config)
    ]
    units += [
        Unit(key=f"setting={k}/seed={s}", seed=s, params={"setting": k, "split": "test"})
        for s in seeds
        for k in _settings(config)
    ]
    return units


def _with_step(config: SampleEfficiencyConfig, lr: float, schedule: str) -> SampleEfficiencyConfig:
    return dataclasses.replace(config, learning_rate=lr, lr_schedule=schedule)  # type: ignore[arg-type]


def _grid_curves(
    config: SampleEfficiencyConfig,
    base: Mapping[str, Any],
    run: Any,
) -> dict[str, Any]:
    """Run ``run(cfg)`` for every grid point (reusing ``base`` for the configured step size);
    returns the stacked ``grid_eta`` / ``grid_return`` (G, T) on the common sample grid."""
    grid = _grid(config)
    if not grid:
        return {}
    etas, rets = [], []
    for lr, sched in grid:
        if lr == config.learning_rate and sched == config.lr_schedule:
            c = base
        else:
            try:
                c = run(_with_step(config, lr, sched))
            except NonFiniteError:  # this step size diverges: recorded as NaN, never reaching
                nan = np.full(np.asarray(base["samples"]).shape, np.nan)
                c = {"samples": base["samples"], "eta": nan, "eval_return": nan}
        if not np.array_equal(np.asarray(c["samples"]), np.asarray(base["samples"])):
            raise ConfigError("grid runs do not share the sample grid")  # pragma: no cover
        etas.append(np.asarray(c["eta"]))
        rets.append(np.asarray(c["eval_return"]))
    return {"grid_eta": np.stack(etas), "grid_return": np.stack(rets)}


def _run_unit(config: SampleEfficiencyConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    setting = str(unit.params["setting"])
    split = str(unit.params.get("split", "test"))
    system = scalar_lqg_system()
    if setting == "irl":
        problem = scalar_irl_problem(
            ctx.rng, variant=config.irl_variant, gamma_expert=config.gamma_expert
        )
        res = solve_on_grid(problem, n_gammas=config.irl_n_gammas, n_theta0=config.irl_n_theta0)
        reward = res.reward_function()
        bc_eta = behavioural_cloning_gain(problem)

        def run_irl(cfg: SampleEfficiencyConfig) -> dict[str, Any]:
            return run_scalar_reinforce(
                system,
                cfg,
                horizon=config.irl_horizon,
                gamma=res.gamma,
                seed=ctx.seed,
                eval_seed=unit.seed,
                reward_fn=StateActionReward(reward),
                progress=ctx.progress,
            )

        curve = run_irl(config)
        curve.update(_grid_curves(config, curve, run_irl))
        assert res.reward_features is not None
        H = np.tensordot(res.theta, res.reward_features.matrices, axes=1)
        # Greedy one-step limit of REINFORCE on r_θ* from zero-mean states: η = -H_sa / H_aa.
        limit = float(-H[0, 1] / H[1, 1]) if H[1, 1] < 0 else math.nan
        return {
            "setting": setting,
            "split": split,
            "horizon": config.irl_horizon,
            "gamma": res.gamma,
            "theta": res.theta,
            "irl_eta": res.eta,
            "irl_value": res.value,
            "limit": limit,
            "bc_eta": bc_eta,
            **curve,
        }
    h = int(setting.removeprefix("real_H"))

    def run_real(cfg: SampleEfficiencyConfig) -> dict[str, Any]:
        return run_scalar_reinforce(
            system,
            cfg,
            horizon=h,
            gamma=config.gamma_expert,
            seed=ctx.seed,
            eval_seed=unit.seed,
            progress=ctx.progress,
        )

    curve = run_real(config)
    curve.update(_grid_curves(config, curve, run_real))
    limit = scalar_reinforce_optimum(
        horizon=h, gamma=config.gamma_expert, policy_std=config.policy_std
    )
    return {
        "setting": setting,
        "split": split,
        "horizon": h,
        "gamma": config.gamma_expert,
        "limit": limit,
        **curve,
    }


def reach_ratios(real: Sequence[float], irl: Sequence[float]) -> tuple[list[float], int]:
    """Paired ratios ``real / irl`` of samples-to-tolerance per seed where both reached, and the
    number of seeds where the IRL run reached but the real one did not (its ratio exceeds
    ``budget / irl``)."""
    ratios: list[float] = []
    never = 0
    for r, i in zip(real, irl, strict=True):
        if math.isfinite(i) and i > 0:
            if math.isfinite(r):
                ratios.append(r / i)
            else:
                never += 1
    return ratios, never


def _by_seed(
    results: Mapping[str, UnitResult], setting: str, split: str = "test"
) -> list[tuple[int, UnitResult]]:
    out = [
        (int(k.rsplit("seed=", 1)[1]), r)
        for k, r in results.items()
        if r["setting"] == setting and r.get("split", "test") == split
    ]
    return sorted(out, key=lambda t: t[0])


def _step_size_reach(
    config: SampleEfficiencyConfig, results: Mapping[str, UnitResult], eta_e: float
) -> tuple[dict[tuple[str, str], FloatArray], list[tuple[Any, ...]]]:
    """Samples to tolerance of every grid point per (setting, split), (G, seeds), and the rows of
    the sensitivity table."""
    grid = _grid(config)
    rows: list[tuple[Any, ...]] = []
    reach: dict[tuple[str, str], FloatArray] = {}  # (setting, split) -> (G, seeds)
    for k in _settings(config):
        for split in ("train", "test"):
            items = _by_seed(results, k, split)
            if not items:
                continue
            arr = np.array(
                [
                    [
                        samples_to_reach(r["samples"], r["grid_eta"][g], eta_e, config.tolerance)
                        if np.all(np.isfinite(r["grid_eta"][g]))
                        else math.inf
                        for _, r in items
                    ]
                    for g in range(len(grid))
                ]
            )
            reach[(k, split)] = arr
            for g, (lr, sched) in enumerate(grid):
                v = arr[g]
                finals = [
                    abs(float(np.asarray(r["grid_eta"][g])[-1]) - eta_e) / abs(eta_e)
                    for _, r in items
                ]
                rows.append(
                    (
                        k,
                        split,
                        lr,
                        sched,
                        int(np.sum(np.isfinite(v))),
                        len(v),
                        float(np.median(v)),
                        float(np.median(finals)),
                    )
                )
    return reach, rows


def _step_size_stats(
    config: SampleEfficiencyConfig, results: Mapping[str, UnitResult], eta_e: float
) -> tuple[dict[str, Any], list[tuple[Any, ...]]]:
    """The step size chosen per arm on the training seeds and the best-vs-best paired ratios on
    the held-out seeds (``results.json``'s ``step_size_study``), and the sensitivity table's rows
    (every grid point, both splits)."""
    grid = _grid(config)
    reach, rows = _step_size_reach(config, results, eta_e)
    chosen: dict[str, dict[str, Any]] = {}
    for k in _settings(config):
        tr = reach.get((k, "train"))
        if tr is None:
            continue
        med = np.median(tr, axis=1)
        n_reached = np.sum(np.isfinite(tr), axis=1)
        # Fewest median samples; ties (e.g. all never) broken by more seeds reaching.
        g = int(np.lexsort((-n_reached, med))[0])
        chosen[k] = {
            "learning_rate": grid[g][0],
            "lr_schedule": grid[g][1],
            "train_median_samples": float(med[g]),
            "index": g,
        }
    study: dict[str, Any] = {"grid": [list(t) for t in grid], "chosen": chosen, "ratios": {}}
    if "irl" in chosen and ("irl", "test") in reach:
        irl_best = reach[("irl", "test")][chosen["irl"]["index"]]
        for h in config.real_horizons:
            k = f"real_H{h}"
            if k not in chosen or (k, "test") not in reach:
                continue
            real_best = reach[(k, "test")][chosen[k]["index"]]
            rs, never = reach_ratios(list(real_best), list(irl_best))
            study["ratios"][k] = {
                "ratios": rs,
                "n_real_never": never,
                "text": ci_text(rs),
                "median_irl": float(np.median(irl_best)),
                "median_real": float(np.median(real_best)),
            }
    return study, rows


_STUDY = (
    "Step sizes chosen on {n_train} training seeds, ratio on the held-out seeds (best vs best; "
    "IRL α₀ {irl_lr:g} {irl_schedule}): {parts}."
)
"""The step-size study's sentence of the measured prose (``parts``: the :data:`_STUDY_PART` of
each horizon, joined by ``; ``)."""

_STUDY_PART = "H = {h} (α₀ {lr:g} {schedule}): {ratio}{never}; medians {real} vs {irl}"
"""One horizon's part of :data:`_STUDY`."""


def _step_size_text(config: SampleEfficiencyConfig, study: Mapping[str, Any]) -> str:
    """The step-size study's sentence of the measured prose ("" without held-out ratios)."""
    chosen = study["chosen"]
    parts = [
        _STUDY_PART.format(
            h=k.removeprefix("real_H"),
            lr=chosen[k]["learning_rate"],
            schedule=chosen[k]["lr_schedule"],
            ratio=v["text"],
            never=f" + {v['n_real_never']} seeds where only IRL reached"
            if v["n_real_never"]
            else "",
            real=fmt_samples(v["median_real"]),
            irl=fmt_samples(v["median_irl"]),
        )
        for k, v in study["ratios"].items()
    ]
    if not parts:
        return ""
    c = chosen["irl"]
    return _STUDY.format(
        n_train=config.n_train_seeds,
        irl_lr=c["learning_rate"],
        irl_schedule=c["lr_schedule"],
        parts="; ".join(parts),
    )


@dataclass(frozen=True)
class SampleEfficiencyStats:
    """What :func:`sample_efficiency_verdict` uses."""

    irl_n_reached: int
    """IRL-reward runs that reach and stay within the tolerance of η^E."""
    irl_n_runs: int
    """IRL-reward runs."""
    irl_median_samples: float
    """Median samples to the tolerance of the IRL-reward runs (``inf``: the median run never
    reaches)."""
    real_median_samples: tuple[float, ...]
    """The same for the real reward, one per horizon H (``real_horizons``)."""


def sample_efficiency_verdict(stats: SampleEfficiencyStats) -> Verdict:
    """Whether Fig 3.3's claim (thesis §3.4.3.1) holds: REINFORCE on the IRL reward and discount
    converges to the expert's parameter in fewer samples than on the real reward, at every
    horizon.

    Rule: reproduced iff at least half of the IRL runs reach the tolerance
    (``2 · n_reached >= n_runs``) and the IRL median samples to tolerance is strictly below the
    real reward's median at every horizon; otherwise not reproduced.
    """
    enough = stats.irl_n_reached * 2 >= stats.irl_n_runs
    faster = all(real > stats.irl_median_samples for real in stats.real_median_samples)
    return Verdict(
        reproduced=bool(enough and faster),
        reason=f"half of the IRL runs reach: {enough}; IRL faster at every horizon: {faster}",
        checks={"irl_mostly_reaches": bool(enough), "irl_faster": bool(faster)},
    )


@dataclass(frozen=True)
class SampleEfficiencySummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    expert_eta: float
    """The expert's gain η^E."""
    eta_curves: dict[str, CurveStats]
    """Setting label → the learned gain η over samples (configured step size)."""
    return_curves: dict[str, CurveStats]
    """Setting label → the discounted return under the real reward over samples."""
    settings: Mapping[str, dict[str, Any]]
    """Setting (``irl``, ``real_H{h}``) → its statistics, as written to ``results.json``."""
    ratios: Mapping[str, dict[str, Any]]
    """``real_H{h}`` → paired ratios real / IRL of samples to tolerance (configured step size)."""
    step_size_study: Mapping[str, Any]
    """The step sizes chosen on training seeds and the held-out best-vs-best ratios."""
    sensitivity_rows: Sequence[tuple[Any, ...]]
    """The sensitivity table's rows (every grid point, both splits; empty without the grid)."""
    run_rows: Sequence[tuple[Any, ...]]
    """One row per (setting, seed): γ, final η, samples to tolerance, limit."""
    bc_eta: Sequence[float]
    """Behavioural cloning's gain per held-out IRL run."""
    bc_within: int
    """Behavioural-cloning gains within the tolerance of η^E."""

    def verdict_stats(self, config: SampleEfficiencyConfig) -> SampleEfficiencyStats:
        """The numbers :func:`sample_efficiency_verdict` decides on."""
        irl = self.settings["irl"]
        return SampleEfficiencyStats(
            irl_n_reached=irl["n_reached"],
            irl_n_runs=irl["n_runs"],
            irl_median_samples=irl["median_samples_to_tolerance"],
            real_median_samples=tuple(
                self.settings[f"real_H{h}"]["median_samples_to_tolerance"]
                for h in config.real_horizons
            ),
        )


def _setting_stats(
    config: SampleEfficiencyConfig,
    k: str,
    items: Sequence[tuple[int, UnitResult]],
    label: str,
    eta_curve: CurveStats,
    eta_e: float,
) -> dict[str, Any]:
    """One setting's statistics over its held-out runs (samples to tolerance, final η, limit)."""
    reach = [samples_to_reach(r["samples"], r["eta"], eta_e, config.tolerance) for _, r in items]
    fin_reach = [v for v in reach if math.isfinite(v)]
    out: dict[str, Any] = {
        "label": label,
        "horizon": int(items[0][1]["horizon"]),
        "samples_to_tolerance": reach,
        "n_reached": len(fin_reach),
        "n_runs": len(items),
        "median_samples_to_tolerance": float(np.median(reach)),
        "mean_samples_to_tolerance_reached": float(np.mean(fin_reach)) if fin_reach else None,
        "mean_curve_samples_to_tolerance": samples_to_reach(
            eta_curve.x, eta_curve.mean, eta_e, config.tolerance
        ),
        "final_eta": [float(np.asarray(r["eta"])[-1]) for _, r in items],
        "limit": float(np.mean([float(r["limit"]) for _, r in items])),
    }
    if k == "irl":
        out["gamma_star"] = [float(r["gamma"]) for _, r in items]
        out["theta_star"] = [np.asarray(r["theta"]).tolist() for _, r in items]
    return out


def summarize(
    config: SampleEfficiencyConfig, results: Mapping[str, UnitResult]
) -> SampleEfficiencySummary:
    """Curves over seeds per setting, samples to tolerance, paired ratios, the step-size study
    and the behavioural-cloning baseline."""
    eta_e = -float(optimal_gain(scalar_lqg_system(), config.gamma_expert)[0, 0])
    settings = _settings(config)
    runs = {k: _by_seed(results, k) for k in settings}
    single = min(len(v) for v in runs.values()) < 2
    labels = {"irl": f"IRL reward, H = {config.irl_horizon}"}
    labels.update({f"real_H{h}": f"real reward, H = {h}" for h in config.real_horizons})
    eta_curves: dict[str, CurveStats] = {}
    ret_curves: dict[str, CurveStats] = {}
    per_setting: dict[str, Any] = {}
    rows_runs: list[tuple[Any, ...]] = []
    for k in settings:
        items = runs[k]
        xs = [np.asarray(r["samples"]) for _, r in items]
        eta_curves[labels[k]] = CurveStats.from_runs(
            xs, [np.asarray(r["eta"]) for _, r in items], allow_single=single
        )
        ret_curves[labels[k]] = CurveStats.from_runs(
            xs, [np.asarray(r["eval_return"]) for _, r in items], allow_single=single
        )
        per_setting[k] = _setting_stats(config, k, items, labels[k], eta_curves[labels[k]], eta_e)
        for (s, r), rt in zip(items, per_setting[k]["samples_to_tolerance"], strict=True):
            rows_runs.append(
                (k, s, float(r["gamma"]), float(np.asarray(r["eta"])[-1]), rt, float(r["limit"]))
            )
    ratios: dict[str, Any] = {}
    for h in config.real_horizons:
        k = f"real_H{h}"
        rs, never = reach_ratios(
            per_setting[k]["samples_to_tolerance"], per_setting["irl"]["samples_to_tolerance"]
        )
        ratios[k] = {"ratios": rs, "n_real_never": never, "text": ci_text(rs)}
    study, sens_rows = _step_size_stats(config, results, eta_e)
    bc = np.array(
        [
            float(r["bc_eta"])
            for r in results.values()
            if r.get("setting") == "irl" and r.get("split", "test") == "test" and "bc_eta" in r
        ]
    )
    return SampleEfficiencySummary(
        expert_eta=eta_e,
        eta_curves=eta_curves,
        return_curves=ret_curves,
        settings=per_setting,
        ratios=ratios,
        step_size_study=study,
        sensitivity_rows=sens_rows,
        run_rows=rows_runs,
        bc_eta=bc.tolist(),
        bc_within=int(np.sum(np.abs(bc - eta_e) <= config.tolerance * abs(eta_e))),
    )


def decide(config: SampleEfficiencyConfig, summary: SampleEfficiencySummary) -> Verdict:
    """:func:`sample_efficiency_verdict` on the summary's numbers."""
    return sample_efficiency_verdict(summary.verdict_stats(config))


_MEASURED = (
    "IRL solve: γ* = {gamma_median:.2f} (range {gamma_min:.2f}–{gamma_max:.2f}), θ₀* = "
    "{theta0_median:.2f} over {n_seeds} seeds. {settings}. Sample ratio real-H / IRL (paired "
    "seeds where both reached): {ratios}.{study}{bc}"
)
"""The measured prose; :func:`render` fills it (``settings``: the :data:`_SETTING_PART` of each
setting joined by ``; ``, ``ratios``: the :data:`_RATIO_PART` of each horizon joined by ``; ``,
``study`` and ``bc``: optional sentences, each with its leading space)."""

_SETTING_PART = (
    "{label}: {n_reached}/{n_runs} runs reach and stay within {tol:.0%} of η^E{after} "
    "(limit of REINFORCE {limit:.3f})"
)
"""One setting's part of the measured prose (``after``: ", after N samples" when some reach)."""

_RATIO_PART = "H = {h}: {ratio}{never}"
"""One horizon's paired ratio in the measured prose."""

_BC = (
    " Baseline: behavioural cloning (least squares on the same demonstrations, 0 "
    "environment samples) gives η {bc_eta}, within ±{tol:.0%} of η^E in {within}/{n} runs."
)
"""The behavioural-cloning sentence (left out without BC gains)."""

_NOTES = (
    "Samples to tolerance: the first evaluation point from which |η - η^E| ≤ "
    "{tol:g}·|η^E| holds to the end of the budget (∞ if not at the end). "
    "'limit' is where REINFORCE converges: the maximizer of the exact expected objective "
    "J_H(η) with the policy noise (real reward), or the greedy gain of r_θ* (IRL, H = 1)."
)

_SENSITIVITY_HEADER = (
    "setting",
    "split",
    "learning_rate",
    "lr_schedule",
    "n_reached",
    "n_runs",
    "median_samples_to_tolerance",
    "median_final_rel_error",
)


def _setting_text(config: SampleEfficiencyConfig, p: Mapping[str, Any]) -> str:
    """One setting's part of the measured prose."""
    reached = [v for v in p["samples_to_tolerance"] if math.isfinite(v)]
    return _SETTING_PART.format(
        label=p["label"],
        n_reached=p["n_reached"],
        n_runs=p["n_runs"],
        tol=config.tolerance,
        after=f", after {ci_text(reached, samples=True)} samples" if reached else "",
        limit=p["limit"],
    )


def _ratio_text(h: int, ratio: Mapping[str, Any]) -> str:
    """One horizon's paired ratio in the measured prose."""
    never = ratio["n_real_never"]
    return _RATIO_PART.format(
        h=h,
        ratio=ratio["text"],
        never=f", and {never} seeds where only IRL reached" if never else "",
    )


def _measured(config: SampleEfficiencyConfig, summary: SampleEfficiencySummary) -> str:
    """The measured prose: the IRL solve, each setting, the ratios, the study and BC."""
    irl = summary.settings["irl"]
    g_stars = irl["gamma_star"]
    study_text = _step_size_text(config, summary.step_size_study)
    bc = summary.bc_eta
    return _MEASURED.format(
        gamma_median=np.median(g_stars),
        gamma_min=min(g_stars),
        gamma_max=max(g_stars),
        theta0_median=np.median(np.asarray(irl["theta_star"])[:, 0]),
        n_seeds=len(g_stars),
        settings="; ".join(_setting_text(config, p) for p in summary.settings.values()),
        ratios="; ".join(
            _ratio_text(h, summary.ratios[f"real_H{h}"]) for h in config.real_horizons
        ),
        study=f" {study_text}" if study_text else "",
        bc=_BC.format(
            bc_eta=ci_text(list(bc), digits=3),
            tol=config.tolerance,
            within=summary.bc_within,
            n=len(bc),
        )
        if bc
        else "",
    )


def _figure(config: SampleEfficiencyConfig, summary: SampleEfficiencySummary) -> Any:
    """Fig 3.3: the learned gain (with the expert's tolerance band) and the return over samples."""
    eta_e = summary.expert_eta
    band = {f"expert η^E = {eta_e:.4f}": eta_e}
    band[f"±{config.tolerance:.0%}"] = eta_e * (1 - config.tolerance)
    band["_tolerance_hi"] = eta_e * (1 + config.tolerance)
    fig = band_figure(
        [
            ("Learned parameter η", summary.eta_curves, "samples", "η"),
            ("Discounted return (real reward, γ^E)", summary.return_curves, "samples", "return"),
        ],
        hlines=[band, {}],
        suptitle="Scalar LQG: IRL reward (γ*, θ*) vs real reward with horizons H (Fig 3.3)",
    )
    for ax in fig.axes[:2]:
        ax.set_xscale("symlog", linthresh=max(100.0, config.sample_budget / 200))
        ax.set_xlim(left=0.0)
    fig.axes[0].legend(loc="upper right", fontsize=8)
    return fig


def _key_numbers(
    config: SampleEfficiencyConfig, summary: SampleEfficiencySummary
) -> dict[str, Any]:
    """γ*, the median samples to tolerance, BC, the held-out ratios and runs reaching."""
    key_numbers: dict[str, Any] = {
        "γ* (median)": float(np.median(summary.settings["irl"]["gamma_star"])),
        "IRL median samples to ±5 %": fmt_samples(
            summary.settings["irl"]["median_samples_to_tolerance"]
        ),
        "BC (0 samples) within ±5 %": f"{summary.bc_within}/{len(summary.bc_eta)}",
    }
    for k, v in summary.step_size_study["ratios"].items():
        key_numbers[f"best-vs-best ratio {k} / IRL (held-out)"] = v["text"]
    for h in config.real_horizons:
        p = summary.settings[f"real_H{h}"]
        key_numbers[f"real H={h} median samples to ±5 %"] = fmt_samples(
            p["median_samples_to_tolerance"]
        )
        key_numbers[f"real H={h} runs reaching"] = f"{p['n_reached']}/{p['n_runs']}"
    return key_numbers


def render(
    config: SampleEfficiencyConfig, summary: SampleEfficiencySummary, verdict: Verdict
) -> Outcome:
    """Fig 3.3, the run, curve and sensitivity tables, key numbers and the measured prose."""
    tables: dict[str, Any] = {
        "runs": (
            ("setting", "seed", "gamma", "final_eta", "samples_to_tolerance", "limit"),
            list(summary.run_rows),
        ),
        "eta_curves": curves_table(summary.eta_curves, label="setting"),
        "return_curves": curves_table(summary.return_curves, label="setting"),
    }
    if summary.sensitivity_rows:
        tables["step_size_sensitivity"] = (_SENSITIVITY_HEADER, list(summary.sensitivity_rows))
    return Outcome(
        results={
            "expert_eta": summary.expert_eta,
            "settings": dict(summary.settings),
            "ratios": dict(summary.ratios),
            "step_size_study": dict(summary.step_size_study),
        },
        measured=_measured(config, summary),
        figures={"sample_efficiency": _figure(config, summary)},
        tables=tables,
        key_numbers=_key_numbers(config, summary),
        reproduced=verdict.reproduced,
        notes=_NOTES.format(tol=config.tolerance),
    )


register(
    Experiment(
        name="irl-sample-efficiency",
        title="IRL reward vs real reward: samples to the expert's gain (scalar LQG)",
        thesis_ref="Fig 3.3",
        claim="With (γ*, θ*) from (3.55) at x̄ = 0, REINFORCE with H = 1 on the IRL reward "
        "converges to the expert's policy parameter much faster (in samples) than REINFORCE "
        "with H ∈ {2, 6, 10} on the real reward (γ^E, r^E).",
        config_cls=SampleEfficiencyConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "sample_budget": 12_000,
            "eval_horizon": 30,
            "n_eval_states": 20,
            "learning_rates": (0.1, 0.3),
            "n_train_seeds": 1,
        },
        default_seeds=10,
        quick_seeds=3,
    )
)
