"""``lqg-basics``: the foundation end to end on the scalar LQG (thesis §3.4.3.1, eq. 3.58).

Per run: solve the discounted Riccati equation for the expert gain; collect expert demonstrations
with exploration noise (``D_LSTD`` as in §3.4.3.1: 40 initial states, H = 5); estimate the expert's
Q-function by LSTDQ and compare it with the exact closed form; train REINFORCE on the real reward
and record the learned parameter against the samples used.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from frugalrl.config import (
    Count,
    DecayFactor,
    Discount,
    ExplorationStd,
    LearningRate,
    Samples,
    StdDev,
    UnitFraction,
    check_memory,
)
from frugalrl.envs.lqg import BatchedLQG, affine_policy_q, lqg_reward, optimal_gain
from frugalrl.envs.scalar import scalar_lqg_system
from frugalrl.errors import ConfigError
from frugalrl.evaluation.plotting import band_figure
from frugalrl.evaluation.stats import CurveStats, seed_ci, seed_ci_label
from frugalrl.experiments.base import (
    Aggregation,
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    register,
)
from frugalrl.experiments.verdicts import Verdict
from frugalrl.features.quadratic import quadratic_features
from frugalrl.rl.lstdq import lstdq
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import ReinforceConfig, reinforce

__all__ = [
    "LQGBasicsConfig",
    "LQGBasicsStats",
    "lqg_basics_verdict",
]


@dataclass(frozen=True)
class LQGBasicsConfig:
    """Settings of the scalar-LQG foundation demo."""

    gamma: Discount = 0.9
    """Discount of the expert and of the learner (γ^E of §3.4.3.1)."""
    n_starts: Count = 40
    """Initial states of the demonstrations, uniform on [-1, 1] (D_LSTD of §3.4.3.1)."""
    demo_horizon: Count = 5
    """Steps per demonstration (H = 5 in §3.4.3.1)."""
    action_noise_std: ExplorationStd = 0.2
    """Std of the Gaussian noise on the expert's actions (exploration for LSTDQ: without it the
    LSTDQ matrix is singular)."""
    sample_budget: Samples = 120_000
    """REINFORCE sample budget (one environment step = one sample); at least one update,
    ``horizon × trajectories_per_update``."""
    horizon: Count = 30
    """REINFORCE trajectory length."""
    trajectories_per_update: Count = 20
    """Trajectories per REINFORCE gradient step."""
    learning_rate: LearningRate = 0.02
    """REINFORCE initial step size."""
    lr_decay: DecayFactor = 0.99
    """Exponential decay of the step size per update, in (0, 1]."""
    policy_std: StdDev = 0.3
    """Std of the learner's Gaussian policy N(η s, σ²)."""
    tolerance: UnitFraction = 0.05
    """A run 'reaches the expert' when |η - η*| stays below this."""

    def __post_init__(self) -> None:
        update = self.horizon * self.trajectories_per_update
        if self.sample_budget < update:
            raise ConfigError(
                f"sample_budget ({self.sample_budget}) is less than one REINFORCE update "
                f"(horizon × trajectories_per_update = {update} samples); raise it"
            )
        # The demonstrations, their features and LSTDQ (about 20 floats per step), and one
        # REINFORCE update (about 10 floats per step).
        check_memory(
            {
                "n_starts × demo_horizon": 160.0 * self.n_starts * self.demo_horizon,
                "horizon × trajectories_per_update": 80.0 * update,
            }
        )


def _units(config: LQGBasicsConfig, seeds: Sequence[int]) -> list[Unit]:
    return [Unit(key=f"seed={s}", seed=s) for s in seeds]


