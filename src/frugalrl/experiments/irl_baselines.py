"""``irl-baselines``: sample-aware IRL beside the baselines a user tries first (thesis §3.2, §3.4;
issue 9; SPEC §5, §7).

Every method sees the same expert demonstrations (``D_LSTD`` of
:func:`~frugalrl.irl.lqg_irl_problem`: 40 trajectories of 5 steps from U[-1, 1], action noise
std 0.05) and the same reward features ``φ = [r₀, Q_x̄^{π^E}]``; every learned reward ``(θ, γ)``
is handed to the same forward learner, REINFORCE with a Gaussian policy linear in the state
(η = 0 at the start, 20 fixed initial states, horizon 1 for γ = 0 and up to ``max_horizon``
otherwise), in the deployment environment. Methods (:mod:`frugalrl.irl.baselines`):

- ``sample_aware``: (3.55) solved on Fig 3.1's grid then refined (3.57), requested explicitly in
  the expert-recovering formulation (ψ with linear and constant terms, affine inner learner,
  W₂²), so the code is independent of the library default;
- ``sample_aware_demos``: the same, when only demonstrations exist: the expert ``π^E`` and the
  feature ``Q_x̄^{π^E}`` come from the least-squares fit of the demonstrations instead of the true
  expert (``sample_aware`` gets ``Q_x̄^{π^E}`` in closed form from the true expert, as in the
  thesis: information the demonstrations alone do not carry);
- ``bc``: least-squares behavioural cloning of a linear policy (0 forward samples);
- ``girl`` / ``sigma_girl``: weights that make the BC policy's G(PO)MDP gradient vanish, γ = γ^E;
- ``al_projection`` / ``al_max_margin``: Abbeel & Ng with the exact LQ oracle (the model is
  known to this baseline), the reward of the iterate closest to ``μ_E``;
- ``maxent``: linear-quadratic MaxEnt IRL (model-based), γ = γ^E;
- ``real_reward``: the true reward ``r₀`` with γ^E (a reference, not an IRL method).

Cases: ``scalar`` (Fig 3.3's system), ``perturbed`` (rewards learned in the scalar LQG, learned
from in A × 0.85, Fig 3.2), ``pitch`` (3-D pitch control), the regimes where sample-aware IRL
should have an edge: ``scalar_N10/20/50`` (N demonstrated transitions), ``scalar_noisy``
(action noise std 0.3), ``scalar_saturated`` (a saturated expert ``-u·tanh(Ks/u)`` the linear
learner cannot represent; ``Q_x̄`` is then that of the BC fit), ``scalar_saturated_shift``
(the same, deployed from U[-3, -1] ∪ [1, 3] instead of U[-1, 1]); and ``mountaincar``
(BC, imitation of the BC policy, sample-aware IRL and the real reward on
``MountainCarContinuous-v0``). On Mountain Car, ``sample_aware_irl`` solves (3.55) on the
demonstrations themselves (D_LSTD = the demonstrated transitions, D_IRL = their states, π^E =
irl-mountaincar's expert, as ``sample_aware`` uses the true expert on LQG; learner
``π_η(s) = η·x(s)`` on :class:`~frugalrl.experiments.irl_mountaincar.MountainCarFeatures`;
ψ quadratic in ``[x_p, x_v, a]`` with linear and constant terms; W₂², mean over D_IRL) with the
reward features ``φ(s, a) = [-a², a·x_p, a·x_v, a]``: the action-dependent monomials of the
imitation reward ``r₁ = -(a - w·x(s))² = -a² + 2a·(w·x(s)) - (w·x(s))²``, so that θ (on the unit
ball) and γ are what is learned; ``r_θ = -θ₀(a - w_θ·x(s))² + (state terms)`` with
``w_θ = θ₁:₃ / (2θ₀)``. REINFORCE then learns on ``(r_θ*, γ*)`` through
``RewardFunctionWrapper``.

Reported per case and method over seeds (95 % percentile-bootstrap CI, seeded): forward
samples until the learned gain stays within ±5 % of the target (the deployment system's optimal
gain at γ^E) — or, for the
saturated and Mountain Car cases, until the return stays above the expert's return minus 5 % —
the final gap, and the wall time (reward learning + forward learning).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gymnasium as gym
import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.config import (
    Count,
    ExplorationStd,
    FiniteFloat,
    GridSize,
    Iterations,
    LearningRate,
    NonNegativeFloat,
    PositiveFloat,
    Samples,
    StdDev,
    UnitFraction,
    check_memory,
)
from frugalrl.data.types import Triplets
from frugalrl.envs.lqg import BatchedLQG, LQGSystem, affine_policy_q, lqg_reward, optimal_gain
from frugalrl.envs.pitch import PITCH_SHIFTED_GOAL, pitch_control_system
from frugalrl.envs.scalar import PERTURBED_A_SCALE, scalar_lqg_system
from frugalrl.envs.wrappers import RewardFunctionWrapper
from frugalrl.errors import ConfigError, FrugalError
from frugalrl.evaluation.returns import evaluate_policy
from frugalrl.evaluation.stats import seed_ci_label
from frugalrl.experiments.base import (
    Aggregation,
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    register,
)
from frugalrl.experiments.irl_common import fmt_samples, interval, select_runs
from frugalrl.experiments.irl_mountaincar import (
    ClippedLinearPolicy,
    GoalActionReward,
    MountainCarFeatures,
)
from frugalrl.experiments.verdicts import Verdict
from frugalrl.features.quadratic import quadratic_features
from frugalrl.irl import (
    IRLProblem,
    OuterOptions,
    QuadraticFormFeatures,
    fit_expert_policy,
    lqg_irl_problem,
    potential_grid,
    solve_irl_grid_refine,
)
from frugalrl.irl.baselines import (
    BCPolicy,
    Demonstrations,
    LQPolicy,
    apprenticeship_learning,
    behavioural_cloning,
    demonstrations_from_problem,
    girl,
    lq_feature_expectations,
    lq_optimal_policy,
    maxent_irl_lq,
    policy_gradient_jacobians,
    sigma_girl,
)
from frugalrl.irl.policies import LinearPolicyClass
from frugalrl.irl.validation import validate_reward
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import ReinforceConfig, reinforce

__all__ = [
    "AIM_RATIO",
    "CASES",
    "LQG_METHODS",
    "BaselinesConfig",
    "BaselinesStats",
    "ComparisonStats",
    "ComparisonVerdict",
    "baselines_verdict",
    "comparison_verdict",
    "samples_above",
]

LQG_METHODS = (
    "sample_aware",
    "sample_aware_demos",
    "bc",
    "girl",
    "sigma_girl",
    "al_projection",
    "al_max_margin",
    "maxent",
    "real_reward",
)
MC_METHODS = ("bc", "bc_imitation", "sample_aware_irl", "real_reward")
CASES = (
    "scalar",
    "perturbed",
    "pitch",
    "scalar_N10",
    "scalar_N20",
    "scalar_N50",
    "scalar_noisy",
    "scalar_saturated",
    "scalar_saturated_shift",
    "mountaincar",
)
METHOD_LABELS = {
    "sample_aware": "sample-aware IRL (3.55), ORACLE: the true expert's Q_x̄ and queries",
    "sample_aware_demos": "sample-aware IRL from demonstrations only (expert and Q_x̄ fitted)",
    "bc": "behavioural cloning",
    "girl": "GIRL",
    "sigma_girl": "Σ-GIRL",
    "al_projection": "apprenticeship (projection)",
    "al_max_margin": "apprenticeship (max-margin)",
    "maxent": "MaxEnt IRL (LQ)",
    "real_reward": "real reward r₀ (reference)",
    "bc_imitation": "imitate BC: r = -(a - π_BC(s))²",
    "sample_aware_irl": "sample-aware IRL (3.55), r_θ on the imitation monomials",
}
# The formulation that recovers the expert (docs/irl.md "exact_repr"), requested explicitly.
_EXPERT_RECOVERING: dict[str, Any] = {
    "psi_linear": True,
    "psi_constant": True,
    "policy_offset": True,
    "distance": "w2_squared",
}


@dataclass(frozen=True)
class BaselinesConfig:
    """Settings of the ``irl-baselines`` comparison (module docstring)."""

    cases: tuple[str, ...] = CASES
    """Cases to run (subset of :data:`CASES`)."""
    methods: tuple[str, ...] = LQG_METHODS
    """Methods on the LQG cases (subset of :data:`LQG_METHODS`)."""
    gamma_expert: UnitFraction = 0.9
    """Discount γ^E of the expert and the real reward, in (0, 1)."""
    goal: FiniteFloat = 0.0
    """Shifted goal x̄ of the feature ``Q_x̄^{π^E}`` on the scalar cases (Fig 3.3 uses 0)."""
    n_demo_starts: Count = 40
    """Demonstrated trajectories (``D_LSTD`` initial states) in the standard cases."""
    demo_horizon: Count = 5
    """Steps per demonstrated trajectory."""
    expert_noise: ExplorationStd = 0.05
    """Std of the expert's action noise in the demonstrations (LSTDQ needs exploration)."""
    noisy_expert_noise: ExplorationStd = 0.3
    """Action-noise std of the ``scalar_noisy`` case."""
    saturation: PositiveFloat = 0.3
    """``u`` of the saturated expert ``-u·tanh(K s / u)``."""
    shift_range: tuple[NonNegativeFloat, NonNegativeFloat] = (1.0, 3.0)
    """Deployment states of ``scalar_saturated_shift``: ``|s|`` uniform in this range."""
    sample_budget: Samples = 30_000
    """Forward (REINFORCE) samples per run on the scalar cases (at least one update:
    ``n_init_states × max_horizon``)."""
    pitch_sample_budget: Samples = 60_000
    """Forward samples per run on pitch control (at least ``n_init_states × max_horizon``)."""
    max_horizon: Count = 20
    """REINFORCE horizon for γ > 0: ``min(max_horizon, ⌈log 0.1 / log γ⌉)``; 1 for γ = 0."""
    n_init_states: Count = 20
    """Fixed training initial states (one trajectory each per update)."""
    policy_std: StdDev = 0.3
    """Std of the scalar learner's Gaussian policy."""
    learning_rate: LearningRate = 0.1
    """Scalar REINFORCE step size α₀ (SGD, inv_sqrt schedule, gradient clipped to norm 1:
    the Fig 3.2/3.3 settings)."""
    pitch_policy_std: StdDev = 0.2
    """Std of the pitch learner's policy (the irl-pitch setting)."""
    pitch_learning_rate: LearningRate = 0.05
    """Pitch REINFORCE step size (Adam, inv_sqrt: the irl-pitch setting)."""
    eval_spacing: Samples = 200
    """Approximate learning samples between evaluations."""
    eval_horizon: Count = 50
    """Steps of the evaluation rollouts (real reward, γ^E)."""
    n_eval_states: Count = 50
    """Evaluation initial states (deployment distribution)."""
    tolerance: UnitFraction = 0.05
    """Relative tolerance of "reached" (gain or return)."""
    irl_n_gammas: GridSize = 30
    """Discounts of the sample-aware grid in [0, 0.99] before refinement."""
    irl_n_theta0: GridSize = 31
    """Values of θ₀ of the sample-aware grid."""
    irl_max_iter: Iterations = 300
    """Iterations of the outer loop (3.57) refining the grid minimum."""
    mc_expert_weights: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (-0.5, 5.0, -0.2)
    """Mountain Car expert ``clip(w·x(s))`` (irl-mountaincar's expert)."""
    mc_demo_episodes: Count = 5
    """Demonstrated Mountain Car episodes."""
    mc_sample_budget: Samples = 60_000
    """Forward samples per Mountain Car run (at least one trajectory of the longest horizon, the
    real reward's 500 steps)."""
    mc_checkpoints: Count = 7
    """Policies evaluated along a Mountain Car run (including 0 and the end; at least 2)."""
    mc_eval_episodes: Count = 5
    """Episodes per Mountain Car evaluation."""
    mc_irl_n_gammas: GridSize = 12
    """Discounts in [0, 0.99] of the Mountain Car sample-aware grid before refinement."""
    mc_irl_n_directions: Count = 200
    """Random unit-norm θ of the Mountain Car sample-aware grid (θ on the unit ball)."""

    def __post_init__(self) -> None:
        bad = [c for c in self.cases if c not in CASES]
        if not self.cases or bad:
            raise ConfigError(f"unknown case(s) {bad}; known: {', '.join(CASES)}")
        badm = [m for m in self.methods if m not in LQG_METHODS]
        if not self.methods or badm:
            raise ConfigError(f"unknown method(s) {badm}; known: {', '.join(LQG_METHODS)}")
        if self.mc_checkpoints < 2:
            raise ConfigError("mc_checkpoints must be >= 2")
        lo, hi = self.shift_range
        if not 0 <= lo < hi:
            raise ConfigError(f"shift_range must be 0 <= lo < hi, got {self.shift_range}")
        self._check_budgets()
        check_memory(self._array_bytes())

    def _check_budgets(self) -> None:
        """Every forward budget pays for at least one REINFORCE update at the longest horizon
        (on Mountain Car: one trajectory)."""
        update = self.n_init_states * self.max_horizon
        for name in ("sample_budget", "pitch_sample_budget"):
            if getattr(self, name) < update:
                raise ConfigError(
                    f"{name} ({getattr(self, name)}) is less than one REINFORCE update "
                    f"(n_init_states × max_horizon = {update} samples); raise it"
                )
        if self.mc_sample_budget < _MC_LONGEST_HORIZON:
            raise ConfigError(
                f"mc_sample_budget ({self.mc_sample_budget}) is less than one Mountain Car "
                f"trajectory of the real reward ({_MC_LONGEST_HORIZON} steps); raise it"
            )

    def _array_bytes(self) -> dict[str, float]:
        """Estimated bytes of the largest arrays a unit allocates (:func:`check_memory`)."""
        return {
            "n_demo_starts × demo_horizon": 512.0 * self.n_demo_starts * self.demo_horizon,
            "irl_n_gammas × irl_n_theta0": 64.0 * self.irl_n_gammas * self.irl_n_theta0,
            "mc_irl_n_gammas × mc_irl_n_directions": (
                64.0 * self.mc_irl_n_gammas * self.mc_irl_n_directions
            ),
            "n_init_states × max_horizon": 80.0 * self.n_init_states * self.max_horizon,
            "n_eval_states × eval_horizon": 80.0 * self.n_eval_states * self.eval_horizon,
        }


