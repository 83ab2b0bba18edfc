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
from frugalrl.experiments.base import Experiment, Outcome, Unit, UnitContext, UnitResult, register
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


def _step_size_study(
    config: SampleEfficiencyConfig, results: Mapping[str, UnitResult], eta_e: float
) -> tuple[dict[str, Any], list[tuple[Any, ...]], str]:
    """Sensitivity table (every grid point, both splits), the step size chosen per arm on the
    training seeds, and the best-vs-best paired ratios on the held-out seeds."""
    grid = _grid(config)
    settings = _settings(config)
    rows: list[tuple[Any, ...]] = []
    reach: dict[tuple[str, str], FloatArray] = {}  # (setting, split) -> (G, seeds)
    for k in settings:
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
    chosen: dict[str, dict[str, Any]] = {}
    for k in settings:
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
    parts: list[str] = []
    if "irl" in chosen and ("irl", "test") in reach:
        irl_best = reach[("irl", "test")][chosen["irl"]["index"]]
        for h in config.real_horizons:
            k = f"real_H{h}"
            if k not in chosen or (k, "test") not in reach:
                continue
            real_best = reach[(k, "test")][chosen[k]["index"]]
            rs, never = reach_ratios(list(real_best), list(irl_best))
            med_i, med_r = float(np.median(irl_best)), float(np.median(real_best))
            study["ratios"][k] = {
                "ratios": rs,
                "n_real_never": never,
                "text": ci_text(rs),
                "median_irl": med_i,
                "median_real": med_r,
            }
            parts.append(
                f"H = {h} (α₀ {chosen[k]['learning_rate']:g} {chosen[k]['lr_schedule']}): "
                f"{ci_text(rs)}"
                + (f" + {never} seeds where only IRL reached" if never else "")
                + f"; medians {fmt_samples(med_r)} vs {fmt_samples(med_i)}"
            )
    text = ""
    if parts:
        c = chosen["irl"]
        text = (
            f"Step sizes chosen on {config.n_train_seeds} training seeds, ratio on the held-out "
            f"seeds (best vs best; IRL α₀ {c['learning_rate']:g} {c['lr_schedule']}): "
            + "; ".join(parts)
            + "."
        )
    return study, rows, text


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


