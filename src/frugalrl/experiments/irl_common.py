"""Shared pieces of the sample-aware IRL experiments (thesis §3.4.3, Figs 3.1-3.6).

- :data:`LANDSCAPE_VARIANTS`: the named interpretations of the Fig 3.1 setting (``docs/irl.md``):
  ``"literal"`` (the text as printed: ψ = [s², a², sa], π_η(s) = ηs, a sum with one 2(ε₁+ε₂),
  W₂, action-noise std 0.05) and the exact-representation variants (ψ with linear and constant
  terms and a learner with an offset, so that ψ represents ``Q_x̄^{π^E}`` exactly);
- :func:`solve_scalar_irl`: the IRL reward of §3.4.3.1 (grid of Fig 3.1, then the outer loop 3.57)
  solved from a seeded ``D_LSTD``/``D_IRL``;
- bookkeeping of learning curves: :func:`samples_to_reach` (first sample count from which a curve
  stays within a relative tolerance of a target), :func:`find_crossover` (where one curve
  overtakes another for good), :func:`curves_table` (CSV rows of every curve) and
  :func:`ci_text`;
- :func:`scalar_reinforce_objective` / :func:`scalar_reinforce_optimum`: the exact expected
  REINFORCE objective ``J_H(η)`` of the scalar LQG with a Gaussian policy ``N(ηs, σ²)``, whose
  maximizer is where REINFORCE with horizon ``H`` converges (it is not the expert's gain for a
  short ``H``: Fig 3.3's point).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.config import (
    Count,
    Discount,
    GridSize,
    LearningRate,
    NonNegativeFloat,
    Samples,
    StdDev,
    UnitFraction,
    check_memory,
)
from frugalrl.envs.lqg import BatchedLQG, LQGSystem
from frugalrl.errors import ConfigError, ParameterError, ShapeError
from frugalrl.evaluation.stats import CurveStats, seed_ci, seed_ci_label
from frugalrl.irl import (
    IRLResult,
    LearnedReward,
    potential_grid,
    scalar_lqg_irl_problem,
    solve_irl_grid_refine,
)
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import ReinforceConfig, RewardFn, reinforce

__all__ = [
    "LANDSCAPE_VARIANTS",
    "VARIANT_LABELS",
    "Crossover",
    "ScalarReinforceFields",
    "StateActionReward",
    "check_variants",
    "ci_text",
    "curves_table",
    "find_crossover",
    "fmt_samples",
    "interval",
    "run_scalar_reinforce",
    "samples_to_reach",
    "scalar_reinforce_objective",
    "scalar_reinforce_optimum",
    "solve_scalar_irl",
]

_LITERAL: dict[str, Any] = {"preset": "thesis-literal"}

_EXACT: dict[str, Any] = {
    **_LITERAL,
    "psi_linear": True,
    "psi_constant": True,
    "policy_offset": True,
    "distance": "w2_squared",
}

LANDSCAPE_VARIANTS: dict[str, dict[str, Any]] = {
    "literal": dict(_LITERAL),
    "exact_repr": dict(_EXACT),
    "exact_repr_mean": {**_EXACT, "aggregate": "mean"},
    "mean": {**_LITERAL, "aggregate": "mean"},
    "per_state": {**_LITERAL, "slack": "per_state"},
    "w2_squared": {**_LITERAL, "distance": "w2_squared"},
    "noise_variance": {**_LITERAL, "noise_is_variance": True},
    "psi_affine": {**_LITERAL, "psi_linear": True, "psi_constant": True},
    "q_feature_expert": {**_LITERAL, "q_feature_policy": "expert"},
}
"""Interpretations of the Fig 3.1 setting (keyword arguments of
:func:`frugalrl.irl.scalar_lqg_irl_problem`); ``docs/irl.md`` measures each one. Every variant
starts from the ``thesis-literal`` preset (the reproduction experiments request it explicitly; the
library default is ``recover-expert``), so their results do not depend on the library default."""

VARIANT_LABELS: dict[str, str] = {
    "literal": "literal (ψ=[s²,a²,sa], π=ηs, sum, W₂)",
    "exact_repr": "exact repr. (ψ lin+const, π=η[s;1], W₂²)",
    "exact_repr_mean": "exact repr. + mean over D_IRL",
    "mean": "mean over D_IRL",
    "per_state": "per-state slack",
    "w2_squared": "W₂²",
    "noise_variance": "N(0, 0.05) as a variance",
    "psi_affine": "ψ lin+const, π=ηs",
    "q_feature_expert": "Q_x̄ of π^E itself",
}
"""Short human labels of :data:`LANDSCAPE_VARIANTS` for figures and tables."""


def check_variants(names: Sequence[str], *, field: str = "variants") -> None:
    """Raise :class:`ConfigError` unless every name is a key of :data:`LANDSCAPE_VARIANTS`."""
    if not names:
        raise ConfigError(f"{field} must name at least one variant")
    for name in names:
        if name not in LANDSCAPE_VARIANTS:
            raise ConfigError(
                f"unknown {field} entry {name!r}; known: {', '.join(LANDSCAPE_VARIANTS)}"
            )
    if len(set(names)) != len(names):
        raise ConfigError(f"{field} lists a variant twice: {list(names)}")


# -- the IRL reward of §3.4.3.1 ----------------------------------------------------------------


def solve_scalar_irl(
    rng: np.random.Generator,
    *,
    goal: float = 0.0,
    variant: str = "literal",
    n_gammas: int = 100,
    n_theta0: int = 101,
    gamma_max: float = 0.99,
    **problem_kwargs: Any,
) -> IRLResult:
    """Solve (3.55) on the scalar LQG of §3.4.3.1 from data drawn with ``rng``.

    The Fig 3.1 problem at goal ``x̄`` (:func:`frugalrl.irl.scalar_lqg_irl_problem` with the
    keyword arguments of :data:`LANDSCAPE_VARIANTS` ``[variant]`` and ``problem_kwargs``) is
    evaluated on the grid ``n_gammas`` discounts in ``[0, γ_max]`` × ``n_theta0`` values of θ₀
    (Fig 3.1's grid), then refined by the outer loop (3.57) from the grid minimum
    (:func:`frugalrl.irl.solve_irl_grid_refine`).
    """
    problem = scalar_irl_problem(
        rng, goal=goal, variant=variant, gamma_max=gamma_max, **problem_kwargs
    )
    return solve_on_grid(problem, n_gammas=n_gammas, n_theta0=n_theta0, gamma_max=gamma_max)


def scalar_irl_problem(
    rng: np.random.Generator,
    *,
    goal: float = 0.0,
    variant: str = "literal",
    gamma_max: float = 0.99,
    **problem_kwargs: Any,
) -> Any:
    """The Fig 3.1 problem of :func:`solve_scalar_irl`, drawn with ``rng`` (its demonstrations
    also serve the baselines, e.g. behavioural cloning)."""
    check_variants([variant], field="variant")
    kwargs = {**LANDSCAPE_VARIANTS[variant], **problem_kwargs}
    return scalar_lqg_irl_problem(goal, rng=rng, gamma_max=gamma_max, **kwargs)


def behavioural_cloning_gain(problem: Any) -> float:
    """The baseline a user tries first: the least-squares gain of a linear policy fitted to the
    problem's own demonstrations (``D_LSTD``), with 0 environment samples."""
    from frugalrl.irl.baselines import behavioural_cloning, demonstrations_from_problem

    demos = demonstrations_from_problem(problem)
    fit = behavioural_cloning(
        demos.states.reshape(-1, demos.states.shape[-1]),
        demos.actions.reshape(-1, demos.actions.shape[-1]),
    )
    return float(fit.weights[0, 0])


def solve_on_grid(
    problem: Any, *, n_gammas: int = 100, n_theta0: int = 101, gamma_max: float = 0.99
) -> IRLResult:
    """Fig 3.1's grid of ``n_gammas`` discounts × ``n_theta0`` values of θ₀, then the outer loop
    (3.57) from the grid minimum."""
    grid = potential_grid(
        problem, np.linspace(0.0, gamma_max, n_gammas), np.linspace(0.0, 1.0, n_theta0)
    )
    return solve_irl_grid_refine(problem, grid=grid)


@dataclass(frozen=True, eq=False)
class StateActionReward:
    """A reward ``r(s, a)`` in the batched ``reward_fn(obs, act, next_obs)`` form REINFORCE and
    :class:`frugalrl.envs.RewardFunctionWrapper` take (``next_obs`` is ignored)."""

    reward: LearnedReward
    """The learned reward ``φ(s, a)ᵀθ`` (its ``gamma`` is the discount to learn with)."""

    def __call__(self, obs: FloatArray, act: FloatArray, next_obs: FloatArray) -> FloatArray:
        """Rewards (n,) of a batch."""
        return self.reward(obs, act)


# -- learning-curve bookkeeping ----------------------------------------------------------------


def samples_to_reach(samples: ArrayLike, values: ArrayLike, target: float, rel_tol: float) -> float:
    """The first sample count from which ``|v - target| ≤ rel_tol·|target|`` at every later point.

    ``samples`` (k,) are increasing sample counts and ``values`` (k,) the curve there (e.g. the
    learned policy parameter). Returns ``inf`` when the last point is outside the band (the curve
    does not stay within tolerance by the end of the budget).
    """
    s = as_float_array("samples", samples, ndim=1, allow_empty=False)
    v = as_float_array("values", values, ndim=1)
    if v.shape != s.shape:
        raise ShapeError(f"samples has shape {s.shape} but values has shape {v.shape}")
    if not (math.isfinite(rel_tol) and rel_tol > 0):
        raise ParameterError(f"rel_tol must be a finite number > 0, got {rel_tol!r}")
    if s.size > 1 and np.any(np.diff(s) < 0):
        raise ParameterError("samples must be non-decreasing")
    inside = np.abs(v - float(target)) <= rel_tol * abs(float(target))
    if not inside[-1]:
        return math.inf
    outside = np.flatnonzero(~inside)
    return float(s[0] if outside.size == 0 else s[outside[-1] + 1])


CrossoverKind = Literal["crossover", "never_overtakes", "never_behind"]


@dataclass(frozen=True)
class Crossover:
    """Where curve ``other`` overtakes curve ``lead`` for good (:func:`find_crossover`)."""

    kind: CrossoverKind
    """``"crossover"``: ``other`` is behind at some point and ahead (or level) from
    :attr:`x` to the end; ``"never_overtakes"``: ``other`` is behind at the end;
    ``"never_behind"``: ``other`` is never behind ``lead``."""
    x: float | None
    """Sample count of the last crossing (linear interpolation between grid points) for
    ``"crossover"``; None otherwise."""
    lead_max_gap: float
    """Largest ``lead - other`` on the grid (how far ``lead`` was ahead at best; ≤ 0 if never)."""

    def describe(self, lead: str, other: str) -> str:
        """A short sentence, e.g. ``"real overtakes IRL for good at ≈ 5 300 samples"``."""
        if self.kind == "crossover":
            assert self.x is not None
            return f"{other} overtakes {lead} for good at ≈ {fmt_samples(self.x)} samples"
        if self.kind == "never_overtakes":
            return f"{other} does not overtake {lead} within the budget"
        return f"{other} is never behind {lead}"


def find_crossover(
    x: ArrayLike, lead: ArrayLike, other: ArrayLike, *, atol: float = 0.0
) -> Crossover:
    """Where curve ``other`` overtakes curve ``lead`` for good (higher is better).

    Both curves are on the common grid ``x`` (e.g. mean returns of two rewards against samples,
    :class:`~frugalrl.evaluation.CurveStats` on one grid). A point counts as "behind" when
    ``other < lead - atol``. The crossing is the last one from behind to level-or-ahead, placed by
    linear interpolation between the two grid points around it.
    """
    xs = as_float_array("x", x, ndim=1, allow_empty=False)
    a = as_float_array("lead", lead, ndim=1)
    b = as_float_array("other", other, ndim=1)
    if a.shape != xs.shape or b.shape != xs.shape:
        raise ShapeError(
            f"x, lead and other need the same shape, got {xs.shape}, {a.shape}, {b.shape}"
        )
    if xs.size > 1 and np.any(np.diff(xs) <= 0):
        raise ParameterError("x must be strictly increasing")
    d = b - a
    gap = float(np.max(a - b))
    behind = d < -abs(atol)
    if behind[-1]:
        return Crossover("never_overtakes", None, gap)
    if not np.any(behind):
        return Crossover("never_behind", None, gap)
    k = int(np.flatnonzero(behind)[-1])
    d0, d1 = float(d[k]), float(d[k + 1])
    frac = (-abs(atol) - d0) / (d1 - d0) if d1 != d0 else 1.0
    frac = min(max(frac, 0.0), 1.0)
    return Crossover("crossover", float(xs[k] + frac * (xs[k + 1] - xs[k])), gap)


def curves_table(
    curves: Mapping[str, CurveStats], *, label: str = "curve"
) -> tuple[tuple[str, ...], list[tuple[Any, ...]]]:
    """CSV rows ``(label, x, mean, lo, hi, n_runs)`` of every curve (long format)."""
    rows: list[tuple[Any, ...]] = []
    for name, c in curves.items():
        for xi, m, lo, hi in zip(c.x, c.mean, c.lo, c.hi, strict=True):
            rows.append((name, float(xi), float(m), float(lo), float(hi), c.n_runs))
    return (label, "samples", "mean", "lo", "hi", "n_runs"), rows


def ci_text(values: ArrayLike, *, digits: int = 3, samples: bool = False) -> str:
    """``"m (95 % bootstrap CI over n seeds lo to hi)"`` over the finite values (just ``"m"`` for
    one value; :func:`~frugalrl.evaluation.stats.seed_ci`); with ``samples=True`` the numbers are
    written as sample counts (:func:`fmt_samples`)."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    v = v[np.isfinite(v)]

    def f(x: float) -> str:
        return fmt_samples(max(x, 0.0)) if samples else f"{x:.{digits}g}"

    if v.size == 0:
        return "n/a"
    if v.size == 1:
        return f(float(v[0]))
    m, lo, hi = interval(v)
    return f"{f(m)} ({seed_ci_label(v.size)} {f(lo)} to {f(hi)})"


def interval(values: ArrayLike) -> tuple[float, float, float]:
    """Mean and the 95 % percentile-bootstrap CI over seeds of the finite values
    (:func:`~frugalrl.evaluation.stats.seed_ci`, seeded, within [min, max]): the one interval
    the IRL summaries print and their verdicts compare. ``(nan, nan, nan)`` without finite
    values, ``(m, -inf, inf)`` for one."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, math.nan
    m, lo, hi = seed_ci(v)
    if lo is None or hi is None:
        return m, -math.inf, math.inf
    return m, lo, hi


def fmt_samples(x: float) -> str:
    """A sample count for sentences: ``"12 300"``, ``"never"`` for inf."""
    if not math.isfinite(x):
        return "never"
    return f"{round(x):,}".replace(",", " ")


# -- the exact REINFORCE objective of the scalar LQG -------------------------------------------


def scalar_reinforce_objective(
    eta: float,
    *,
    horizon: int,
    gamma: float,
    policy_std: float,
    mean_sq_init: float = 1.0 / 3.0,
    a: float = 1.0,
    b: float = 1.0,
    q: float = 1.0,
    r: float = 1.0,
) -> float:
    """``J_H(η) = E Σ_{t<H} γ^t (-q s_t² - r a_t²)`` for ``a_t ~ N(η s_t, σ²)``,
    ``s_{t+1} = a s_t + b a_t`` (no process noise), ``E s_0² = mean_sq_init`` (1/3 for U[-1, 1]).

    With ``m_t = E s_t²``: ``E[-q s² - r a²] = -(q + r η²) m_t - r σ²`` and
    ``m_{t+1} = (a + b η)² m_t + b² σ²``. This is the objective REINFORCE (2.38)-(2.43) with
    horizon ``H`` ascends on the real reward of §3.4.3.1.
    """
    if isinstance(horizon, bool) or int(horizon) < 1:
        raise ParameterError(f"horizon must be an integer >= 1, got {horizon!r}")
    g = check_discount(gamma, allow_one=True)
    m = float(mean_sq_init)
    total = 0.0
    for t in range(int(horizon)):
        total += g**t * (-(q + r * eta**2) * m - r * policy_std**2)
        m = (a + b * eta) ** 2 * m + (b * policy_std) ** 2
    return total


def scalar_reinforce_optimum(
    *,
    horizon: int,
    gamma: float,
    policy_std: float,
    mean_sq_init: float = 1.0 / 3.0,
    a: float = 1.0,
    b: float = 1.0,
    q: float = 1.0,
    r: float = 1.0,
) -> float:
    """The maximizer of :func:`scalar_reinforce_objective` over ``η ∈ [-2/|b|, 2/|b|]``: where
    REINFORCE with horizon ``H`` and policy std ``σ`` converges on the real reward (for H = 2,
    γ = 0.9, σ = 0.3: η ≈ -0.40, far from the expert's -0.588; for large H it tends to it)."""
    bound = 2.0 / max(abs(b), 1e-12)

    def neg(eta: float) -> float:
        return -scalar_reinforce_objective(
            eta,
            horizon=horizon,
            gamma=gamma,
            policy_std=policy_std,
            mean_sq_init=mean_sq_init,
            a=a,
            b=b,
            q=q,
            r=r,
        )

    res = scipy.optimize.minimize_scalar(
        neg, bounds=(-bound, bound), method="bounded", options={"xatol": 1e-8}
    )
    return float(res.x)


# -- REINFORCE on the scalar LQG (Figs 3.2-3.3) -------------------------------------------------


@dataclass(frozen=True)
class ScalarReinforceFields:
    """REINFORCE and IRL settings shared by the scalar-LQG experiments (Figs 3.2 and 3.3).

    The thesis states only "REINFORCE", "20 initial states" and the horizons; the rest are
    choices (``docs/irl.md``): plain gradient steps (2.38) with a step size decaying as
    ``α₀/√(k+1)``, the gradient clipped to norm 1 (the real reward's early gradients are large),
    the variance-minimizing constant baseline, and policy std 0.3 (the mean starts at η = 0).
    """

    sample_budget: Samples = 50_000
    """Learning samples per run (one environment step = one sample)."""
    n_init_states: Count = 20
    """Fixed initial states U[-1, 1], drawn once per run; each update runs one trajectory from
    each ("we randomly select 20 initial states")."""
    policy_std: StdDev = 0.3
    """Std σ of the Gaussian policy N(ηs, σ²)."""
    optimizer: Literal["sgd", "adam"] = "sgd"
    """Update rule: ``sgd`` is (2.38)."""
    learning_rate: LearningRate = 0.1
    """Initial step size α₀."""
    lr_schedule: Literal["constant", "inv_sqrt", "exponential"] = "inv_sqrt"
    """Step-size schedule over updates."""
    max_grad_norm: NonNegativeFloat = 1.0
    """Clip each gradient estimate to this norm (0 disables clipping)."""
    baseline: Literal["optimal", "mean", "none"] = "optimal"
    """REINFORCE baseline."""
    eval_spacing: Samples = 200
    """Approximate number of learning samples between two evaluations of the mean policy."""
    eval_horizon: Count = 50
    """Length of the evaluation rollouts (real reward, discount ``gamma_expert``)."""
    n_eval_states: Count = 50
    """Evaluation initial states (fixed per run, deterministic rollouts)."""
    gamma_expert: Discount = 0.9
    """Discount γ^E of the expert and of the real reward (3.58)."""
    tolerance: UnitFraction = 0.05
    """Relative tolerance around a target gain (the expert's, or the env's optimum)."""
    irl_horizon: Count = 1
    """REINFORCE horizon on the IRL reward (γ* = 0 makes H = 1 exact)."""
    irl_variant: str = "literal"
    """Interpretation of the IRL problem solved for the IRL reward (LANDSCAPE_VARIANTS)."""
    irl_n_gammas: GridSize = 100
    """Discounts of the IRL grid (in [0, 0.99]) before the outer loop refines the minimum."""
    irl_n_theta0: GridSize = 101
    """Values of θ₀ of the IRL grid."""

    def __post_init__(self) -> None:
        check_variants([self.irl_variant], field="irl_variant")
        for name in ("sample_budget", "n_init_states", "eval_spacing", "eval_horizon"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not 0 < self.tolerance < 1:
            raise ConfigError(f"tolerance must lie in (0, 1), got {self.tolerance}")
        self.check_update_budget(self.irl_horizon, "irl_horizon")

    def check_update_budget(self, horizon: int, name: str) -> None:
        """Refuse a ``sample_budget`` below one REINFORCE update at ``horizon`` (the field
        ``name``): ``n_init_states × horizon`` samples; and sizes whose arrays (an update, the
        evaluation rollouts, the IRL grid) do not fit in this machine's memory.

        Raises:
            ConfigError: the budget would not pay for one update, or the arrays would not fit.
        """
        update = self.n_init_states * horizon
        if self.sample_budget < update:
            raise ConfigError(
                f"sample_budget ({self.sample_budget}) is less than one REINFORCE update "
                f"(n_init_states × {name} = {update} samples); raise it"
            )
        check_memory(
            {
                f"n_init_states × {name}": 80.0 * update,
                "n_eval_states × eval_horizon": 80.0 * self.n_eval_states * self.eval_horizon,
                "irl_n_gammas × irl_n_theta0": 64.0 * self.irl_n_gammas * self.irl_n_theta0,
            }
        )

    def reinforce_config(self, *, horizon: int, gamma: float) -> ReinforceConfig:
        """The :class:`~frugalrl.rl.ReinforceConfig` of a run with this horizon and discount."""
        per_update = self.n_init_states * horizon
        return ReinforceConfig(
            sample_budget=self.sample_budget,
            horizon=horizon,
            trajectories_per_update=self.n_init_states,
            gamma=gamma,
            learning_rate=self.learning_rate,
            lr_schedule=self.lr_schedule,
            optimizer=self.optimizer,
            baseline=self.baseline,
            max_grad_norm=self.max_grad_norm if self.max_grad_norm > 0 else None,
            fixed_init_states=self.n_init_states,
            eval_every=max(1, round(self.eval_spacing / per_update)),
            n_eval_states=self.n_eval_states,
            eval_horizon=self.eval_horizon,
            eval_gamma=self.gamma_expert,
        )


def run_scalar_reinforce(
    system: LQGSystem,
    fields: ScalarReinforceFields,
    *,
    horizon: int,
    gamma: float,
    seed: int,
    eval_seed: int,
    reward_fn: RewardFn | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """REINFORCE with ``π_η(s) = N(ηs, σ²)`` from η = 0 on ``system`` (its own reward when
    ``reward_fn`` is None); the curve is evaluated under the system's real reward at γ^E from
    ``n_eval_states`` states U[-1, 1] drawn from ``eval_seed`` (pass the run seed, so that every
    setting of a run is evaluated from the same states).

    Returns ``samples``, ``eta`` and ``eval_return`` arrays of the learning curve.
    """
    eval_states = np.random.default_rng([int(eval_seed), 31337]).uniform(
        -1.0, 1.0, size=(fields.n_eval_states, system.state_dim)
    )
    res = reinforce(
        BatchedLQG(system),
        LinearGaussianPolicy(1, 1, std=np.full(1, fields.policy_std)),
        fields.reinforce_config(horizon=horizon, gamma=gamma),
        seed=seed,
        reward_fn=reward_fn,
        eval_states=eval_states,
        progress=progress,
    )
    return {
        "samples": res.curve.samples.astype(np.float64),
        "eta": np.asarray(res.curve.params[:, 0], dtype=np.float64),
        "eval_return": np.asarray(res.curve.eval_return, dtype=np.float64),
    }


def select_runs(results: Mapping[str, Any], **match: Any) -> list[Any]:
    """The unit results whose fields equal ``match`` (e.g. ``reward="irl"``), sorted by the seed
    in their unit key (``.../seed=N``)."""
    items = [
        (int(k.rsplit("seed=", 1)[1]), r)
        for k, r in results.items()
        if all(r[f] == v for f, v in match.items())
    ]
    return [r for _, r in sorted(items, key=lambda t: t[0])]


def curve_at(c: CurveStats, x: float) -> tuple[float, float, float]:
    """Mean and 95 % percentile-bootstrap CI over runs (:func:`interval`) of a curve read at
    ``x`` (interpolated); a single run gives an infinite interval."""
    vals = np.array([np.interp(x, c.x, v) for v in c.values])
    return interval(vals)
