"""The scalar LQG of the sample-aware IRL experiments and its perturbed variant (thesis §3.4.3.1).

The scalar problem has ``A = B = Q = R = 1``, so the hidden expert reward is
``r^E(s, a) = -s² - a²`` and the expert, optimal for ``γ^E = 0.9``, is ``π^E(s) ≈ -0.588 s``
(3.58). The perturbed problem of Fig 3.2 (right) scales the dynamics ``A`` by 0.85 and keeps
everything else.

Process noise: the thesis does not state it for the scalar case, and its Q-features
``ψ = [s², a², sa]`` (§3.4.3.1) have no constant column, which only represents the exact
Q-function of a noise-free system (noise adds a constant ``γ/(1-γ) tr(S V)``). The default is
therefore ``noise=0.0``; pass a variance to get an LQG with ``v ~ N(0, noise)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from frugalrl._validation import as_float_array
from frugalrl.envs.lqg import LQGSystem
from frugalrl.envs.lqg_env import LQGEnv, noise_covariance

__all__ = [
    "EXPERT_DISCOUNT",
    "PERTURBED_A_SCALE",
    "make_perturbed_scalar_lqg_env",
    "make_scalar_lqg_env",
    "perturbed_scalar_lqg_system",
    "scalar_lqg_system",
]

EXPERT_DISCOUNT = 0.9
"""Discount ``γ^E`` the scalar expert is optimal for (3.58)."""

PERTURBED_A_SCALE = 0.85
"""Factor applied to ``A`` in the perturbed scalar LQG (Fig 3.2, right)."""


def scalar_lqg_system(*, noise: float = 0.0, goal: float = 0.0, a_scale: float = 1.0) -> LQGSystem:
    """Scalar LQG ``x' = a_scale·x + u + v``, ``v ~ N(0, noise)``, reward ``-(x-x̄)² - (u-ū)²``.

    ``goal`` is the shifted goal ``s̄`` of §3.4.3.1 (its equilibrium action is
    ``ū = (1 - a_scale) s̄``); ``a_scale=0.85`` is the perturbed system of Fig 3.2.
    """
    a = as_float_array("a_scale", a_scale, ndim=0)
    one = np.ones((1, 1))
    g = as_float_array("goal", goal, ndim=0).reshape(1)
    return LQGSystem(a.reshape(1, 1), one, one, one, noise_covariance(noise, 1), g)


def perturbed_scalar_lqg_system(*, noise: float = 0.0, goal: float = 0.0) -> LQGSystem:
    """The scalar LQG with ``A`` scaled by :data:`PERTURBED_A_SCALE` = 0.85 (Fig 3.2, right)."""
    return scalar_lqg_system(noise=noise, goal=goal, a_scale=PERTURBED_A_SCALE)


def make_scalar_lqg_env(
    *, noise: float = 0.0, goal: float = 0.0, a_scale: float = 1.0, **env_kwargs: Any
) -> LQGEnv:
    """:class:`LQGEnv` of :func:`scalar_lqg_system`; ``env_kwargs`` go to :class:`LQGEnv`
    (``horizon``, ``init_low``, ``init_high``, ``state_bound``, ``action_bound``, ``render_mode``).
    Entry point of ``frugalrl/ScalarLQG-v0``."""
    return LQGEnv(system=scalar_lqg_system(noise=noise, goal=goal, a_scale=a_scale), **env_kwargs)


def make_perturbed_scalar_lqg_env(
    *, noise: float = 0.0, goal: float = 0.0, **env_kwargs: Any
) -> LQGEnv:
    """:class:`LQGEnv` of :func:`perturbed_scalar_lqg_system`; entry point of
    ``frugalrl/PerturbedScalarLQG-v0``."""
    return LQGEnv(system=perturbed_scalar_lqg_system(noise=noise, goal=goal), **env_kwargs)