def _aggregate(config: SampleEfficiencyConfig, results: Mapping[str, UnitResult]) -> Outcome:
    eta_e = -float(optimal_gain(scalar_lqg_system(), config.gamma_expert)[0, 0])
    settings = _settings(config)
    runs = {k: _by_seed(results, k) for k in settings}
    single = min(len(v) for v in runs.values()) < 2
    labels = {"irl": f"IRL reward, H = {config.irl_horizon}"}
    labels.update({f"real_H{h}": f"real reward, H = {h}" for h in config.real_horizons})
    eta_curves: dict[str, CurveStats] = {}
    ret_curves: dict[str, CurveStats] = {}
    reach: dict[str, list[float]] = {}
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
        reach[k] = [
            samples_to_reach(r["samples"], r["eta"], eta_e, config.tolerance) for _, r in items
        ]
        finals = [float(np.asarray(r["eta"])[-1]) for _, r in items]
        c = eta_curves[labels[k]]
        mean_reach = samples_to_reach(c.x, c.mean, eta_e, config.tolerance)
        fin_reach = [v for v in reach[k] if math.isfinite(v)]
        per_setting[k] = {
            "label": labels[k],
            "horizon": int(items[0][1]["horizon"]),
            "samples_to_tolerance": reach[k],
            "n_reached": len(fin_reach),
            "n_runs": len(items),
            "median_samples_to_tolerance": float(np.median(reach[k])),
            "mean_samples_to_tolerance_reached": float(np.mean(fin_reach)) if fin_reach else None,
            "mean_curve_samples_to_tolerance": mean_reach,
            "final_eta": finals,
            "limit": float(np.mean([float(r["limit"]) for _, r in items])),
        }
        if k == "irl":
            per_setting[k]["gamma_star"] = [float(r["gamma"]) for _, r in items]
            per_setting[k]["theta_star"] = [np.asarray(r["theta"]).tolist() for _, r in items]
        for (s, r), rt in zip(items, reach[k], strict=True):
            rows_runs.append(
                (k, s, float(r["gamma"]), float(np.asarray(r["eta"])[-1]), rt, float(r["limit"]))
            )
    ratios: dict[str, Any] = {}
    for h in config.real_horizons:
        k = f"real_H{h}"
        rs, never = reach_ratios(reach[k], reach["irl"])
        ratios[k] = {"ratios": rs, "n_real_never": never, "text": ci_text(rs)}

    band = {f"expert η^E = {eta_e:.4f}": eta_e}
    band[f"±{config.tolerance:.0%}"] = eta_e * (1 - config.tolerance)
    band["_tolerance_hi"] = eta_e * (1 + config.tolerance)
    fig = band_figure(
        [
            ("Learned parameter η", eta_curves, "samples", "η"),
            ("Discounted return (real reward, γ^E)", ret_curves, "samples", "return"),
        ],
        hlines=[band, {}],
        suptitle="Scalar LQG: IRL reward (γ*, θ*) vs real reward with horizons H (Fig 3.3)",
    )
    for ax in fig.axes[:2]:
        ax.set_xscale("symlog", linthresh=max(100.0, config.sample_budget / 200))
        ax.set_xlim(left=0.0)
    fig.axes[0].legend(loc="upper right", fontsize=8)

    irl = per_setting["irl"]
    g_stars = irl["gamma_star"]
    th_stars = np.asarray(irl["theta_star"])
    solver_text = (
        f"IRL solve: γ* = {np.median(g_stars):.2f} (range {min(g_stars):.2f}–{max(g_stars):.2f}), "
        f"θ₀* = {np.median(th_stars[:, 0]):.2f} over {len(g_stars)} seeds"
    )
    parts = []
    for k in settings:
        p = per_setting[k]
        reached = [v for v in p["samples_to_tolerance"] if math.isfinite(v)]
        parts.append(
            f"{p['label']}: {p['n_reached']}/{p['n_runs']} runs reach and stay within "
            f"{config.tolerance:.0%} of η^E"
            + (f", after {ci_text(reached, samples=True)} samples" if reached else "")
            + f" (limit of REINFORCE {p['limit']:.3f})"
        )
    study, sens_rows, study_text = _step_size_study(config, results, eta_e)
    ratio_text = "; ".join(
        f"H = {h}: {ratios[f'real_H{h}']['text']}"
        + (
            f", and {ratios[f'real_H{h}']['n_real_never']} seeds where only IRL reached"
            if ratios[f"real_H{h}"]["n_real_never"]
            else ""
        )
        for h in config.real_horizons
    )
    med_irl = irl["median_samples_to_tolerance"]
    reproduced = sample_efficiency_verdict(
        SampleEfficiencyStats(
            irl_n_reached=irl["n_reached"],
            irl_n_runs=irl["n_runs"],
            irl_median_samples=med_irl,
            real_median_samples=tuple(
                per_setting[f"real_H{h}"]["median_samples_to_tolerance"]
                for h in config.real_horizons
            ),
        )
    ).reproduced
    bc = np.array(
        [
            float(r["bc_eta"])
            for r in results.values()
            if r.get("setting") == "irl" and r.get("split", "test") == "test" and "bc_eta" in r
        ]
    )
    bc_within = int(np.sum(np.abs(bc - eta_e) <= config.tolerance * abs(eta_e)))
    bc_text = (
        f" Baseline: behavioural cloning (least squares on the same demonstrations, 0 "
        f"environment samples) gives η {ci_text(bc.tolist(), digits=3)}, within "
        f"±{config.tolerance:.0%} of η^E in {bc_within}/{bc.size} runs."
        if bc.size
        else ""
    )
    measured = (
        f"{solver_text}. "
        + "; ".join(parts)
        + f". Sample ratio real-H / IRL (paired seeds where both reached): {ratio_text}."
        + (f" {study_text}" if study_text else "")
        + bc_text
    )
    key_numbers: dict[str, Any] = {
        "γ* (median)": float(np.median(g_stars)),
        "IRL median samples to ±5 %": fmt_samples(med_irl),
        "BC (0 samples) within ±5 %": f"{bc_within}/{bc.size}",
    }
    for k, v in study["ratios"].items():
        key_numbers[f"best-vs-best ratio {k} / IRL (held-out)"] = v["text"]
    for h in config.real_horizons:
        p = per_setting[f"real_H{h}"]
        key_numbers[f"real H={h} median samples to ±5 %"] = fmt_samples(
            p["median_samples_to_tolerance"]
        )
        key_numbers[f"real H={h} runs reaching"] = f"{p['n_reached']}/{p['n_runs']}"
    t_eta = curves_table(eta_curves, label="setting")
    t_ret = curves_table(ret_curves, label="setting")
    return Outcome(
        results={
            "expert_eta": eta_e,
            "settings": per_setting,
            "ratios": ratios,
            "step_size_study": study,
        },
        measured=measured,
        figures={"sample_efficiency": fig},
        tables={
            "runs": (
                ("setting", "seed", "gamma", "final_eta", "samples_to_tolerance", "limit"),
                rows_runs,
            ),
            "eta_curves": t_eta,
            "return_curves": t_ret,
            **(
                {
                    "step_size_sensitivity": (
                        (
                            "setting",
                            "split",
                            "learning_rate",
                            "lr_schedule",
                            "n_reached",
                            "n_runs",
                            "median_samples_to_tolerance",
                            "median_final_rel_error",
                        ),
                        sens_rows,
                    )
                }
                if sens_rows
                else {}
            ),
        },
        key_numbers=key_numbers,
        reproduced=reproduced,
        notes=(
            "Samples to tolerance: the first evaluation point from which |η - η^E| ≤ "
            f"{config.tolerance:g}·|η^E| holds to the end of the budget (∞ if not at the end). "
            "'limit' is where REINFORCE converges: the maximizer of the exact expected objective "
            "J_H(η) with the policy noise (real reward), or the greedy gain of r_θ* (IRL, H = 1)."
        ),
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
        aggregate=_aggregate,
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
