"""Registration of the frugalrl environments with Gymnasium (SPEC §1).

Kept apart from :mod:`frugalrl.envs` so that ``import frugalrl`` can register the ids without
importing the environments themselves (or scipy): the entry points are ``"module:attr"`` strings
that Gymnasium imports on the first ``gymnasium.make``. This module imports only Gymnasium.

Each id is registered with Gymnasium's ``max_episode_steps`` (:data:`DEFAULT_HORIZON`), so
``gymnasium.make`` wraps the env in a ``TimeLimit``, ``env.spec.max_episode_steps`` is set, and the
horizon is changed the Gymnasium way: ``gymnasium.make(id, max_episode_steps=H)``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

__all__ = [
    "DEFAULT_HORIZON",
    "ENV_DESCRIPTIONS",
    "REGISTERED_BOUNDS",
    "register_envs",
    "registered_env_ids",
]

DEFAULT_HORIZON = 50
"""Episode length of the registered ids (their ``max_episode_steps``) and of :class:`LQGEnv`
built directly when ``horizon`` is not given."""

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


def _registered_kwargs() -> dict[str, Any]:
    # The env does not truncate by itself (horizon=None): Gymnasium's TimeLimit does.
    return {**REGISTERED_BOUNDS, "horizon": None}


def register_envs() -> None:
    """Register the frugalrl ids with Gymnasium; ids already registered are left as they are.

    Called by ``import frugalrl``; calling it again does nothing.
    """
    for env_id, entry_point in _ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point=entry_point,
                max_episode_steps=DEFAULT_HORIZON,
                kwargs=_registered_kwargs(),
            )


def registered_env_ids() -> list[str]:
    """The frugalrl environment ids, in the order of :data:`ENV_DESCRIPTIONS`."""
    return list(ENV_DESCRIPTIONS)
