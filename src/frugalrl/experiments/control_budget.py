"""``control-budget``: model-predictive control judged by real success per real transition
(issue 16 item 4; MountainCarContinuous-v0; indicative, no thesis figure).

The real system is ``MountainCarContinuous-v0`` (engine power 0.0015). A unit is (arm, L, seed):
a planning model built from ``L`` real random-exploration rows (episodes of
``exploration_episode_length`` uniform actions from the env's reset,
:func:`frugalrl.data.cache.exploration_triplets`), then ``episodes`` real episodes of CEM MPC
on it (:class:`frugalrl.control.MPCPolicy`, the task :func:`frugalrl.models.task_for` with the
``shaping`` of the config; the task's objective is recorded in the results). The arms
(:data:`ARMS`):

- ``linear``: least squares on the L rows (target only);
- ``mlp_delta_small``: a Δs MLP with branches (32,) and trunk (64,) on the L rows (target
  only; the small MLP of ``benchmarks/control_budget.py``);
- ``simulator``: a *wrong simulator* alone — :class:`frugalrl.envs.MountainCarSim`, the env's
  equations with engine power ``sim_power`` (0.0025) — with 0 real rows (one unit per seed);
- ``simulator+correction``: that simulator corrected by the L rows
  (:func:`frugalrl.transfer.fit_source_correction`, a linear correction in env units).

The two simulator arms use **extra information** (the env's equations, with one parameter
wrong) that the target-only arms do not have; the verdict reports them apart. The seeds follow
``benchmarks/control_budget.py`` and ``benchmarks/control_sim_to_real.py`` (rows
``exploration_triplets(env, L, seed)``, fit and planner seed ``seed``, real episodes seeded
``1000 + seed``), so every arm of a seed faces the same starts and the numbers are those
benchmarks' numbers: 50/50 real successes from L = 20 for ``simulator+correction`` there
(``docs/control.md``).

The reference is real-env DDPG in the ``tl-control`` record (``results/records.json``, data
``results/tl-control/results.json``: ``real_curves.success["real env"]``, 20 evaluation
episodes per iteration of 600 transitions): in the record this constant was taken from
(2026-12-16) the five runs first reached 90 % success at iterations 7, 10, 18, 7 and 8, mean
10 → ≈ 6 000 real transitions (:data:`DDPG_TRANSITIONS_TO_90`); in the current one (2026-12-25,
another machine) at 9, 14, 12, 9 and 8, mean 10.4 → ≈ 6 200, the same to within one
iteration. It is a documented constant, not read at run time (the
record lives in the repository, not beside an installed library), and it is context in the
measured text only, never part of the verdict.

The planner: CEM with 300 samples × 4 iterations and a **horizon of 10** steps
(:class:`~frugalrl.control.PlannerConfig`'s default is 60). The horizon is the one setting
chosen here, and it was chosen before this experiment's full run, on indicative runs with seeds
0-2 (linear LS from 20 rows × 5 episodes: 15/15 real successes at horizon 10, against 3/10 at
the default 60, the 20-40 % of ``benchmarks/control_budget.py mc-static`` in
``docs/control.md``): on a model fitted to a few rows near the valley floor, a long horizon
plans through the model's wrong hill (the linear model's restoring force keeps growing, so no
60-step plan reaches the goal in it), while a short one with the height terminal value simply
pumps. Set ``horizon = 60`` to see the default planner's result.

Cost, measured here (one core, ``OMP_NUM_THREADS=1``, the machine shared with two long runs,
load ≈ 4.4 on 2 cores; seed 0, L = 20, 1 episode): with the default planner (horizon 60)
``mlp_delta_small`` took 59 s for a failing 999-step episode (55 ms per control step),
``linear`` 12.8 s failing (11 ms per step), the wrong ``simulator`` alone 17 s failing,
``simulator+correction`` 3.7 s for a 140-step success. At horizon 10 a control step is ≈ 6×
cheaper (linear LS: 10.3 ms per step measured with 300 × 4 on the busy machine; most episodes
end at the goal after 120-210 steps), so the default grid (13 units per seed × 5 seeds ×
``episodes`` 10) is estimated at well under an hour on one core. The ``--quick`` preset
(L = 20, 1 episode, 2 seeds, horizon 10 × 20 samples × 1 iteration) takes ≈ 13 s.

Checked against the benchmark (same seeds): ``--set arms=linear --set real_sizes=20 --set
horizon=60 --seeds 2`` gives 3/10 real successes, ``benchmarks/control_budget.py
mc-static``'s 1/5 and 2/5.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from frugalrl.config import Count, PositiveFloat, Rows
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
from frugalrl.experiments.transfer_common import settings_note
from frugalrl.experiments.verdicts import Verdict

if TYPE_CHECKING:
    from frugalrl.data.types import Triplets
    from frugalrl.models.predictors import Predictor

__all__ = [
    "ARMS",
    "DDPG_TRANSITIONS_TO_90",
    "ENV_ID",
    "SIMULATOR_ARMS",
    "TARGET_ONLY_ARMS",
    "ControlBudgetConfig",
    "ControlBudgetStats",
    "ControlBudgetVerdict",
    "control_budget_verdict",
]

ENV_ID = "MountainCarContinuous-v0"
ArmName = Literal["linear", "mlp_delta_small", "simulator", "simulator+correction"]
ARMS: tuple[str, ...] = ("linear", "mlp_delta_small", "simulator", "simulator+correction")
"""The planning models, in table order (module docstring)."""
TARGET_ONLY_ARMS: tuple[str, ...] = ("linear", "mlp_delta_small")
"""Arms built from the L real rows alone."""
SIMULATOR_ARMS: tuple[str, ...] = ("simulator", "simulator+correction")
"""Arms that use the wrong simulator: extra information beyond the real rows."""
ARM_TITLES = {
    "linear": "linear LS (target only)",
    "mlp_delta_small": "small Δs MLP (target only)",
    "simulator": "wrong simulator alone (0 real rows)",
    "simulator+correction": "wrong simulator + linear correction",
}
AIM_SUCCESS = 0.95
"""The aim (issue 16): real success ≥ this ..."""
AIM_MAX_ROWS = 50
"""... from at most this many real transitions."""
REACH_SUCCESS = 0.9
"""The level of "real transitions to reach it" (issue 16's ≥ 90 %), also DDPG's reference."""
DDPG_TRANSITIONS_TO_90 = 6000
"""Real transitions real-env DDPG needed to first reach 90 % real success, from the
``tl-control`` record (mean over its 5 runs of the first iteration at ≥ 90 %, 10, × 600
transitions per iteration; 10.4 in the current record; module docstring). Context in the
measured text, not in the verdict."""


@dataclass(frozen=True)
class ControlBudgetConfig:
    """Settings of ``control-budget`` (issue 16 item 4; no thesis figure)."""

    arms: tuple[ArmName, ...] = ARMS  # type: ignore[assignment]
    """Planning models (:data:`ARMS`): ``linear``, ``mlp_delta_small`` (target only),
    ``simulator`` (the wrong simulator alone, 0 real rows), ``simulator+correction``."""
    real_sizes: tuple[Rows, ...] = (20, 50, 100, 300)
    """Real random-exploration rows ``L`` (x axis), strictly increasing; the ``simulator`` arm
    uses none and runs once per seed."""
    episodes: Count = 10
    """Real MPC episodes per unit (the same seeded starts for every arm of a seed): 5 seeds ×
    10 = 50 per arm and L, the issue's count."""
    shaping: Literal["none", "height", "energy"] = "height"
    """The planning task's shaping (:func:`frugalrl.models.task_for`); recorded as the task's
    objective in the results."""
    sim_power: PositiveFloat = 0.0025
    """Engine power of the wrong simulator (the real env's is 0.0015)."""
    exploration_episode_length: Count = 10
    """Steps per random-exploration episode of the real rows (uniform actions from the env's
    reset)."""
    horizon: Count = 10
    """CEM planning horizon; ``PlannerConfig``'s default is 60, which plans through a few-row
    model's wrong hill (module docstring: chosen on seeds 0-2 before the full run)."""
    samples: Count = 300
    """CEM candidate sequences per iteration (``PlannerConfig``'s default); the elites are a
    tenth of them (30 by default, as ``PlannerConfig``)."""
    iterations: Count = 4
    """CEM refinements per control step (``PlannerConfig``'s default)."""

    def __post_init__(self) -> None:
        if not self.arms:
            raise ConfigError("arms must name at least one arm")
        if len(set(self.arms)) != len(self.arms):
            raise ConfigError(f"arms must not repeat: {self.arms!r}")
        unknown = [a for a in self.arms if a not in ARMS]
        if unknown:
            raise ConfigError(f"unknown arms {unknown!r}; use some of {list(ARMS)}")
        sizes = list(self.real_sizes)
        if not sizes or sizes != sorted(set(sizes)):
            raise ConfigError(f"real_sizes must be strictly increasing: {self.real_sizes!r}")
        if self.samples < 2:
            raise ConfigError("samples must be >= 2 (CEM keeps a tenth of them as elites)")

    def planner(self) -> Any:
        """The :class:`~frugalrl.control.PlannerConfig` of every arm (CEM)."""
        from frugalrl.control import PlannerConfig

        return PlannerConfig(
            planner="cem",
            horizon=self.horizon,
            samples=self.samples,
            iterations=self.iterations,
            elites=max(1, self.samples // 10),
        )


# --------------------------------------------------------------------------------------------
# one unit


def _units(config: ControlBudgetConfig, seeds: Sequence[int]) -> list[Unit]:
    units = []
    for arm in config.arms:
        sizes = [0] if arm == "simulator" else list(config.real_sizes)
        for L in sizes:
            for s in seeds:
                units.append(
                    Unit(key=f"arm={arm}/L={L}/seed={s}", seed=s, params={"arm": arm, "L": L})
                )
    return units


def _model(config: ControlBudgetConfig, arm: str, rows: Triplets | None, seed: int) -> Predictor:
    """The planning model of ``arm`` from the real ``rows`` (None for the simulator alone)."""
    from frugalrl.envs import MountainCarSim

    if arm == "simulator":
        return MountainCarSim(config.sim_power)
    assert rows is not None
    if arm == "simulator+correction":
        from frugalrl.transfer import fit_source_correction

        return fit_source_correction(MountainCarSim(config.sim_power), rows)
    from frugalrl.models import NetworkConfig, PredictorSpec, TransitionModelConfig, fit_predictor

    spec = (
        PredictorSpec("linear")
        if arm == "linear"
        else PredictorSpec(
            "mlp_delta",
            transition=TransitionModelConfig(
                network=NetworkConfig(branch_hidden=(32,), trunk_hidden=(64,)), torch_threads=1
            ),
        )
    )
    return fit_predictor(spec, rows, seed=seed, task=ENV_ID)


def _run_unit(config: ControlBudgetConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    # gymnasium, torch and the planners load when a unit runs, not on `frugalrl list`
    import gymnasium as gym

    from frugalrl.control import MPCPolicy, run_episodes, summarize_episodes
    from frugalrl.data.cache import exploration_triplets
    from frugalrl.models import task_for

    t0 = time.perf_counter()
    seed, arm, L = unit.seed, str(unit.params["arm"]), int(unit.params["L"])
    rows = (
        None
        if arm == "simulator"
        else exploration_triplets(
            ENV_ID, L, seed, episode_length=config.exploration_episode_length, use_cache=False
        )
    )
    model = _model(config, arm, rows, seed)
    fit_seconds = time.perf_counter() - t0
    task = task_for(ENV_ID, shaping=config.shaping)
    policy = MPCPolicy(model, task, config.planner(), seed=seed)
    batch = run_episodes(policy, gym.make(ENV_ID), config.episodes, seed=1000 + seed)
    s = summarize_episodes(batch, can_terminate=True)
    return {
        "arm": arm,
        "L": L,
        "seed": seed,
        "real_rows": 0 if rows is None else len(rows),
        "objective": task.objective,
        "episodes": s["episodes"],
        "success_rate": s["success_rate"],
        "successes": s["successes"],
        "steps": s["steps"],
        "returns": s["returns"],
        "mean_return": s["mean_return"],
        "median_steps": s["median_steps"],
        "plan_ms_median": s["plan_ms_median"],
        "fit_seconds": fit_seconds,
        "seconds": time.perf_counter() - t0,
    }


# --------------------------------------------------------------------------------------------
# the verdict

CI = tuple[float, float | None, float | None]
"""(mean over seeds, 95 % bootstrap CI low, high); no interval (None) with one seed."""


@dataclass(frozen=True)
class ControlBudgetStats:
    """What :func:`control_budget_verdict` uses."""

    success: Mapping[str, Mapping[int, float]]
    """Arm → real transitions used → real success rate over seeds × episodes (the
    ``simulator`` arm at 0)."""
    simulator_arms: tuple[str, ...] = SIMULATOR_ARMS
    """The arms that use a simulator (extra information); every other arm is target only."""


@dataclass(frozen=True)
class ControlBudgetVerdict(Verdict):
    """A :class:`Verdict` with the arms that meet the aim and the fewest transitions to 90 %."""

    meets: Mapping[str, list[int]] = field(default_factory=dict)
    """Arm → the real-transition counts ≤ :data:`AIM_MAX_ROWS` at which its success is ≥
    :data:`AIM_SUCCESS` (empty: never)."""
    fewest_to_90: tuple[str, int, float] | None = None
    """(arm, real transitions, success) of the arm reaching ≥ :data:`REACH_SUCCESS` with the
    fewest real transitions (ties: the higher success), any arm; None if none does."""
    fewest_to_90_target_only: tuple[str, int, float] | None = None
    """The same among the target-only arms."""


def _pct(p: float) -> str:
    return f"{100 * p:.0f} %"


def _fewest(
    success: Mapping[str, Mapping[int, float]], arms: Sequence[str]
) -> tuple[str, int, float] | None:
    hits = [
        (int(n), -float(p), arm)
        for arm in arms
        for n, p in success.get(arm, {}).items()
        if p >= REACH_SUCCESS
    ]
    if not hits:
        return None
    n, neg_p, arm = min(hits)
    return arm, n, -neg_p


def control_budget_verdict(stats: ControlBudgetStats) -> ControlBudgetVerdict:
    """Whether MPC reaches ≥ 95 % real success from ≤ 50 real transitions (issue 16 item 4).

    Rule: an arm *meets the aim* iff its real success rate over seeds × episodes (the point
    value; confidence intervals are not needed for the rule) is ≥ :data:`AIM_SUCCESS` (0.95) at
    some real-transition count ≤ :data:`AIM_MAX_ROWS` (50); the ``simulator`` arm's count is 0.
    ``aim_met`` iff some arm meets it. The simulator arms (:attr:`ControlBudgetStats.
    simulator_arms`) use a simulator — extra information the aim did not assume — so the
    checks report apart ``target_only_meets`` (some arm that is not a simulator arm meets it)
    and ``simulator_arm_meets``. Reported too, not decided on: per group, the arm that reaches
    ≥ :data:`REACH_SUCCESS` (0.9) with the fewest real transitions. ``reproduced`` is None: the
    thesis makes no such claim.
    """
    meets = {
        arm: sorted(int(n) for n, p in by_n.items() if n <= AIM_MAX_ROWS and p >= AIM_SUCCESS)
        for arm, by_n in stats.success.items()
    }
    target_only = [a for a in stats.success if a not in stats.simulator_arms]
    with_sim = [a for a in stats.success if a in stats.simulator_arms]
    checks = {
        "target_only_meets": any(meets[a] for a in target_only),
        "simulator_arm_meets": any(meets[a] for a in with_sim),
    }
    aim_met = checks["target_only_meets"] or checks["simulator_arm_meets"]
    winners = [a for a in stats.success if meets[a]]
    if not aim_met:
        reason = (
            f"no arm reaches ≥ {_pct(AIM_SUCCESS)} real success from ≤ {AIM_MAX_ROWS} real "
            "transitions"
        )
    else:
        tags = [f"{a}{' (uses a simulator)' if a in with_sim else ''}" for a in winners]
        reason = (
            f"≥ {_pct(AIM_SUCCESS)} real success from ≤ {AIM_MAX_ROWS} real transitions: "
            f"{', '.join(tags)}; a target-only arm "
            f"{'does' if checks['target_only_meets'] else 'does not'}"
        )
    return ControlBudgetVerdict(
        reproduced=None,
        aim_met=aim_met,
        reason=reason,
        checks=checks,
        meets=meets,
        fewest_to_90=_fewest(stats.success, list(stats.success)),
        fewest_to_90_target_only=_fewest(stats.success, target_only),
    )


# --------------------------------------------------------------------------------------------
# aggregation: summarize, decide, render


@dataclass(frozen=True)
class ControlBudgetSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    arms: list[str]
    """The configured arms that have results, in :attr:`ControlBudgetConfig.arms` order."""
    n_seeds: int
    """The fewest seeds of any (arm, L) group."""
    objective: str
    """The planning task's objective, as the first unit recorded it."""
    success: Mapping[str, dict[int, CI]]
    """Arm → real transitions used → real success (mean over seeds, 95 % bootstrap CI)."""
    success_per_seed: Mapping[str, dict[str, list[float]]]
    """Arm → real transitions used (as a string) → the per-seed success rates."""
    rows: Sequence[tuple[Any, ...]]
    """The ``success`` table: one row per (arm, L) (seeds, episodes, successes, success with
    its CI, median steps, mean return, median planning time)."""
    curves: Mapping[str, CurveStats]
    """Arm title → real success against real transitions, over the seeds that ran every L (the
    arms that use real rows)."""
    levels: Mapping[str, float]
    """Arm title → its real success, for the arms that use no real rows (the ``simulator``)."""
    real_sizes: list[int]
    """The real-transition counts > 0 that have results (the figure's x ticks)."""
    unit_seconds: Mapping[str, Any]
    """Unit key → its run time in seconds."""

    def verdict_stats(self) -> ControlBudgetStats:
        """The numbers :func:`control_budget_verdict` decides on (the point success rates)."""
        return ControlBudgetStats(
            success={a: {n: c[0] for n, c in by.items()} for a, by in self.success.items()}
        )


def _group_row(arm: str, n_real: int, runs: Sequence[UnitResult], ci: CI) -> tuple[Any, ...]:
    """The ``success`` table's row of one (arm, L) group."""
    steps = [s for r in runs for s in r["steps"]]
    return (
        arm,
        n_real,
        len(runs),
        sum(int(r["episodes"]) for r in runs),
        sum(int(r["successes"]) for r in runs),
        *ci,
        float(np.median(steps)),
        float(np.mean([r["mean_return"] for r in runs])),
        float(np.median([r["plan_ms_median"] for r in runs])),
    )


def _success_curve(
    arm: str, xs: Sequence[int], groups: Mapping[tuple[str, int], Sequence[UnitResult]]
) -> CurveStats | None:
    """``arm``'s success against real transitions ``xs`` over the seeds that ran every L (None:
    no seed did)."""
    by_seed: dict[int, dict[int, float]] = {}
    for (a, _), runs in groups.items():
        if a == arm:
            for r in runs:
                by_seed.setdefault(int(r["seed"]), {})[int(r["real_rows"])] = float(
                    r["success_rate"]
                )
    complete = [by_seed[sd] for sd in sorted(by_seed) if len(by_seed[sd]) == len(xs)]
    if not complete:
        return None
    return CurveStats.from_runs(
        [np.asarray(xs, dtype=np.float64)] * len(complete),
        [np.asarray([c[n] for n in xs]) for c in complete],
        allow_single=True,
        bounds=(0.0, 1.0),
    )


def summarize(
    config: ControlBudgetConfig, results: Mapping[str, UnitResult]
) -> ControlBudgetSummary:
    """Real success per (arm, L) over seeds with its CI, the table rows and the curves."""
    groups: dict[tuple[str, int], list[UnitResult]] = {}
    for r in results.values():
        groups.setdefault((str(r["arm"]), int(r["L"])), []).append(r)
    arms: list[str] = [a for a in config.arms if any(k[0] == a for k in groups)]
    success: dict[str, dict[int, CI]] = {}
    per_seed: dict[str, dict[str, list[float]]] = {}
    rows: list[tuple[Any, ...]] = []
    for arm in arms:
        success[arm] = {}
        per_seed[arm] = {}
        for L in sorted(n for a, n in groups if a == arm):
            runs = groups[(arm, L)]
            rates = [float(r["success_rate"]) for r in runs]
            n_real = int(runs[0]["real_rows"])
            ci = seed_ci(rates)
            success[arm][n_real] = ci
            per_seed[arm][str(n_real)] = rates
            rows.append(_group_row(arm, n_real, runs, ci))
    curves: dict[str, CurveStats] = {}
    levels: dict[str, float] = {}
    for arm in arms:
        xs = sorted(success[arm])
        if xs == [0]:  # the simulator alone: no real rows, a level line on a log axis
            levels[ARM_TITLES[arm]] = success[arm][0][0]
            continue
        curve = _success_curve(arm, xs, groups)
        if curve is not None:
            curves[ARM_TITLES[arm]] = curve
    return ControlBudgetSummary(
        arms=arms,
        n_seeds=min(len(v) for v in groups.values()),
        objective=next(iter(results.values()))["objective"],
        success=success,
        success_per_seed=per_seed,
        rows=rows,
        curves=curves,
        levels=levels,
        real_sizes=sorted({n for by in success.values() for n in by if n > 0}),
        unit_seconds={k: r.get("seconds") for k, r in results.items()},
    )


def decide(config: ControlBudgetConfig, summary: ControlBudgetSummary) -> ControlBudgetVerdict:
    """:func:`control_budget_verdict` on the summary's success rates."""
    return control_budget_verdict(summary.verdict_stats())


_MEASURED = (
    "Fewest real transitions to ≥ {reach} real success: {fewest_any}{fewest_any_simulator}; "
    "{fewest_target_only}; real-env DDPG ≈ {ddpg} (the tl-control record).\n"
    "Real success over {n_seeds} seed(s) × {episodes} episode(s) [{ci_label}]: {per_arm}. "
    "Aim {aim}: {reason}."
)
"""The measured prose; :func:`render` fills it."""

_SIMULATOR_FIRST = " — a simulator arm (extra information)"
"""Appended to the fewest-transitions arm when it uses a simulator."""

_NOTES = (
    "Real success is the fraction of real MountainCarContinuous-v0 episodes (at most 999 "
    "steps) that reach the goal, over {n_seeds} seed(s) × {episodes} episode(s); "
    "intervals are 95 % percentile-bootstrap CIs over the per-seed rates. The simulator arms "
    "use MountainCarSim with engine power {sim_power} (the real env's is 0.0015): "
    "information beyond the real rows, so the verdict reports target-only arms apart. The "
    "planner is CEM, horizon {horizon}, {samples} samples × {iterations} iterations; the "
    "objective is `{objective}`. The DDPG reference (≈ {ddpg} real transitions to 90 %) is the "
    "tl-control record's, a documented constant (module docstring), not part of the verdict."
)
"""The notes; :func:`render` fills them (after the settings caveat, if any)."""

_TABLE_HEADER = (
    "arm",
    "real_transitions",
    "seeds",
    "episodes",
    "successes",
    "success",
    "lo",
    "hi",
    "median_steps",
    "mean_return",
    "plan_ms_median",
)


def _fmt_ci(c: CI) -> str:
    if c[1] is None or c[2] is None:
        return f"{c[0]:.0%}"
    return f"{c[0]:.0%} [{c[1]:.0%}, {c[2]:.0%}]"


def _reach_text(hit: tuple[str, int, float] | None, group: str) -> str:
    if hit is None:
        return f"{group}: none"
    arm, n, p = hit
    return f"{group}: {arm} from {n} real transitions ({_pct(p)})"


def _arm_success_text(arm: str, by_n: Mapping[int, CI]) -> str:
    """One arm's real success at every real-transition count, for the measured prose."""
    return f"{arm}: " + ", ".join(f"{n} rows {_fmt_ci(c)}" for n, c in sorted(by_n.items()))


def _measured(
    config: ControlBudgetConfig, summary: ControlBudgetSummary, verdict: ControlBudgetVerdict
) -> str:
    """The measured prose: the fewest-transitions arms first, then every arm's success."""
    fewest = verdict.fewest_to_90
    return _MEASURED.format(
        reach=_pct(REACH_SUCCESS),
        fewest_any=_reach_text(fewest, "any arm"),
        fewest_any_simulator=_SIMULATOR_FIRST if fewest and fewest[0] in SIMULATOR_ARMS else "",
        fewest_target_only=_reach_text(verdict.fewest_to_90_target_only, "target only"),
        ddpg=f"{DDPG_TRANSITIONS_TO_90:,}".replace(",", " "),
        n_seeds=summary.n_seeds,
        episodes=config.episodes,
        ci_label=seed_ci_label(summary.n_seeds) if summary.n_seeds > 1 else "one seed: no CI",
        per_arm="; ".join(_arm_success_text(arm, summary.success[arm]) for arm in summary.arms),
        aim="met" if verdict.aim_met else "not met",
        reason=verdict.reason,
    )


def _figure(summary: ControlBudgetSummary) -> Any:
    """Real success against real transitions (log x), with the DDPG reference."""
    from matplotlib.ticker import NullFormatter

    levels = dict(summary.levels)
    fig = band_figure(
        [
            (
                f"{ENV_ID}\nplans on {summary.objective.removeprefix(ENV_ID + ' ')}",
                dict(summary.curves),
                "real transitions",
                "real success",
            )
        ],
        hlines=[levels],
        suptitle="MPC: real success vs real transitions (log x)",
    )
    for ax in getattr(fig, "axes", []):
        for line in ax.get_lines():
            if line.get_label() not in levels:
                line.set_marker("o")  # one L is a single point
        ax.axvline(
            DDPG_TRANSITIONS_TO_90,
            color="grey",
            ls=":",
            lw=1,
            label=f"real-env DDPG to 90 % (≈ {DDPG_TRANSITIONS_TO_90}, tl-control)",
        )
        ax.set_xscale("log")
        ticks = [*summary.real_sizes, DDPG_TRANSITIONS_TO_90]
        ax.set_xticks(ticks, [str(t) for t in ticks])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=7, loc="center right")
    return fig


def _hit_list(hit: tuple[str, int, float] | None, n: int) -> list[Any] | None:
    """The first ``n`` entries of a fewest-transitions hit as a list (None: no hit)."""
    return None if hit is None else list(hit[:n])


def _key_numbers(summary: ControlBudgetSummary, verdict: ControlBudgetVerdict) -> dict[str, Any]:
    """Success at 0, 20, 50 and the largest L per arm, the fewest-transitions arms, the aim."""
    key_numbers: dict[str, Any] = {}
    shown = (0, 20, 50, max(summary.real_sizes, default=0))
    for arm in summary.arms:
        for n, c in sorted(summary.success[arm].items()):
            if n in shown:
                key_numbers[f"{arm}: real success from {n} rows"] = round(c[0], 3)
    key_numbers["fewest real transitions to 90 % (any arm)"] = _hit_list(verdict.fewest_to_90, 2)
    key_numbers["fewest real transitions to 90 % (target only)"] = _hit_list(
        verdict.fewest_to_90_target_only, 2
    )
    key_numbers["target-only arm meets ≥ 95 % from ≤ 50"] = verdict.checks["target_only_meets"]
    key_numbers["simulator arm meets ≥ 95 % from ≤ 50"] = verdict.checks["simulator_arm_meets"]
    return key_numbers


def _results(
    config: ControlBudgetConfig, summary: ControlBudgetSummary, verdict: ControlBudgetVerdict
) -> dict[str, Any]:
    """``results.json``'s key results."""
    return {
        "env": ENV_ID,
        "arms": summary.arms,
        "real_sizes": [int(L) for L in config.real_sizes],
        "objective": summary.objective,
        "sim_power": config.sim_power,
        "episodes_per_unit": config.episodes,
        "success": {
            arm: {str(n): list(c) for n, c in sorted(by.items())}
            for arm, by in summary.success.items()
        },
        "success_per_seed": dict(summary.success_per_seed),
        "meets_aim_at": dict(verdict.meets),
        "fewest_to_90": _hit_list(verdict.fewest_to_90, 3),
        "fewest_to_90_target_only": _hit_list(verdict.fewest_to_90_target_only, 3),
        "target_only_meets_aim": verdict.checks["target_only_meets"],
        "simulator_arm_meets_aim": verdict.checks["simulator_arm_meets"],
        "aim_met": verdict.aim_met,
        "ddpg_transitions_to_90_reference": DDPG_TRANSITIONS_TO_90,
        "unit_seconds": dict(summary.unit_seconds),
    }


def render(
    config: ControlBudgetConfig, summary: ControlBudgetSummary, verdict: ControlBudgetVerdict
) -> Outcome:
    """The success figure and table, key numbers, the measured prose and the notes."""
    notes = _NOTES.format(
        n_seeds=summary.n_seeds,
        episodes=config.episodes,
        sim_power=config.sim_power,
        horizon=config.horizon,
        samples=config.samples,
        iterations=config.iterations,
        objective=summary.objective,
        ddpg=DDPG_TRANSITIONS_TO_90,
    )
    caveat = settings_note(config)
    return Outcome(
        results=_results(config, summary, verdict),
        measured=_measured(config, summary, verdict),
        figures={"control_budget": _figure(summary)},
        tables={"success": (_TABLE_HEADER, list(summary.rows))},
        key_numbers=_key_numbers(summary, verdict),
        reproduced=verdict.reproduced,
        notes=caveat + " " + notes if caveat else notes,
    )


register(
    Experiment(
        name="control-budget",
        title="Model-predictive control: real success per real transition (Mountain Car)",
        thesis_ref="issue 16 item 4, not in the thesis",
        claim="CEM model-predictive control on a model of L ≤ 50 real random-exploration "
        "transitions of MountainCarContinuous-v0 reaches the goal in ≥ 95 % of real episodes "
        "(the arms that use a wrong simulator are reported apart from the target-only ones).",
        config_cls=ControlBudgetConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "real_sizes": (20,),
            "episodes": 1,
            "horizon": 10,
            "samples": 20,
            "iterations": 1,
        },
        default_seeds=5,
        quick_seeds=2,
    )
)
