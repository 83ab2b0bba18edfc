"""Environments of the thesis (SPEC §1, thesis Appendix A and §3.4.3): LQG systems with closed
forms, the scalar and pitch-control LQGs, and reward-replacing wrappers.

``import frugalrl`` (or importing this package) registers the frugalrl environments with
Gymnasium, once however many times it is imported; ``gymnasium.register_envs(frugalrl)`` is the
linter-friendly spelling of that import:

- ``frugalrl/LQG-v0``: any LQG; matrices as keyword arguments of :class:`LQGEnv`.
- ``frugalrl/ScalarLQG-v0``: ``A = B = Q = R = 1`` (§3.4.3.1).
- ``frugalrl/PerturbedScalarLQG-v0``: the same with ``A`` scaled by 0.85 (Fig 3.2, right).
- ``frugalrl/PitchControl-v0``: the 3-D aircraft pitch control (§3.4.3.2).

Every registered id has ``max_episode_steps = 50`` (:data:`DEFAULT_HORIZON`): ``gymnasium.make``
wraps it in a ``TimeLimit``, ``env.spec.max_episode_steps`` is set, and
``gymnasium.make(id, max_episode_steps=H)`` changes the horizon. Spaces are float32 (what SB3
expects); ``gymnasium.make(id, dtype=np.float64)`` gives float64 observations and actions. The
registered ids bound the action to ``[-1, 1]`` and the state to ``±1000`` (both clipped,
:data:`REGISTERED_BOUNDS`), because ``check_env`` (Gymnasium's and SB3's) warns about unbounded or
unnormalized boxes; pass ``action_bound=None, state_bound=None`` to ``gymnasium.make`` for the
unbounded LQG. The Gymnasium classic-control tasks of the thesis are used as they are
(:data:`GYMNASIUM_THESIS_ENVS`); :class:`MountainCarSim` is continuous Mountain Car's step in
batched numpy with the engine power as a parameter (a simulator, right or wrong, to plan on).
"""

from __future__ import annotations

from frugalrl._registration import (
    DEFAULT_HORIZON,
    ENV_DESCRIPTIONS,
    REGISTERED_BOUNDS,
    register_envs,
    registered_env_ids,
)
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
from frugalrl.envs.lqg_env import LQGEnv, noise_covariance
from frugalrl.envs.mountaincar import MOUNTAIN_CAR_POWER, MountainCarSim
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
    "MOUNTAIN_CAR_POWER",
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
    "MountainCarSim",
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

GYMNASIUM_THESIS_ENVS: dict[str, str] = {
    "MountainCarContinuous-v0": "Gymnasium's continuous Mountain Car, used as is (App. A.2)",
    "CartPole-v1": "Gymnasium's CartPole, used as is (App. A.3)",
    "Pendulum-v1": "Gymnasium's Pendulum, the thesis's inverted pendulum, used as is (App. A.4)",
}
"""Gymnasium's own environments the thesis uses, with a one-line description each."""


register_envs()
