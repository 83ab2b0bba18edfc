"""Forward RL (SPEC §4, thesis Chapter 2): LSTDQ and LSPI, tabular policy and value iteration,
REINFORCE with linear-Gaussian policies, and DDPG through Stable-Baselines3."""

from typing import TYPE_CHECKING, Any

from frugalrl.rl.lspi import (
    DiscreteLSPIResult,
    QuadraticLSPIResult,
    greedy_affine_policy,
    lspi_discrete,
    lspi_quadratic,
    quadratic_q_form,
    stacked_action_features,
    tabular_features,
)
from frugalrl.rl.lstdq import LSTDQFactorization, lstdq, lstdq_factorize
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import (
    BatchRollout,
    GymnasiumRollout,
    LearningCurve,
    ReinforceConfig,
    ReinforceResult,
    policy_gradient,
    reinforce,
)
from frugalrl.rl.tabular import (
    FiniteMDP,
    MDPSolution,
    bellman_residual,
    greedy_policy,
    policy_evaluation,
    policy_iteration,
    q_from_v,
    random_finite_mdp,
    sample_transitions,
    value_iteration,
)

if TYPE_CHECKING:
    from frugalrl.rl.ddpg import (
        THESIS_DDPG,
        AnnealedActionNoise,
        DDPGConfig,
        DDPGTrainingCurve,
        load_ddpg,
        load_ddpg_policy,
        make_ddpg,
        save_ddpg,
        save_ddpg_policy,
        train_ddpg,
    )

# DDPG pulls in torch and Stable-Baselines3 (seconds of import time): load it on first use only.
_LAZY_DDPG = {
    "THESIS_DDPG",
    "AnnealedActionNoise",
    "DDPGConfig",
    "DDPGTrainingCurve",
    "load_ddpg",
    "load_ddpg_policy",
    "make_ddpg",
    "save_ddpg",
    "save_ddpg_policy",
    "train_ddpg",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY_DDPG:
        from frugalrl.rl import ddpg

        return getattr(ddpg, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "THESIS_DDPG",
    "AnnealedActionNoise",
    "BatchRollout",
    "DDPGConfig",
    "DDPGTrainingCurve",
    "DiscreteLSPIResult",
    "FiniteMDP",
    "GymnasiumRollout",
    "LSTDQFactorization",
    "LearningCurve",
    "LinearGaussianPolicy",
    "MDPSolution",
    "QuadraticLSPIResult",
    "ReinforceConfig",
    "ReinforceResult",
    "bellman_residual",
    "greedy_affine_policy",
    "greedy_policy",
    "load_ddpg",
    "load_ddpg_policy",
    "lspi_discrete",
    "lspi_quadratic",
    "lstdq",
    "lstdq_factorize",
    "make_ddpg",
    "policy_evaluation",
    "policy_gradient",
    "policy_iteration",
    "q_from_v",
    "quadratic_q_form",
    "random_finite_mdp",
    "reinforce",
    "sample_transitions",
    "save_ddpg",
    "save_ddpg_policy",
    "stacked_action_features",
    "tabular_features",
    "train_ddpg",
    "value_iteration",
]
