"""Sample-aware inverse reinforcement learning (thesis §3.4, SPEC §5).

Find reward weights θ and a discount γ for ``r_θ = φᵀθ`` such that a learner trained on
``(r_θ, γ)`` with a limited sample budget stays close to the expert: the min-max program (3.55),

    min_{θ ∈ Θ, γ ∈ [0, γ_max]} F(θ, γ),   F(θ, γ) = max_{η : g(θ, γ, η) ≤ 0} f(η),

with ``f`` the Wasserstein distance between expert and learner actions on ``D_IRL`` and ``g ≤ 0``
the relaxed greedy constraint (3.43) on the LSTDQ estimate of the expert's Q-function.

Typical use::

    problem = scalar_lqg_irl_problem(0.4, rng=np.random.default_rng(0))  # recover-expert
    grid = potential_grid(problem, np.linspace(0, 0.99, 100), np.linspace(0, 1, 101))  # Fig 3.1
    result = solve_irl_grid_refine(problem, grid=grid)
    result.validation.message   # the Riccati policy of (r_θ*, γ*) beside the expert; .flagged
    reward = result.reward_function()          # r_θ*(s, a) with result.gamma
    env = learned_reward_wrapper(env, result)  # any Gymnasium env with the learned reward

Modules: :mod:`~frugalrl.irl.problem` (problem, ε (3.52), projections, per-γ LSTDQ),
:mod:`~frugalrl.irl.inner` (``F`` and its envelope gradient, exact and general solvers),
:mod:`~frugalrl.irl.outer` (grids and the projected-gradient loop 3.57),
:mod:`~frugalrl.irl.result` (result, persistence, learned reward),
:mod:`~frugalrl.irl.validation` (the optimal policy of a learned reward beside the expert),
:mod:`~frugalrl.irl.forward_validation` (the same check without a Riccati solution:
``forward_validate`` trains the forward learner on the learned reward in dynamics fitted to the
demonstrations), :mod:`~frugalrl.irl.compare` (the IRL reward beside BC and the IRL baselines on
held-out demonstrations, ``frugalrl irl [compare]``),
:mod:`~frugalrl.irl.w2` (the exact W₂ inner maximum for a vector η),
:mod:`~frugalrl.irl.policies`, :mod:`~frugalrl.irl.features`,
:mod:`~frugalrl.irl.lqg_settings` (the thesis settings: presets ``"recover-expert"``, the
default, and ``"thesis-literal"``, the printed 3.55), :mod:`~frugalrl.irl.lqg_features` (the
``lqg_reward`` feature map of an LQG model), :mod:`~frugalrl.irl.demos` (the demonstrations of the
shipped example). See ``docs/irl.md``.

The package's ``__all__`` is the user path (problem, solve, result, validation, the thesis
settings); the building blocks it exported before (projections, solver internals, protocol
types) live in their submodules and still resolve here, with a :class:`DeprecationWarning`
naming the submodule (:data:`MOVED_TO_SUBMODULES`).
"""

from __future__ import annotations

import importlib
import warnings
from typing import Any

from frugalrl.irl.features import (
    QuadraticFormFeatures,
    QuadraticQFeatures,
)
from frugalrl.irl.inner import (
    InnerOptions,
    potential,
)
from frugalrl.irl.lqg_features import (
    LQGRewardFeatures,
    lqg_reward_features,
)
from frugalrl.irl.lqg_settings import (
    DEFAULT_PRESET,
    IRL_PRESETS,
    IRLPreset,
    expert_and_features,
    lqg_irl_problem,
    scalar_lqg_irl_problem,
)
from frugalrl.irl.outer import (
    OuterOptions,
    PotentialGrid,
    potential_grid,
    solve_irl,
    solve_irl_grid_refine,
)
from frugalrl.irl.policies import (
    ExpertPolicy,
    LinearPolicy,
    fit_expert_policy,
)
from frugalrl.irl.problem import (
    Distance,
    ExpertQ,
    IRLProblem,
    ThetaSet,
    epsilon,
    expert_q,
)
from frugalrl.irl.result import (
    IRLHistory,
    IRLResult,
    LearnedReward,
    learned_reward_wrapper,
)
from frugalrl.irl.validation import (
    IRLValidation,
    LinearDynamics,
    fit_linear_dynamics,
    lqg_optimal_affine_policy,
)

MOVED_TO_SUBMODULES: dict[str, str] = {
    "write_scalar_lqg_demo": "frugalrl.irl.demos",
    "StateActionFeatureFn": "frugalrl.irl.features",
    "InnerSolution": "frugalrl.irl.inner",
    "InnerStatus": "frugalrl.irl.inner",
    "PotentialGradient": "frugalrl.irl.inner",
    "STATUS_CODES": "frugalrl.irl.inner",
    "SolverName": "frugalrl.irl.inner",
    "exact_solver_available": "frugalrl.irl.inner",
    "potential_gradient": "frugalrl.irl.inner",
    "resolve_solver": "frugalrl.irl.inner",
    "simplex_lattice": "frugalrl.irl.outer",
    "solve_progress": "frugalrl.irl.outer",
    "two_feature_thetas": "frugalrl.irl.outer",
    "LinearPolicyClass": "frugalrl.irl.policies",
    "ParametricPolicy": "frugalrl.irl.policies",
    "StateFeatureFn": "frugalrl.irl.policies",
    "Aggregate": "frugalrl.irl.problem",
    "InfeasibleAs": "frugalrl.irl.problem",
    "QuadraticInEta": "frugalrl.irl.problem",
    "SlackScaling": "frugalrl.irl.problem",
    "epsilon_dgamma": "frugalrl.irl.problem",
    "project_ball": "frugalrl.irl.problem",
    "project_gamma": "frugalrl.irl.problem",
    "project_simplex": "frugalrl.irl.problem",
    "project_theta": "frugalrl.irl.problem",
    "PolicyOracle": "frugalrl.irl.validation",
}
"""Names ``frugalrl.irl`` exported before its API was curated (issue 20), with their home."""


def __getattr__(name: str) -> Any:
    home = MOVED_TO_SUBMODULES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(
        f"frugalrl.irl.{name} is a building block: import it from {home}",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(importlib.import_module(home), name)


__all__ = [
    "DEFAULT_PRESET",
    "IRL_PRESETS",
    "Distance",
    "ExpertPolicy",
    "ExpertQ",
    "IRLHistory",
    "IRLPreset",
    "IRLProblem",
    "IRLResult",
    "IRLValidation",
    "InnerOptions",
    "LQGRewardFeatures",
    "LearnedReward",
    "LinearDynamics",
    "LinearPolicy",
    "OuterOptions",
    "PotentialGrid",
    "QuadraticFormFeatures",
    "QuadraticQFeatures",
    "ThetaSet",
    "epsilon",
    "expert_and_features",
    "expert_q",
    "fit_expert_policy",
    "fit_linear_dynamics",
    "learned_reward_wrapper",
    "lqg_irl_problem",
    "lqg_optimal_affine_policy",
    "lqg_reward_features",
    "potential",
    "potential_grid",
    "scalar_lqg_irl_problem",
    "solve_irl",
    "solve_irl_grid_refine",
]