def _run_unit(config: LQGBasicsConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    system = scalar_lqg_system()
    K = optimal_gain(system, config.gamma)
    sim = BatchedLQG(system)
    # Expert demonstrations with exploration noise, then LSTDQ of the expert (2.31-2.34).
    x = sim.reset(config.n_starts, ctx.rng)
    obs, acts, nxt = [], [], []
    for _ in range(config.demo_horizon):
        u = -x @ K.T + config.action_noise_std * ctx.rng.standard_normal((x.shape[0], 1))
        x_next, _ = sim.step(x, u, ctx.rng)
        obs.append(x)
        acts.append(u)
        nxt.append(x_next)
        x = x_next
    s, a, s2 = np.vstack(obs), np.vstack(acts), np.vstack(nxt)
    omega = lstdq(
        quadratic_features(s, a),
        quadratic_features(s2, -s2 @ K.T),
        lqg_reward(system, s, a),
        config.gamma,
    )
    exact = affine_policy_q(system, K, config.gamma).feature_coefficients(
        linear=False, constant=False
    )
    rcfg = ReinforceConfig(
        sample_budget=config.sample_budget,
        horizon=config.horizon,
        trajectories_per_update=config.trajectories_per_update,
        gamma=config.gamma,
        learning_rate=config.learning_rate,
        lr_schedule="exponential",
        lr_decay=config.lr_decay,
        max_grad_norm=10.0,
        fixed_init_states=20,
        eval_every=5,
    )
    res = reinforce(
        sim,
        LinearGaussianPolicy(1, 1, std=np.array([config.policy_std])),
        rcfg,
        seed=ctx.seed,
        progress=ctx.progress,
    )
    return {
        "expert_gain": float(K[0, 0]),
        "lstdq_omega": omega,
        "exact_omega": exact,
        "samples": res.curve.samples.astype(np.float64),
        "eta": res.curve.params[:, 0],
        "eval_return": res.curve.eval_return,
    }


def _samples_to_reach(samples: np.ndarray, err: np.ndarray, tol: float) -> float:
    inside = err < tol
    for i in range(len(err)):
        if inside[i:].all():
            return float(samples[i])
    return float("inf")


THESIS_GAIN = 0.588
"""The expert gain K of (3.58) for A = B = Q = R = 1, γ^E = 0.9 (the thesis prints ≈ 0.58)."""


@dataclass(frozen=True)
class LQGBasicsStats:
    """What :func:`lqg_basics_verdict` uses."""

    expert_gain: float
    """The Riccati expert gain K (π^E(s) = -K s)."""
    final_eta_mean: float
    """REINFORCE's final parameter η, mean over runs."""
    optimal_eta: float
    """The optimal parameter η* = -K."""


def lqg_basics_verdict(stats: LQGBasicsStats, config: LQGBasicsConfig) -> Verdict:
    """Whether (3.58) (thesis §3.4.3.1) holds: the expert gain is ≈ 0.588 and REINFORCE on the
    real reward recovers the optimal parameter.

    Rule: reproduced iff ``|K - 0.588| < 5e-4`` and the mean final η lies within ``tolerance`` of
    η* (both strict); there is no "no verdict" case.
    """
    gain_ok = abs(stats.expert_gain - THESIS_GAIN) < 5e-4
    eta_ok = abs(stats.final_eta_mean - stats.optimal_eta) < config.tolerance
    ok = gain_ok and eta_ok
    return Verdict(
        reproduced=ok,
        reason=f"expert gain ≈ {THESIS_GAIN}: {bool(gain_ok)}; mean final η within tolerance of "
        f"η*: {bool(eta_ok)}",
        checks={"expert_gain": bool(gain_ok), "reinforce_recovers": bool(eta_ok)},
    )


@dataclass(frozen=True)
class LQGBasicsSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    expert_gain: float
    """The Riccati expert gain K of the first run (π^E(s) = -K s)."""
    lstdq_max_error: float
    """Largest |ω - ω_exact| of the LSTDQ coefficients over runs."""
    final_eta: Sequence[float]
    """REINFORCE's final η per run."""
    final_eta_mean: float
    """Mean of the final η over runs (the single run's value with one run)."""
    final_eta_ci: tuple[float | None, float | None] | None
    """``(lo, hi)`` seed confidence interval of the mean final η (None with one run)."""
    samples_to_tolerance: Sequence[float]
    """Per run: samples from which |η - η*| stays below the tolerance (``inf``: never)."""
    n_reached: int
    """Runs that reach the tolerance by the end."""
    run_rows: Sequence[tuple[str, float, float]]
    """One row per run: unit key, final η, samples to tolerance."""
    eta_curve: CurveStats
    """The learned η over samples."""
    return_curve: CurveStats
    """The discounted return over samples."""

    @property
    def optimal_eta(self) -> float:
        """The optimal parameter η* = -K."""
        return -self.expert_gain

    def verdict_stats(self) -> LQGBasicsStats:
        """The numbers :func:`lqg_basics_verdict` decides on."""
        return LQGBasicsStats(
            expert_gain=self.expert_gain,
            final_eta_mean=self.final_eta_mean,
            optimal_eta=self.optimal_eta,
        )


def summarize(config: LQGBasicsConfig, results: Mapping[str, UnitResult]) -> LQGBasicsSummary:
    """The expert gain, LSTDQ's error, REINFORCE's final η and samples to tolerance, curves."""
    runs = list(results.values())
    K = runs[0]["expert_gain"]
    eta_star = -K
    finals = np.array([r["eta"][-1] for r in runs])
    reach = [
        _samples_to_reach(r["samples"], np.abs(r["eta"] - eta_star), config.tolerance) for r in runs
    ]
    ci: tuple[float | None, float | None] | None = None
    if len(finals) >= 2:
        m, lo, hi = seed_ci(finals)
        ci = (lo, hi)
    else:
        m = float(finals[0])
    return LQGBasicsSummary(
        expert_gain=K,
        lstdq_max_error=max(
            float(np.max(np.abs(r["lstdq_omega"] - r["exact_omega"]))) for r in runs
        ),
        final_eta=finals.tolist(),
        final_eta_mean=m,
        final_eta_ci=ci,
        samples_to_tolerance=reach,
        n_reached=int(sum(np.isfinite(reach))),
        run_rows=[
            (k, float(r["eta"][-1]), s) for (k, r), s in zip(results.items(), reach, strict=True)
        ],
        eta_curve=CurveStats.from_runs(
            [r["samples"] for r in runs], [r["eta"] for r in runs], allow_single=True
        ),
        return_curve=CurveStats.from_runs(
            [r["samples"] for r in runs], [r["eval_return"] for r in runs], allow_single=True
        ),
    )


def decide(config: LQGBasicsConfig, summary: LQGBasicsSummary) -> Verdict:
    """:func:`lqg_basics_verdict` on the summary's numbers."""
    return lqg_basics_verdict(summary.verdict_stats(), config)


_MEASURED = (
    "expert gain K = {gain:.4f} (3.58 prints ≈ 0.58); LSTDQ max coefficient error vs the "
    "exact Q: {lstdq_err:.2e}; REINFORCE final η = {final} vs η* = {eta_star:.4f}, "
    "{reached}/{n_runs} runs within {tol} by the end"
)
"""The measured prose; :func:`render` fills it."""


def _final_text(summary: LQGBasicsSummary) -> str:
    """The mean final η, with its seed confidence interval when there are several runs."""
    m = summary.final_eta_mean
    if summary.final_eta_ci is None:
        return f"{m:.4f}"
    lo, hi = summary.final_eta_ci
    return f"{m:.4f} ({seed_ci_label(len(summary.final_eta))} {lo:.4f} to {hi:.4f})"


def render(config: LQGBasicsConfig, summary: LQGBasicsSummary, verdict: Verdict) -> Outcome:
    """The learning-curve figure, the run and η-curve tables, key numbers and the prose."""
    eta_star = summary.optimal_eta
    fig = band_figure(
        [
            ("Learned parameter η", {"REINFORCE, real reward": summary.eta_curve}, "samples", "η"),
            (
                "Discounted return",
                {"REINFORCE, real reward": summary.return_curve},
                "samples",
                "average discounted return",
            ),
        ],
        hlines=[{f"expert η* = {eta_star:.4f}": eta_star}, {}],
        suptitle="Scalar LQG (A=B=Q=R=1, γ=0.9)",
    )
    c = summary.eta_curve
    n_runs = len(summary.final_eta)
    return Outcome(
        results={
            "expert_gain": summary.expert_gain,
            "lstdq_max_coef_error": summary.lstdq_max_error,
            "final_eta": list(summary.final_eta),
            "samples_to_tolerance": list(summary.samples_to_tolerance),
        },
        measured=_MEASURED.format(
            gain=summary.expert_gain,
            lstdq_err=summary.lstdq_max_error,
            final=_final_text(summary),
            eta_star=eta_star,
            reached=summary.n_reached,
            n_runs=n_runs,
            tol=config.tolerance,
        ),
        figures={"learning_curve": fig},
        tables={
            "runs": (("run", "final_eta", "samples_to_tolerance"), list(summary.run_rows)),
            "eta_curve": (
                ("samples", "mean", "lo", "hi"),
                list(zip(c.x, c.mean, c.lo, c.hi, strict=True)),
            ),
        },
        key_numbers={
            "expert gain K": summary.expert_gain,
            "LSTDQ max |ω - ω_exact|": summary.lstdq_max_error,
            "final η (mean)": summary.final_eta_mean,
            "runs within tolerance": f"{summary.n_reached}/{n_runs}",
        },
        reproduced=verdict.reproduced,
    )


register(
    Experiment(
        name="lqg-basics",
        title="Scalar LQG: Riccati expert, LSTDQ, REINFORCE",
        thesis_ref="§3.4.3.1, (3.58)",
        claim="For A = B = Q = R = 1 and γ^E = 0.9 the expert policy is π^E(s) ≈ -0.58 s; "
        "LSTDQ with ψ = [s², a², sa] represents the exact expert Q-function, and REINFORCE on "
        "the real reward recovers the optimal parameter.",
        config_cls=LQGBasicsConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={"sample_budget": 100_000},
        default_seeds=10,
        quick_seeds=3,
    )
)