_MC_LONGEST_HORIZON = 500
"""REINFORCE horizon of the real reward on Mountain Car, the longest of the Mountain Car runs
(an update of fewer than its 10 trajectories still runs when the budget ends)."""


# -- helpers --------------------------------------------------------------------------------------


def samples_above(samples: Any, values: Any, threshold: float) -> float:
    """First sample count from which ``values ≥ threshold`` holds to the end (inf if not at the
    end): the one-sided "reached the expert's return" criterion."""
    s = np.asarray(samples, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    ok = v >= threshold
    if not ok[-1]:
        return math.inf
    bad = np.flatnonzero(~ok)
    return float(s[0] if bad.size == 0 else s[bad[-1] + 1])


def _samples_within(samples: Any, errors: Any, tol: float) -> float:
    """First sample count from which ``errors ≤ tol`` holds to the end (inf if not at the end)."""
    return samples_above(samples, -np.asarray(errors, dtype=np.float64), -tol)


def _horizon(gamma: float, max_horizon: int) -> int:
    if gamma <= 1e-9:
        return 1
    return int(min(max_horizon, max(1, math.ceil(math.log(0.1) / math.log(gamma)))))


@dataclass(frozen=True)
class _SaturatedExpert:
    K: FloatArray
    u: float

    def __call__(self, states: Any) -> FloatArray:
        s = np.asarray(states, dtype=np.float64)
        return np.asarray(-self.u * np.tanh(s @ self.K.T / self.u), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class _FormReward:
    """``r(s, a) = [s; a; 1]ᵀ (Σ θ_k H_k) [s; a; 1]`` as a REINFORCE ``reward_fn``."""

    H: FloatArray
    state_dim: int

    def __call__(self, obs: FloatArray, act: FloatArray, next_obs: FloatArray) -> FloatArray:
        z = np.hstack([obs, act, np.ones((obs.shape[0], 1))])
        return np.asarray(np.einsum("ni,ij,nj->n", z, self.H, z), dtype=np.float64)


def _draw_states(
    rng: np.random.Generator, n: int, dim: int, shift: tuple[float, float] | None
) -> FloatArray:
    if shift is None:
        return rng.uniform(-1.0, 1.0, size=(n, dim))
    mag = rng.uniform(shift[0], shift[1], size=(n, dim))
    return np.asarray(mag * rng.choice([-1.0, 1.0], size=(n, dim)), dtype=np.float64)


def _policy_return(
    system: LQGSystem, policy: Callable[[FloatArray], Any], states: FloatArray, h: int, g: float
) -> float:
    """Mean discounted real return of a deterministic policy from ``states`` (no noise)."""
    s = states.copy()
    total = np.zeros(s.shape[0])
    for t in range(h):
        a = np.asarray(policy(s), dtype=np.float64).reshape(s.shape[0], -1)
        total += g**t * lqg_reward(system, s, a)
        s = s @ system.A.T + a @ system.B.T
    return float(np.mean(total))


def _case_setup(config: BaselinesConfig, case: str) -> dict[str, Any]:
    """System the demonstrations come from, deployment system, goal and data settings."""
    scalar = scalar_lqg_system()
    out: dict[str, Any] = {
        "demo_system": scalar,
        "deploy_system": scalar,
        "goal": np.array([config.goal]),
        "n_starts": config.n_demo_starts,
        "noise": config.expert_noise,
        "saturated": False,
        "shift": None,
        "pitch": False,
    }
    if case == "perturbed":
        out["deploy_system"] = scalar.with_dynamics(A=scalar.A * PERTURBED_A_SCALE)
    elif case == "pitch":
        sysp = pitch_control_system()
        out.update(
            demo_system=sysp,
            deploy_system=sysp,
            goal=pitch_control_system(goal=PITCH_SHIFTED_GOAL, equivalent_goal=True).goal,
            pitch=True,
        )
    elif case.startswith("scalar_N"):
        n = int(case.removeprefix("scalar_N"))
        out["n_starts"] = max(1, n // config.demo_horizon)
    elif case == "scalar_noisy":
        out["noise"] = config.noisy_expert_noise
    elif case in ("scalar_saturated", "scalar_saturated_shift"):
        out["saturated"] = True
        if case.endswith("shift"):
            out["shift"] = tuple(config.shift_range)
    return out


def _saturated_problem(
    problem: IRLProblem, setup: dict[str, Any], config: BaselinesConfig, rng: np.random.Generator
) -> tuple[IRLProblem, _SaturatedExpert, Demonstrations]:
    """The same IRL problem with a saturated expert: its demonstrations replace ``D_LSTD`` and the
    feature ``Q_x̄`` becomes that of the BC fit (the linear expert is unknown to every method)."""
    system: LQGSystem = setup["demo_system"]
    K = optimal_gain(system, config.gamma_expert)
    expert = _SaturatedExpert(K, config.saturation)
    n, h = int(setup["n_starts"]), config.demo_horizon
    s = rng.uniform(-1.0, 1.0, size=(n, system.state_dim))
    S, A, S2 = [], [], []
    for _ in range(h):
        a = expert(s) + setup["noise"] * rng.standard_normal((n, system.action_dim))
        S.append(s)
        A.append(a)
        s = s @ system.A.T + a @ system.B.T
        S2.append(s)
    demos = Demonstrations(*(np.stack(x, axis=1) for x in (S, A, S2)))
    st, ac = demos.flat()
    bc = behavioural_cloning(st, ac)
    shifted = system.with_goal(setup["goal"])
    q = affine_policy_q(shifted, -bc.gain, config.gamma_expert)
    old = problem.reward_features
    assert isinstance(old, QuadraticFormFeatures)
    phi = QuadraticFormFeatures(
        np.stack([old.matrices[0], q.H]), old.state_dim, names=("r0", "Q_goal_bc")
    )
    lstd = Triplets(st, ac, demos.next_states.reshape(st.shape))
    new = dataclasses.replace(problem, expert=expert, lstd=lstd, reward_features=phi)
    return new, expert, demos


def _demos_only_problem(
    problem: IRLProblem,
    demos: Demonstrations,
    system: LQGSystem,
    goal: FloatArray,
    config: BaselinesConfig,
) -> IRLProblem:
    """``problem`` with the expert and ``Q_x̄`` of the affine least-squares fit of the
    demonstrations (:func:`~frugalrl.irl.fit_expert_policy`) in place of the true expert's."""
    st, ac = demos.flat()
    n, m = system.state_dim, system.action_dim
    fit = fit_expert_policy(st, ac, LinearPolicyClass.identity(n, m, offset=True))
    W = fit.policy_class.matrix(fit.eta)
    q = affine_policy_q(system.with_goal(goal), -W[:, :n], config.gamma_expert, W[:, n])
    old = problem.reward_features
    assert isinstance(old, QuadraticFormFeatures)
    phi = QuadraticFormFeatures(
        np.stack([old.matrices[0], q.H]), old.state_dim, names=("r0", "Q_goal_fit")
    )
    return dataclasses.replace(problem, expert=fit, reward_features=phi)


# -- the reward-learning methods ------------------------------------------------------------------


def _learn_rewards(
    method: str,
    problem: IRLProblem,
    demos: Demonstrations,
    bc: BCPolicy,
    system: LQGSystem,
    goal: FloatArray,
    config: BaselinesConfig,
) -> tuple[FloatArray, float, dict[str, Any]]:
    """``(θ, γ, info)`` of one reward-learning method."""
    forms = np.asarray(problem.reward_features.matrices)  # type: ignore[attr-defined]
    g_e = config.gamma_expert
    A, B = system.A, system.B
    if method == "sample_aware_demos":
        problem = _demos_only_problem(problem, demos, system, goal, config)
        method = "sample_aware"
    if method == "sample_aware":
        grid = potential_grid(
            problem,
            np.linspace(0.0, problem.gamma_max, config.irl_n_gammas),
            np.linspace(0.0, 1.0, config.irl_n_theta0),
        )
        res = solve_irl_grid_refine(
            problem, grid=grid, options=OuterOptions(max_iter=config.irl_max_iter)
        )
        return np.asarray(res.theta), float(res.gamma), {"F": float(res.value)}
    if method == "real_reward":
        return np.array([1.0, 0.0]), g_e, {}
    if method in ("girl", "sigma_girl"):
        pol = bc.to_policy()
        jac = policy_gradient_jacobians(demos, pol.grad_log_prob, problem.reward_features, g_e)
        out = girl(jac) if method == "girl" else sigma_girl(jac)
        return out.weights, g_e, {"gradient_norm": out.gradient_norm}
    if method == "maxent":
        me = maxent_irl_lq(demos, A, B, forms, g_e)
        w = me.weights
        return w / w.sum(), g_e, {"inverse_temperature": float(w.sum())}
    # Apprenticeship learning with the exact LQ oracle.
    st, ac = demos.flat()
    R = problem.reward_features(st, ac).reshape(demos.n_trajectories, demos.horizon, -1)
    mu_e = np.einsum("ntk,t->k", R, g_e ** np.arange(demos.horizon)) / demos.n_trajectories
    x0 = demos.states[:, 0, :]
    noise = float(bc.std[0])

    def fe(pi: LQPolicy) -> FloatArray:
        return lq_feature_expectations(
            A,
            B,
            forms,
            pi.K,
            pi.k,
            action_std=noise,
            init_states=x0,
            horizon=demos.horizon,
            gamma=g_e,
        )

    weights: list[FloatArray] = []

    def oracle(w: FloatArray) -> LQPolicy:
        pi = lq_optimal_policy(A, B, np.tensordot(w, forms, axes=1), g_e)
        weights.append(np.asarray(w))
        return pi

    n, m = system.state_dim, system.action_dim
    zero = LQPolicy(np.zeros((m, n)), np.zeros(m), -np.eye(m))
    kind: Literal["projection", "max_margin"] = (
        "projection" if method == "al_projection" else "max_margin"
    )
    res_al = apprenticeship_learning(mu_e, oracle, fe, zero, method=kind, max_iter=20)
    if res_al.best == 0 or not weights:
        raise FrugalError("apprenticeship learning found no policy better than the initial one")
    w = weights[res_al.best - 1]
    return w, g_e, {"stopped": res_al.stopped, "iterations": len(weights)}


def _greedy_gain_error(
    theta: FloatArray, gamma: float, forms: FloatArray, system: LQGSystem, target: FloatArray
) -> float:
    """Closed-form validation: distance of the optimal gain of ``(θ, γ)`` in the deployment
    system to the target gain (relative; inf if the reward has no optimal policy)."""
    try:
        pol = lq_optimal_policy(system.A, system.B, np.tensordot(theta, forms, axes=1), gamma)
    except FrugalError:
        return math.inf
    return float(np.linalg.norm(-pol.K - target) / np.linalg.norm(target))


# -- units ----------------------------------------------------------------------------------------


def _units(config: BaselinesConfig, seeds: Sequence[int]) -> list[Unit]:
    return [
        Unit(key=f"case={c}/seed={s}", seed=s, params={"case": c})
        for c in config.cases
        for s in seeds
    ]


def _forward(
    config: BaselinesConfig,
    setup: dict[str, Any],
    reward_fn: Any,
    gamma: float,
    init: FloatArray,
    evals: FloatArray,
    seed: int,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    system: LQGSystem = setup["deploy_system"]
    h = _horizon(gamma, config.max_horizon)
    pitch = bool(setup["pitch"])
    budget = config.pitch_sample_budget if pitch else config.sample_budget
    per_update = config.n_init_states * h
    rcfg = ReinforceConfig(
        sample_budget=budget,
        horizon=h,
        trajectories_per_update=config.n_init_states,
        gamma=gamma,
        learning_rate=config.pitch_learning_rate if pitch else config.learning_rate,
        lr_schedule="inv_sqrt",
        optimizer="adam" if pitch else "sgd",
        baseline="optimal",
        max_grad_norm=None if pitch else 1.0,
        eval_every=max(1, round(config.eval_spacing / per_update)),
        n_eval_states=evals.shape[0],
        eval_horizon=config.eval_horizon,
        eval_gamma=config.gamma_expert,
    )
    n, m = system.state_dim, system.action_dim
    std = config.pitch_policy_std if pitch else config.policy_std
    res = reinforce(
        BatchedLQG(system),
        LinearGaussianPolicy(n, m, std=np.full(m, std)),
        rcfg,
        seed=seed,
        reward_fn=reward_fn,
        init_states=init,
        eval_states=evals,
    )
    c = res.curve
    return (
        c.samples.astype(np.float64),
        np.asarray(c.params, dtype=np.float64).reshape(c.samples.shape[0], -1),
        np.asarray(c.eval_return, dtype=np.float64),
    )


def _run_lqg(config: BaselinesConfig, case: str, ctx: UnitContext) -> UnitResult:
    setup = _case_setup(config, case)
    rng = ctx.rng
    demo_sys: LQGSystem = setup["demo_system"]
    deploy: LQGSystem = setup["deploy_system"]
    problem = lqg_irl_problem(
        demo_sys,
        setup["goal"],
        rng=rng,
        gamma_expert=config.gamma_expert,
        n_lstd_starts=int(setup["n_starts"]),
        horizon=config.demo_horizon,
        expert_noise=float(setup["noise"]),
        setting_name=f"irl-baselines/{case}",
        **_EXPERT_RECOVERING,
    )
    expert_fn: Callable[[FloatArray], Any]
    if setup["saturated"]:
        problem, expert_fn, demos = _saturated_problem(problem, setup, config, rng)
    else:
        demos = demonstrations_from_problem(problem)
        expert_fn = problem.expert
    st, ac = demos.flat()
    n = deploy.state_dim
    init = _draw_states(rng, config.n_init_states, n, setup["shift"])
    evals = _draw_states(rng, config.n_eval_states, n, setup["shift"])
    target = -optimal_gain(deploy, config.gamma_expert).reshape(-1)
    expert_return = _policy_return(
        deploy, expert_fn, evals, config.eval_horizon, config.gamma_expert
    )
    criterion = "return" if setup["saturated"] else "gain"
    thr = expert_return - config.tolerance * abs(expert_return)
    forms = np.asarray(problem.reward_features.matrices)  # type: ignore[attr-defined]

    t0 = time.perf_counter()
    bc = behavioural_cloning(st, ac)
    t_bc = time.perf_counter() - t0
    out: UnitResult = {
        "case": case,
        "criterion": criterion,
        "target_gain": target,
        "expert_return": expert_return,
        "methods": list(config.methods),
    }
    reach, gap, wall, gamma_l, greedy = [], [], [], [], []
    for i, method in enumerate(config.methods):
        if method == "bc":
            err = float(np.linalg.norm(bc.gain.reshape(-1) - target) / np.linalg.norm(target))
            ret = _policy_return(deploy, bc, evals, config.eval_horizon, config.gamma_expert)
            ok = err <= config.tolerance if criterion == "gain" else ret >= thr
            final = err if criterion == "gain" else (expert_return - ret) / abs(expert_return)
            reach.append(0.0 if ok else math.inf)
            gap.append(final)
            wall.append(t_bc)
            gamma_l.append(math.nan)
            greedy.append(err)
            out[f"theta.{method}"] = bc.gain.reshape(-1)
            continue
        t0 = time.perf_counter()
        try:
            theta, gamma, _info = _learn_rewards(
                method, problem, demos, bc, demo_sys, setup["goal"], config
            )
            reward = _FormReward(np.tensordot(theta, forms, axes=1), n)
            samples, params, rets = _forward(
                config, setup, reward, gamma, init, evals, ctx.seed + 7919 * i
            )
        except FrugalError as exc:  # a method that fails is reported as never reaching
            out[f"error.{method}"] = str(exc)
            reach.append(math.inf)
            gap.append(math.inf)
            wall.append(time.perf_counter() - t0)
            gamma_l.append(math.nan)
            greedy.append(math.inf)
            continue
        wall.append(time.perf_counter() - t0)
        errs = np.linalg.norm(params - target, axis=1) / np.linalg.norm(target)
        if criterion == "gain":
            reach.append(_samples_within(samples, errs, config.tolerance))
            gap.append(float(errs[-1]))
        else:
            reach.append(samples_above(samples, rets, thr))
            gap.append(float((expert_return - rets[-1]) / abs(expert_return)))
        gamma_l.append(gamma)
        greedy.append(_greedy_gain_error(theta, gamma, forms, deploy, target))
        out[f"theta.{method}"] = np.asarray(theta)
        out[f"samples.{method}"] = samples
        out[f"gain_error.{method}"] = errs
        out[f"return.{method}"] = rets
    out.update(
        reach=np.asarray(reach, dtype=np.float64),
        final_gap=np.asarray(gap, dtype=np.float64),
        wall=np.asarray(wall, dtype=np.float64),
        gamma=np.asarray(gamma_l, dtype=np.float64),
        greedy_gain_error=np.asarray(greedy, dtype=np.float64),
    )
    return out


@dataclass(frozen=True)
class MountainCarQFeatures:
    """ψ(s, a): the quadratic basis of ``[x_p(s), x_v(s), a]`` with linear and constant terms
    (10 features, quadratic in the action: the closed-form inner solver applies)."""

    def __call__(self, obs: Any, act: Any) -> FloatArray:
        """(n, 10) features of (n, 2) observations and (n, 1) actions."""
        x = MountainCarFeatures()(obs)[:, :2]
        return quadratic_features(x, act, linear=True, constant=True)


@dataclass(frozen=True)
class MountainCarImitationFeatures:
    """φ(s, a) = ``[-a², a·x_p(s), a·x_v(s), a]``: the action-dependent monomials of the imitation
    reward ``r₁ = -(a - w·x(s))²`` (3.66), whose weights θ sample-aware IRL learns."""

    def __call__(self, obs: Any, act: Any) -> FloatArray:
        """(n, 4) features of (n, 2) observations and (n, 1) actions."""
        x = MountainCarFeatures()(obs)
        a = np.asarray(act, dtype=np.float64).reshape(-1, 1)
        return np.asarray(np.hstack([-(a**2), a * x]), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class _LinearReward:
    """``r_θ(s, a) = φ(s, a)ᵀθ`` as a batched ``reward_fn(obs, act, next_obs)``."""

    features: Any
    theta: FloatArray

    def __call__(self, obs: FloatArray, act: FloatArray, next_obs: FloatArray) -> FloatArray:
        return np.asarray(self.features(obs, act) @ self.theta, dtype=np.float64)


def mountaincar_irl_problem(
    expert: Any, states: FloatArray, actions: FloatArray, next_states: FloatArray, terminal: Any
) -> IRLProblem:
    """The (3.55) problem of the ``mountaincar`` case (module docstring) on demonstrated
    transitions ``(s, a, s')`` with termination flags."""
    return IRLProblem(
        expert=expert,
        lstd=Triplets(states, actions, next_states),
        irl_states=states,
        reward_features=MountainCarImitationFeatures(),
        q_features=MountainCarQFeatures(),
        policy=LinearPolicyClass(1, 3, MountainCarFeatures(), "η·x(s)"),
        theta_set="ball",
        distance="w2_squared",
        aggregate="mean",
        lstd_terminated=np.asarray(terminal, dtype=bool),
        info={"setting": "mountaincar", "reward": "imitation monomials [-a², a·x_p, a·x_v, a]"},
    )


def _mc_solve(config: BaselinesConfig, problem: IRLProblem, rng: np.random.Generator) -> Any:
    d = rng.standard_normal((config.mc_irl_n_directions, problem.reward_dim))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    grid = potential_grid(problem, np.linspace(0.0, problem.gamma_max, config.mc_irl_n_gammas), d)
    return solve_irl_grid_refine(
        problem, grid=grid, n_starts=3, options=OuterOptions(max_iter=config.irl_max_iter)
    )


def _mc_horizon(gamma: float) -> int:
    """REINFORCE horizon on ``(r_θ*, γ*)``: where ``γ*^H = 0.1``, between bc_imitation's 50 and
    the real reward's 500 steps."""
    if gamma <= 0.0:
        return 50
    return int(max(50, min(500, math.ceil(math.log(0.1) / math.log(gamma)))))


@dataclass(frozen=True, eq=False)
class _Imitation:
    target: BCPolicy

    def __call__(self, obs: FloatArray, act: FloatArray, next_obs: FloatArray) -> FloatArray:
        a_bc = np.clip(self.target(obs), -1.0, 1.0)
        return np.asarray(-np.sum((act - a_bc) ** 2, axis=1), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class _ClippedBC:
    fit: BCPolicy

    def __call__(self, obs: Any) -> FloatArray:
        o = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        return np.asarray(np.clip(self.fit(o), -1.0, 1.0), dtype=np.float64)


def _mc_return(policy: Any, episodes: int, seed: int, r0: GoalActionReward) -> float:
    env = gym.make("MountainCarContinuous-v0")
    try:
        st = evaluate_policy(env, policy, episodes, seed=seed, gamma=0.99, reward_fn=r0)
    finally:
        env.close()
    return float(st.mean_discounted)


def _run_mountaincar(config: BaselinesConfig, ctx: UnitContext) -> UnitResult:
    r0 = GoalActionReward()
    expert = ClippedLinearPolicy(config.mc_expert_weights)
    feats = MountainCarFeatures()
    rng = ctx.rng
    # Demonstrations: expert episodes with action noise std expert_noise.
    env = gym.make("MountainCarContinuous-v0")
    S, A, S2, T = [], [], [], []
    try:
        for ep in range(config.mc_demo_episodes):
            obs, _ = env.reset(seed=int(rng.integers(2**31 - 1)))
            for _ in range(999):
                a = expert(obs)[0] + config.expert_noise * rng.standard_normal(1)
                S.append(np.asarray(obs, dtype=np.float64))
                A.append(a)
                obs, _r, term, trunc, _ = env.step(np.clip(a, -1, 1).astype(np.float32))
                S2.append(np.asarray(obs, dtype=np.float64))
                T.append(bool(term))
                if term or trunc:
                    break
            _ = ep
    finally:
        env.close()
    eval_seed = int(np.random.default_rng([ctx.seed, 31337]).integers(2**31 - 1))
    expert_return = _mc_return(expert, config.mc_eval_episodes, eval_seed, r0)
    thr = expert_return - config.tolerance * abs(expert_return)
    t0 = time.perf_counter()
    bc = behavioural_cloning(np.asarray(S), np.asarray(A), features=feats)
    t_bc = time.perf_counter() - t0
    bc_ret = _mc_return(_ClippedBC(bc), config.mc_eval_episodes, eval_seed, r0)
    out: UnitResult = {
        "case": "mountaincar",
        "criterion": "return",
        "expert_return": expert_return,
        "methods": list(MC_METHODS),
        "theta.bc": bc.weights.reshape(-1),
    }
    reach = [0.0 if bc_ret >= thr else math.inf]
    gap = [(expert_return - bc_ret) / abs(expert_return)]
    wall = [t_bc]
    gammas = [math.nan]
    # Fixed per-method seed offsets (a new method does not move the others' seeds).
    offsets = {"bc_imitation": 1, "real_reward": 2, "sample_aware_irl": 3}
    for method in MC_METHODS[1:]:
        t0 = time.perf_counter()
        irl_res = None
        if method == "bc_imitation":
            reward: Any = _Imitation(bc)
            gamma, h, std = 0.9, 50, 0.3
        elif method == "sample_aware_irl":
            problem = mountaincar_irl_problem(
                expert, np.asarray(S), np.asarray(A), np.asarray(S2), T
            )
            irl_res = _mc_solve(config, problem, np.random.default_rng([ctx.seed, 4099]))
            reward = _LinearReward(problem.reward_features, np.asarray(irl_res.theta))
            gamma, h, std = float(irl_res.gamma), _mc_horizon(float(irl_res.gamma)), 0.3
        else:
            reward = r0
            gamma, h, std = 0.99, 500, 1.0
        rcfg = ReinforceConfig(
            sample_budget=config.mc_sample_budget,
            horizon=h,
            trajectories_per_update=10,
            gamma=gamma,
            learning_rate=0.05,
            optimizer="adam",
            estimator="gpomdp",
            baseline="optimal",
            n_eval_states=1,
            eval_horizon=1,
        )
        wenv = RewardFunctionWrapper(gym.make("MountainCarContinuous-v0"), reward)
        policy = LinearGaussianPolicy(3, 1, std=np.full(1, std), features=feats)
        try:
            res = reinforce(wenv, policy, rcfg, seed=ctx.seed + 7919 * offsets[method])
        finally:
            wenv.close()
        samples = res.curve.samples.astype(np.float64)
        targets = np.linspace(0.0, samples[-1], config.mc_checkpoints)
        idx = np.unique(np.searchsorted(samples, targets).clip(0, samples.size - 1))
        rets = np.array(
            [
                _mc_return(
                    _ClippedPolicy(policy.with_params(res.curve.params[j])),
                    config.mc_eval_episodes,
                    eval_seed,
                    r0,
                )
                for j in idx
            ]
        )
        wall.append(time.perf_counter() - t0)
        reach.append(samples_above(samples[idx], rets, thr))
        gap.append(float((expert_return - rets[-1]) / abs(expert_return)))
        gammas.append(gamma)
        out[f"samples.{method}"] = samples[idx]
        out[f"return.{method}"] = rets
        if irl_res is not None:
            # Validation by the forward learner (SPEC §5): the policy REINFORCE learned on
            # (r_θ*, γ*) beside the expert on D_IRL (W₂, 3.38).
            learned = _ClippedPolicy(policy.with_params(res.curve.params[-1]))
            val = validate_reward(
                theta=np.asarray(irl_res.theta),
                gamma=float(irl_res.gamma),
                value=float(irl_res.value),
                irl_states=problem.irl_states,
                expert_actions=problem.expert_actions,
                reward_matrices=None,
                dynamics=None,
                oracle=_TrainedPolicy(learned),
            )
            th = np.asarray(irl_res.theta, dtype=np.float64)
            out["irl.mountaincar"] = {
                "theta": th.tolist(),
                "gamma": float(irl_res.gamma),
                "F": float(irl_res.value),
                "converged": bool(irl_res.converged),
                "stop_reason": str(irl_res.stop_reason),
                "imitated_weights": (th[1:] / (2.0 * th[0])).tolist() if th[0] > 0 else None,
                "horizon": h,
                "validation_flagged": bool(val.flagged),
                "validation_w2_relative": val.w2_relative,
                "validation_message": val.message,
            }
    out.update(
        reach=np.asarray(reach),
        final_gap=np.asarray(gap),
        wall=np.asarray(wall),
        gamma=np.asarray(gammas),
        greedy_gain_error=np.full(len(MC_METHODS), math.nan),
    )
    return out


@dataclass(frozen=True, eq=False)
class _TrainedPolicy:
    """A policy oracle ``(θ, γ) → policy`` that returns the policy already trained on (θ, γ)."""

    policy: Any

    def __call__(self, theta: FloatArray, gamma: float) -> Any:
        return self.policy


@dataclass(frozen=True, eq=False)
class _ClippedPolicy:
    policy: LinearGaussianPolicy

    def __call__(self, obs: Any) -> FloatArray:
        o = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        return np.asarray(np.clip(self.policy.mean(o), -1.0, 1.0), dtype=np.float64)


def _run_unit(config: BaselinesConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    case = str(unit.params["case"])
    if case == "mountaincar":
        return _run_mountaincar(config, ctx)
    return _run_lqg(config, case, ctx)


# -- aggregation ----------------------------------------------------------------------------------


def _ci(values: Sequence[float]) -> tuple[float, float, float]:
    return interval(values)


def _fmt(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.3g}"


AIM_RATIO = 5.0
"""The aim of issue 9: sample-aware IRL needs at least this many times fewer samples than the
best baseline."""


@dataclass(frozen=True)
class ComparisonStats:
    """What :func:`comparison_verdict` uses, for one case."""

    sample_aware_median_samples: float
    """Median samples to the target of sample-aware IRL (``inf``: the median run never
    reaches)."""
    baselines: Mapping[str, tuple[float, float]]
    """Baseline method → ``(median samples to the target, final gap)`` (every method but the
    sample-aware ones and the real reward), in the order of the case's methods."""
    paired: Mapping[str, tuple[int, int, int]] | None = None
    """Baseline method → per-seed paired counts ``(fewer, equal, more)``: the seeds where
    sample-aware IRL needs fewer / as many / more samples than that baseline (never reaching
    counts as infinitely many). None: decide on the medians alone."""


@dataclass(frozen=True)
class ComparisonVerdict(Verdict):
    """A :class:`Verdict` of one case: sample-aware IRL against the best baseline."""

    best_baseline: str = ""
    """The baseline of fewest median samples (ties: smaller final gap, then the first)."""
    ratio: float = math.nan
    """Best baseline's median samples / sample-aware IRL's (``inf``: the baseline never
    reaches; ``0``: sample-aware IRL never reaches; ``nan``: neither reaches)."""
    label: str = ""
    """Who wins, as printed: ``sample-aware IRL wins``, ``tie``, ``the baseline wins``, ...."""
    paired: tuple[int, int, int] | None = None
    """Per-seed ``(fewer, equal, more)`` samples than the best baseline (None: not given)."""


def comparison_verdict(stats: ComparisonStats) -> ComparisonVerdict:
    """Sample-aware IRL against the best baseline in one case (thesis §3.2, §3.4; issue 9).

    Rule: the best baseline has the fewest median samples (ties: the smaller final gap). If
    neither reaches, ``neither reaches`` (ratio nan); if only the baseline reaches, it wins
    (ratio 0); if only sample-aware IRL reaches, it wins (ratio inf); otherwise ratio = baseline
    / sample-aware median samples (``inf`` if sample-aware needs 0 samples and the baseline
    more, 1 if both need 0) and sample-aware IRL wins above 1, ties at 1, loses below. There is
    no thesis yes/no claim (``reproduced`` is None); ``aim_met`` is the aim ratio ≥
    :data:`AIM_RATIO` (None when neither reaches).

    With per-seed ``paired`` counts (issue 18: a median at the edge of a reach rate flips with
    the number of seeds), the winner is decided seed by seed instead: sample-aware IRL wins if
    it needs fewer samples than the best baseline in more seeds than it needs more, the
    baseline wins in the opposite case, else a tie; the label says in how many seeds; and the
    aim needs the ratio ≥ :data:`AIM_RATIO` *and* fewer samples in a majority of the seeds.
    """
    base = stats.baselines
    best = min(base, key=lambda m: base[m])
    paired = None if stats.paired is None else tuple(stats.paired[best])
    sa, bb = stats.sample_aware_median_samples, base[best][0]
    if not math.isfinite(sa) and not math.isfinite(bb):
        verdict, ratio = "neither reaches", math.nan
    elif not math.isfinite(sa):
        verdict, ratio = "the baseline wins", 0.0
    elif not math.isfinite(bb):
        verdict, ratio = "sample-aware IRL wins (the baseline never reaches)", math.inf
    else:
        ratio = bb / sa if sa > 0 else (math.inf if bb > 0 else 1.0)
        verdict = (
            "sample-aware IRL wins" if ratio > 1 else ("tie" if ratio == 1 else "the baseline wins")
        )
    aim = None if math.isnan(ratio) else ratio >= AIM_RATIO
    if paired is not None:
        fewer, equal, more = (int(x) for x in paired)
        n = fewer + equal + more
        seeds = f"fewer samples in {fewer}/{n} seeds, more in {more}/{n}"
        if fewer > more:
            verdict = f"sample-aware IRL wins ({seeds})"
        elif more > fewer:
            verdict = f"the baseline wins ({seeds})"
        else:
            verdict = f"tie ({seeds})"
        if aim is not None:
            aim = aim and 2 * fewer > n
    return ComparisonVerdict(
        reproduced=None,
        aim_met=aim,
        reason=f"{verdict} against {best}",
        best_baseline=best,
        ratio=ratio,
        label=verdict,
        paired=None if paired is None else (int(paired[0]), int(paired[1]), int(paired[2])),
    )


def paired_counts(arm: Any, baseline: Any) -> tuple[int, int, int]:
    """Per-seed ``(fewer, equal, more)``: seeds where ``arm`` needs fewer / as many / more
    samples than ``baseline`` (same seeds in the same order; ``inf`` = never reaches)."""
    a, b = np.asarray(arm, dtype=np.float64), np.asarray(baseline, dtype=np.float64)
    return int(np.sum(a < b)), int(np.sum(a == b)), int(np.sum(a > b))


@dataclass(frozen=True)
class BaselinesStats:
    """What :func:`baselines_verdict` uses."""

    comparisons: Mapping[str, ComparisonVerdict]
    """Case → its :func:`comparison_verdict` (cases with sample-aware IRL only)."""


def baselines_verdict(stats: BaselinesStats) -> Verdict:
    """The aim of issue 9 (thesis §3.2, §3.4): a regime with a ≥ 5× advantage of sample-aware IRL
    over the best baseline.

    Rule: a case is a win iff its comparison meets the aim (ratio ≥ :data:`AIM_RATIO`);
    ``checks`` maps each case to that. ``aim_met`` iff some case wins; ``reproduced`` is
    always None: the thesis makes no yes/no claim against these baselines.
    """
    checks = {c: v.aim_met is True for c, v in stats.comparisons.items()}
    wins = [c for c, ok in checks.items() if ok]
    return Verdict(
        reproduced=None,
        aim_met=bool(wins),
        reason=f"≥ {AIM_RATIO:g}× advantage in {len(wins)}/{len(checks)} cases",
        checks=checks,
    )


@dataclass(frozen=True)
class CaseSummary:
    """One case's statistics over its seeds."""

    n_runs: int
    """Runs (seeds) of the case."""
    stats: dict[str, Any]
    """Method → its statistics (reach, samples, final gap, wall time, ...), with ``comparison``
    when the case has a sample-aware arm; as written to ``results.json``."""
    rows: Sequence[tuple[Any, ...]]
    """The case's rows of the ``comparison`` table, one per method."""
    fastest: str
    """The method of fewest median samples (ties: the smaller final gap); the prose names it
    when the case has no sample-aware arm."""
    arm: str | None
    """The headline sample-aware arm (demonstrations-only where the case has it); None: none."""
    comparison: ComparisonVerdict | None
    """The headline arm against the best baseline (:func:`comparison_verdict`); None: no arm."""
    oracle_paired: tuple[int, int, int] | None
    """Per-seed ``(fewer, equal, more)`` samples of the ORACLE arm than the best baseline, when
    the headline arm is another one; else None."""


@dataclass(frozen=True)
class BaselinesSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    cases: Mapping[str, CaseSummary]
    """Case → its statistics (cases with runs only, in the config's order)."""
    indicative: bool
    """Fewer than 10 seeds in some case or budgets below the defaults (e.g. ``--quick``)."""

    def verdict_stats(self) -> BaselinesStats:
        """The per-case comparisons :func:`baselines_verdict` decides on."""
        return BaselinesStats(
            comparisons={c: s.comparison for c, s in self.cases.items() if s.comparison is not None}
        )


_ARMS = ("sample_aware_demos", "sample_aware_irl", "sample_aware")
"""Candidate headline arms, in order of preference: the one a user can run, from
demonstrations only, where the case has it (issue 18)."""


def _method_stats(arrays: Mapping[str, np.ndarray[Any, Any]], j: int) -> dict[str, Any]:
    """Statistics of the ``j``-th method over the case's runs, from the (seeds, methods)
    ``arrays`` of the unit results (``reach``, ``final_gap``, ``wall``, ...)."""
    col = arrays["reach"][:, j]
    gam = arrays["gamma"][:, j]
    g_m, g_lo, g_hi = _ci(list(arrays["final_gap"][:, j]))
    r_m, r_lo, r_hi = _ci(list(col))
    w_m, _, _ = _ci(list(arrays["wall"][:, j]))
    return {
        "n_reached": int(np.sum(np.isfinite(col))),
        "n_runs": int(col.size),
        "median_samples": float(np.median(col)),
        "mean_samples_reached": r_m,
        "samples_ci": [r_lo, r_hi],
        "final_gap": g_m,
        "final_gap_ci": [g_lo, g_hi],
        "wall_s": w_m,
        "median_greedy_gain_error": float(np.median(arrays["greedy_gain_error"][:, j])),
        "median_gamma": float(np.nanmedian(gam)) if np.any(np.isfinite(gam)) else None,
    }


def _table_row(case: str, m: str, s: Mapping[str, Any]) -> tuple[Any, ...]:
    """Method ``m``'s row of the ``comparison`` table."""
    return (
        case,
        m,
        f"{s['n_reached']}/{s['n_runs']}",
        s["median_samples"],
        s["mean_samples_reached"],
        *s["samples_ci"],
        s["final_gap"],
        *s["final_gap_ci"],
        s["wall_s"],
        s["median_greedy_gain_error"],
        s["median_gamma"],
    )


def _mountaincar_irl(runs: Sequence[UnitResult]) -> dict[str, Any] | None:
    """Mountain Car's sample-aware IRL solves: γ*, validation, θ* (None: not in the runs)."""
    irl_runs = [r["irl.mountaincar"] for r in runs if "irl.mountaincar" in r]
    if not irl_runs:
        return None
    w2 = [x["validation_w2_relative"] for x in irl_runs]
    return {
        "median_gamma_star": float(np.median([x["gamma"] for x in irl_runs])),
        "flagged": sum(bool(x["validation_flagged"]) for x in irl_runs),
        "n": len(irl_runs),
        "median_validation_w2_relative": float(
            np.median([v for v in w2 if v is not None] or [math.nan])
        ),
        "theta_star": [x["theta"] for x in irl_runs],
        "imitated_weights": [x["imitated_weights"] for x in irl_runs],
    }


def _summarize_case(case: str, runs: Sequence[UnitResult]) -> CaseSummary:
    """One case: per-method statistics and, with a sample-aware arm, its comparison against the
    best baseline (every method but the sample-aware ones and the real reward)."""
    methods = list(runs[0]["methods"])
    arrays = {  # (seeds, methods)
        k: np.array([np.asarray(r[k]) for r in runs])
        for k in ("reach", "final_gap", "wall", "greedy_gain_error", "gamma")
    }
    reach = arrays["reach"]
    stats: dict[str, Any] = {m: _method_stats(arrays, j) for j, m in enumerate(methods)}
    rows = [_table_row(case, m, stats[m]) for m in methods]
    fastest = min(methods, key=lambda m: (stats[m]["median_samples"], stats[m]["final_gap"]))
    arm = next((m for m in _ARMS if m in methods), None)
    if arm is None:
        return CaseSummary(
            len(runs), stats, rows, fastest, arm=None, comparison=None, oracle_paired=None
        )
    base = [m for m in methods if not m.startswith("sample_aware") and m != "real_reward"]
    per_seed = {m: reach[:, j] for j, m in enumerate(methods)}
    comparison = comparison_verdict(
        ComparisonStats(
            sample_aware_median_samples=stats[arm]["median_samples"],
            baselines={m: (stats[m]["median_samples"], stats[m]["final_gap"]) for m in base},
            paired={m: paired_counts(per_seed[arm], per_seed[m]) for m in base},
        )
    )
    best = comparison.best_baseline
    stats["comparison"] = {
        "arm": arm,
        "best_baseline": best,
        "ratio": comparison.ratio,
        "verdict": comparison.label,
        "paired_fewer_equal_more": list(comparison.paired or ()),
    }
    oracle = None
    if arm != "sample_aware" and "sample_aware" in methods:
        oracle = paired_counts(per_seed["sample_aware"], per_seed[best])
    mc_irl = _mountaincar_irl(runs)
    if mc_irl is not None:
        stats[arm]["irl"] = mc_irl
    return CaseSummary(len(runs), stats, rows, fastest, arm, comparison, oracle_paired=oracle)


def summarize(config: BaselinesConfig, results: Mapping[str, UnitResult]) -> BaselinesSummary:
    """Per case and method: reach, samples and final gap over seeds (bootstrap CI), wall time;
    per case with a sample-aware arm, its comparison against the best baseline."""
    cases = {
        case: _summarize_case(case, runs)
        for case in config.cases
        if (runs := select_runs(results, case=case))
    }
    indicative = (
        min((c.n_runs for c in cases.values()), default=0) < 10
        or config.sample_budget < BaselinesConfig.sample_budget
        or config.pitch_sample_budget < BaselinesConfig.pitch_sample_budget
    )
    return BaselinesSummary(cases=cases, indicative=indicative)


def decide(config: BaselinesConfig, summary: BaselinesSummary) -> Verdict:
    """:func:`baselines_verdict` on the summary's per-case comparisons."""
    return baselines_verdict(summary.verdict_stats())


_HEADLINE_WINS = (
    "Regimes with a >= 5x advantage of sample-aware IRL (the demonstrations-only arm where "
    "there is one) over the best baseline, in a majority of seeds: {wins}."
)
"""The headline when some case meets the aim."""

_HEADLINE_NONE = (
    "No regime shows a >= 5x advantage of sample-aware IRL (the demonstrations-only arm "
    "where there is one) over the best baseline in a majority of seeds."
)
"""The headline when no case meets the aim."""

_INDICATIVE = "INDICATIVE ONLY (fewer than 10 seeds or reduced budgets, e.g. --quick): {headline}"
"""The headline of an indicative run."""

_CASE = (
    "{case}: {arm} {arm_samples} samples (median; {arm_reached}/{n} reach){mc_irl} vs best "
    "baseline {best} {best_samples} ({best_reached}/{n}) → {verdict}{how}{oracle}"
)
"""One case's sentence with a sample-aware arm."""

_FASTEST = "{case}: fastest to the target {method} ({samples} samples median)"
"""One case's sentence without a sample-aware arm."""

_ORACLE = (
    "; the ORACLE arm (the true expert's Q_x̄ and queries) {samples} ({reached}/{n} reach; "
    "fewer samples than {best} in {fewer}/{n} seeds, more in {more}/{n})"
)
"""The ORACLE arm beside a demonstrations-only headline arm."""

_MC_IRL = (
    "; γ* median {gamma}, validation (REINFORCE policy on r_θ* vs the expert, W₂ on D_IRL, "
    "median {w2} of the expert's mean |a|) {result}"
)
"""Mountain Car's sample-aware IRL solves (``result``: FLAGGED in k/n runs, or passed)."""

_ARM_LABELS = {
    "sample_aware_demos": "sample-aware IRL from demonstrations only",
    "sample_aware_irl": "sample-aware IRL (from demonstrations)",
    "sample_aware": "sample-aware IRL (ORACLE: the true expert's Q_x̄ and queries)",
}
"""The headline arm as named in the prose."""

_NOTES = (
    "Intervals: {ci_label} (percentile bootstrap, seeded; it stays within the range of the "
    "per-seed values). Samples: forward REINFORCE samples until the gain stays within ±{tol} of "
    "the target (the deployment system's optimal gain), or, in the saturated and Mountain Car "
    "cases, until the return stays above the expert's minus {tol}; BC is a row at 0 samples "
    "(reached or never). 'median_greedy_gain_error' is the closed-form validation: the optimal "
    "gain of the learned (θ, γ) in the deployment system against the target. Apprenticeship "
    "learning and MaxEnt use the LQ model (A, B); GIRL, Σ-GIRL and sample-aware IRL do not. "
    "'sample_aware' uses the thesis's feature Q_x̄^{{π^E}}, computed in closed form from the "
    "true expert (information the demonstrations alone do not carry); 'sample_aware_demos' "
    "fits the expert and Q_x̄ to the demonstrations instead. On Mountain Car, "
    "'sample_aware_irl' learns (θ, γ) for φ = [-a², a·x_p, a·x_v, a] (the action monomials of "
    "r₁ = -(a - w·x(s))², θ on the unit ball) from the demonstrations; it is validated by the "
    "forward learner (W₂ on D_IRL of the REINFORCE policy on r_θ* against the expert; flagged "
    "above 5 %)."
)
"""The notes; :func:`render` fills them."""

_HEADER = (
    "case",
    "method",
    "reached",
    "median_samples",
    "mean_samples_reached",
    "samples_lo",
    "samples_hi",
    "final_gap",
    "gap_lo",
    "gap_hi",
    "wall_s",
    "median_greedy_gain_error",
    "median_gamma",
)


def _how(ratio: float) -> str:
    """How many times fewer samples the winner needs, as a parenthesis ("" if not finite)."""
    if math.isfinite(ratio) and ratio > 1:
        return f" ({ratio:.3g}× fewer samples for sample-aware IRL)"
    if math.isfinite(ratio) and 0 < ratio < 1:
        return f" ({1 / ratio:.3g}× fewer samples for the baseline)"
    return ""


def _mc_irl_text(irl: Mapping[str, Any] | None) -> str:
    """The Mountain Car IRL clause (:data:`_MC_IRL`), or "" without Mountain Car IRL solves."""
    if irl is None:
        return ""
    n_flag, n = irl["flagged"], irl["n"]
    return _MC_IRL.format(
        gamma=f"{irl['median_gamma_star']:.3g}",
        w2=f"{irl['median_validation_w2_relative']:.1%}",
        result=f"FLAGGED in {n_flag}/{n} runs" if n_flag else "passed",
    )


def _case_sentence(case: str, c: CaseSummary) -> str:
    """One case's sentence of the measured prose."""
    s = c.stats
    if c.comparison is None or c.arm is None:
        return _FASTEST.format(
            case=case,
            method=METHOD_LABELS[c.fastest],
            samples=fmt_samples(s[c.fastest]["median_samples"]),
        )
    best = c.comparison.best_baseline
    oracle = ""
    if c.oracle_paired is not None:
        d = s["sample_aware"]
        fewer, _, more = c.oracle_paired
        oracle = _ORACLE.format(
            samples=fmt_samples(d["median_samples"]),
            reached=d["n_reached"],
            n=c.n_runs,
            best=METHOD_LABELS[best],
            fewer=fewer,
            more=more,
        )
    return _CASE.format(
        case=case,
        arm=_ARM_LABELS[c.arm],
        arm_samples=fmt_samples(s[c.arm]["median_samples"]),
        arm_reached=s[c.arm]["n_reached"],
        n=c.n_runs,
        mc_irl=_mc_irl_text(s[c.arm].get("irl")),
        best=METHOD_LABELS[best],
        best_samples=fmt_samples(s[best]["median_samples"]),
        best_reached=s[best]["n_reached"],
        verdict=c.comparison.label,
        how=_how(c.comparison.ratio),
        oracle=oracle,
    )


def _key_numbers(summary: BaselinesSummary) -> dict[str, Any]:
    """Per case with a sample-aware arm: the ratio of median samples (and Mountain Car's
    validation flags)."""
    key_numbers: dict[str, Any] = {}
    for case, c in summary.cases.items():
        if c.comparison is None or c.arm is None:
            continue
        irl = c.stats[c.arm].get("irl")
        if irl is not None:
            key_numbers[f"{case}: sample-aware IRL validation flagged"] = (
                f"{irl['flagged']}/{irl['n']}"
            )
        ratio = c.comparison.ratio
        key_numbers[f"{case}: best-baseline/sample-aware median samples"] = (
            "∞" if ratio == math.inf else _fmt(ratio)
        )
    return key_numbers


def render(config: BaselinesConfig, summary: BaselinesSummary, verdict: Verdict) -> Outcome:
    """The comparison table, per-case ratios as key numbers, the headline and per-case prose."""
    wins = [c for c in summary.cases if verdict.checks.get(c)]
    headline = _HEADLINE_WINS.format(wins=", ".join(wins)) if wins else _HEADLINE_NONE
    if summary.indicative:
        headline = _INDICATIVE.format(headline=headline)
    sentences = [_case_sentence(case, c) for case, c in summary.cases.items()]
    rows = [row for c in summary.cases.values() for row in c.rows]
    n_min = min((c.n_runs for c in summary.cases.values()), default=0)
    return Outcome(
        results={
            "cases": {case: c.stats for case, c in summary.cases.items()},
            "headline": headline,
            "indicative": summary.indicative,
        },
        measured=headline + " " + "; ".join(sentences) + ".",
        tables={"comparison": (_HEADER, rows)},
        key_numbers=_key_numbers(summary),
        reproduced=verdict.reproduced,
        notes=_NOTES.format(ci_label=seed_ci_label(n_min), tol=f"{config.tolerance:.0%}"),
    )


register(
    Experiment(
        name="irl-baselines",
        title="Sample-aware IRL beside BC, GIRL, Σ-GIRL, apprenticeship learning and MaxEnt IRL",
        thesis_ref="§3.2, §3.4 (issue 9)",
        claim="Sample-aware IRL lets a learner reach expert-like behaviour with fewer forward "
        "samples than the usual IRL/imitation baselines; the aim is a regime with a >= 5x "
        "advantage over the best baseline (behavioural cloning included).",
        config_cls=BaselinesConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "cases": ("scalar", "perturbed", "pitch", "scalar_saturated"),
            "sample_budget": 6_000,
            "pitch_sample_budget": 6_000,
            "irl_n_gammas": 12,
            "irl_n_theta0": 11,
            "irl_max_iter": 40,
            "n_eval_states": 20,
            "eval_horizon": 30,
        },
        default_seeds=10,
        quick_seeds=2,
    )
)
