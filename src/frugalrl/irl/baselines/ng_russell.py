"""The Ng-Russell linear program for IRL on a finite MDP (Ng & Russell 2000, ICML, §3.2).

Given the transition matrices ``P_a`` and the expert's (deterministic) policy π, a state reward
``R`` makes π optimal iff ``(P_π - P_a)(I - γP_π)⁻¹R ⪰ 0`` for every action a (Theorem 3, with
the row of state s taken at its own expert action). Among those rewards the LP picks one that
makes π optimal by the largest margin, with an ℓ₁ penalty for simplicity (§3.2, the LP after
Theorem 3):

    max_R  Σ_s min_{a ≠ π(s)} [(P_π(s) - P_a(s))(I - γP_π)⁻¹R] - λ‖R‖₁
    s.t.   (P_π - P_a)(I - γP_π)⁻¹R ⪰ 0  for all a,   |R_s| ≤ R_max.

The min and the ℓ₁ norm become linear with auxiliary variables ``t_s`` and ``u_s``; solved with
``scipy.optimize.linprog`` (HiGHS).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray
from frugalrl.errors import InfeasibleError, ParameterError, ShapeError
from frugalrl.rl.tabular import FiniteMDP

__all__ = ["NgRussellResult", "ng_russell_lp"]


@dataclass(frozen=True)
class NgRussellResult:
    """The reward found by the Ng-Russell LP."""

    reward: FloatArray
    """(S,) state reward R."""
    margins: FloatArray
    """(S,) ``min_{a ≠ π(s)}`` of the advantage of the expert's action under R."""
    objective: float
    """``Σ margins - λ‖R‖₁``."""


def ng_russell_lp(
    mdp: FiniteMDP, expert_policy: ArrayLike, *, l1: float = 0.0, r_max: float = 1.0
) -> NgRussellResult:
    """Solve the Ng-Russell LP (module docstring) for the expert's action per state.

    Args:
        mdp: the finite MDP (its reward is ignored; ``P`` and γ are used).
        expert_policy: (S,) the expert's action index in each state.
        l1: ``λ ≥ 0`` of the ℓ₁ penalty.
        r_max: bound ``R_max > 0`` on ``|R_s|``.
    """
    pi = np.asarray(expert_policy)
    S, A = mdp.n_states, mdp.n_actions
    if pi.shape != (S,) or not np.issubdtype(pi.dtype, np.integer):
        raise ShapeError(f"expert_policy must be ({S},) integer actions, got {pi.shape} {pi.dtype}")
    if np.any((pi < 0) | (pi >= A)):
        raise ParameterError(f"expert_policy actions must lie in [0, {A})")
    if A < 2:
        raise ParameterError("the LP needs at least two actions")
    lam, rmax = float(l1), float(r_max)
    if not (np.isfinite(lam) and lam >= 0) or not (np.isfinite(rmax) and rmax > 0):
        raise ParameterError(f"need l1 >= 0 and r_max > 0, got {l1!r}, {r_max!r}")
    idx = np.arange(S)
    P_pi = mdp.P[idx, pi, :]  # (S, S)
    M = np.linalg.solve(np.eye(S) - mdp.gamma * P_pi, np.eye(S))  # (I - γP_π)⁻¹
    # G[s, a, :] R = advantage row of state s for action a.
    G = np.einsum("st,tu->su", P_pi, M)[:, None, :] - np.einsum("sat,tu->sau", mdp.P, M)
    other = np.ones((S, A), dtype=bool)
    other[idx, pi] = False
    rows_s, rows_a = np.nonzero(other)
    Gr = G[rows_s, rows_a, :]  # (S(A-1), S)
    nr = Gr.shape[0]
    # Variables x = [R (S), t (S), u (S)]; minimize -Σt + λΣu.
    c = np.concatenate([np.zeros(S), -np.ones(S), lam * np.ones(S)])
    E = np.zeros((nr, S))
    E[np.arange(nr), rows_s] = 1.0
    Z = np.zeros((nr, S))
    eye = np.eye(S)
    A_ub = np.vstack(
        [
            np.hstack([-Gr, E, Z]),  # t_s ≤ G R
            np.hstack([-Gr, Z, Z]),  # G R ≥ 0
            np.hstack([eye, np.zeros((S, S)), -eye]),  # R ≤ u
            np.hstack([-eye, np.zeros((S, S)), -eye]),  # -R ≤ u
        ]
    )
    b_ub = np.zeros(A_ub.shape[0])
    bounds = [(-rmax, rmax)] * S + [(None, None)] * S + [(0, None)] * S
    res = scipy.optimize.linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0 or res.x is None:
        raise InfeasibleError(f"the Ng-Russell LP failed: {res.message}")
    R = np.asarray(res.x[:S], dtype=np.float64)
    adv = np.where(other, np.einsum("sau,u->sa", G, R), np.inf)
    return NgRussellResult(R, adv.min(axis=1), -float(res.fun))
