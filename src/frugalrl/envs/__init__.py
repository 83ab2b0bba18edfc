"""Environments of the thesis (SPEC §1, thesis Appendix A and §3.4.3): LQG systems with closed
forms, the scalar and pitch-control LQGs, and reward-replacing wrappers.

Importing this package registers the frugalrl environments with Gymnasium (once, however many
times it is imported):

- ``frugalrl/LQG-v0``: any LQG; matrices as keyword arguments of :class:`LQGEnv`.
- ``frugalrl/ScalarLQG-v0``: ``A = B = Q = R = 1`` (§3.4.3.1).
- ``frugalrl/PerturbedScalarLQG-v0``: the same with ``A`` scaled by 0.85 (Fig 3.2, right).
- ``frugalrl/PitchControl-v0``: the 3-D aircraft pitch control (§3.4.3.2).

The registered ids bound the action to ``[-1, 1]`` and the state to ``±1000`` (both clipped,
:data:`REGISTERED_BOUNDS`), because ``gymnasium.utils.env_checker.check_env`` warns about
unbounded or unnormalized boxes; pass ``action_bound=None, state_bound=None`` to
``gymnasium.make`` for the unbounded LQG. The Gymnasium classic-control tasks of the thesis are
used as they are (:data:`GYMNASIUM_THESIS_ENVS`).
"""

from __future__ import annotations

import gymnasium as gym

from frugalrl.envs.lqg import (
    BatchedLQG,
    LQGSystem,
    QuadraticForm,
    affine_policy_q,
    affine_policy_value,
    equilibrium_action,
    lqg_reward,
    lqg_step,
    optimal_gain,
    optimal_policy,
    riccati_solution,
)
from frugalrl.envs.lqg_env import DEFAULT_HORIZON, LQGEnv, noise_covariance
from frugalrl.envs.pitch import (
    PITCH_A_D_PRINTED,
    PITCH_B_D_PRINTED,
    PITCH_Q,
    PITCH_R,
    PITCH_SAMPLING_PERIOD,
    PITCH_SHIFTED_GOAL,
    cost_equivalent_goal,
    discretize_zoh,
    make_pitch_control_env,
    pitch_continuous,
    pitch_control_system,
)
from frugalrl.envs.scalar import (
    EXPERT_DISCOUNT,
    PERTURBED_A_SCALE,
    make_perturbed_scalar_lqg_env,
    make_scalar_lqg_env,
    perturbed_scalar_lqg_system,
    scalar_lqg_system,
)
from frugalrl.envs.wrappers import BatchRewardFn, RewardFunctionWrapper

__all__ = [
    "DEFAULT_HORIZON",
    "ENV_DESCRIPTIONS",
    "EXPERT_DISCOUNT",
    "GYMNASIUM_THESIS_ENVS",
    "PERTURBED_A_SCALE",
    "PITCH_A_D_PRINTED",
    "PITCH_B_D_PRINTED",
    "PITCH_Q",
    "PITCH_R",
    "PITCH_SAMPLING_PERIOD",
    "PITCH_SHIFTED_GOAL",
    "REGISTERED_BOUNDS",
    "BatchRewardFn",
    "BatchedLQG",
    "LQGEnv",
    "LQGSystem",
    "QuadraticForm",
    "RewardFunctionWrapper",
    "affine_policy_q",
    "affine_policy_value",
    "cost_equivalent_goal",
    "discretize_zoh",
    "equilibrium_action",
    "lqg_reward",
    "lqg_step",
    "make_perturbed_scalar_lqg_env",
    "make_pitch_control_env",
    "make_scalar_lqg_env",
    "noise_covariance",
    "optimal_gain",
    "optimal_policy",
    "perturbed_scalar_lqg_system",
    "pitch_continuous",
    "pitch_control_system",
    "register_envs",
    "registered_env_ids",
    "riccati_solution",
    "scalar_lqg_system",
]

REGISTERED_BOUNDS: dict[str, float] = {"action_bound": 1.0, "state_bound": 1000.0}
"""Bounds the registered ids pass to :class:`LQGEnv`. No action sequence within the action bound
reaches the state bound within the default 50-step horizon from ``[-1, 1]^n`` without noise (at
most ≈ 51 for the scalar LQG, ≈ 150 for pitch control), and the expert policies of §3.4.3 act
inside ``[-1, 1]`` there (|u| ≤ 0.59 scalar, ≤ 0.87 pitch)."""

_ENTRY_POINTS: dict[str, str] = {
    "frugalrl/LQG-v0": "frugalrl.envs.lqg_env:LQGEnv",
    "frugalrl/ScalarLQG-v0": "frugalrl.envs.scalar:make_scalar_lqg_env",
    "frugalrl/PerturbedScalarLQG-v0": "frugalrl.envs.scalar:make_perturbed_scalar_lqg_env",
    "frugalrl/PitchControl-v0": "frugalrl.envs.pitch:make_pitch_control_env",
}

ENV_DESCRIPTIONS: dict[str, str] = {
    "frugalrl/LQG-v0": "generic LQG x' = Ax + Bu + v (App. A.1); pass A, B, Q, R, V, goal",
    "frugalrl/ScalarLQG-v0": "scalar LQG A = B = Q = R = 1; expert gain 0.588 at γ 0.9 (§3.4.3.1)",
    "frugalrl/PerturbedScalarLQG-v0": "scalar LQG with A scaled by 0.85 (§3.4.3.1, Fig 3.2 right)",
    "frugalrl/PitchControl-v0": "aircraft pitch control, 3-D LQG sampled at 1 s (§3.4.3.2, 3.61)",
}
"""One-line description of each frugalrl environment id (for ``frugalrl envs``)."""

GYMNASIUM_THESIS_ENVS: dict[str, str] = {
    "MountainCarContinuous-v0": "Gymnasium's continuous Mountain Car, used as is (App. A.2)",
    "CartPole-v1": "Gymnasium's CartPole, used as is (App. A.3)",
    "Pendulum-v1": "Gymnasium's Pendulum, the thesis's inverted pendulum, used as is (App. A.4)",
}
"""Gymnasium's own environments the thesis uses, with a one-line description each."""


def register_envs() -> None:
    """Register the frugalrl ids with Gymnasium; ids already registered are left as they are."""
    for env_id, entry_point in _ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, kwargs=dict(REGISTERED_BOUNDS))


def registered_env_ids() -> list[str]:
    """The frugalrl environment ids, in the order of :data:`ENV_DESCRIPTIONS`."""
    return list(ENV_DESCRIPTIONS)


register_envs()
