"""Baselines for sample-aware IRL (thesis §3.2; SPEC §5): the methods a user tries first, on the
same demonstrations and features.

- :func:`behavioural_cloning` (:mod:`.bc`): least-squares linear-Gaussian policy, no env samples;
- :func:`girl`, :func:`sigma_girl` (:mod:`.girl`): Pirotta & Restelli 2016; Ramponi et al. 2020;
- :func:`apprenticeship_learning` (:mod:`.apprenticeship`): Abbeel & Ng 2004, projection and
  max-margin;
- :func:`maxent_irl_tabular`, :func:`maxent_irl_lq` (:mod:`.maxent`): Ziebart et al. 2008;
- :func:`ng_russell_lp` (:mod:`.ng_russell`): Ng & Russell 2000;
- helpers: :class:`Demonstrations`, :func:`demonstrations_from_problem`, the LQ closed forms
  :func:`lq_optimal_policy` / :func:`lq_feature_expectations`, and a test gridworld.

See ``docs/irl-baselines.md``.
"""

from __future__ import annotations

from frugalrl.irl.baselines.apprenticeship import ApprenticeshipResult, apprenticeship_learning
from frugalrl.irl.baselines.bc import BCPolicy, behavioural_cloning
from frugalrl.irl.baselines.demos import Demonstrations, demonstrations_from_problem
from frugalrl.irl.baselines.girl import GIRLResult, girl, policy_gradient_jacobians, sigma_girl
from frugalrl.irl.baselines.gridworld import gridworld_mdp, sample_tabular_trajectories
from frugalrl.irl.baselines.lq import LQPolicy, lq_feature_expectations, lq_optimal_policy
from frugalrl.irl.baselines.maxent import (
    MaxEntResult,
    maxent_irl_lq,
    maxent_irl_tabular,
    maxent_policy,
    maxent_visitation,
)
from frugalrl.irl.baselines.ng_russell import NgRussellResult, ng_russell_lp

__all__ = [
    "ApprenticeshipResult",
    "BCPolicy",
    "Demonstrations",
    "GIRLResult",
    "LQPolicy",
    "MaxEntResult",
    "NgRussellResult",
    "apprenticeship_learning",
    "behavioural_cloning",
    "demonstrations_from_problem",
    "girl",
    "gridworld_mdp",
    "lq_feature_expectations",
    "lq_optimal_policy",
    "maxent_irl_lq",
    "maxent_irl_tabular",
    "maxent_policy",
    "maxent_visitation",
    "ng_russell_lp",
    "policy_gradient_jacobians",
    "sample_tabular_trajectories",
    "sigma_girl",
]
