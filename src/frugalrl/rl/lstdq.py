"""Least-squares temporal-difference Q evaluation, LSTDQ (thesis eqs. 2.31-2.34).

For Q-features ``ψ`` and a target policy ``π``, LSTDQ solves ``Â ω = b̂`` with

    Â(γ) = Ψᵀ (Ψ - γ Ψ') / n,        b̂ = Ψᵀ r / n,

where ``Ψ`` stacks ``ψ(s, a)`` and ``Ψ'`` stacks ``ψ(s', π(s'))`` (zero rows where ``s'`` is
terminal). The solution is linear in the reward, so :func:`lstdq_factorize` factorizes ``Â(γ)``
once and :meth:`LSTDQFactorization.solve` serves any number of rewards: for reward features ``Φ``,
``ω(θ, γ) = Â(γ)⁻¹ (ΨᵀΦ/n) θ`` (SPEC §4).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from frugalrl._validation import FloatArray, as_float_array, check_discount, check_rows
from frugalrl.errors import EmptyDataError, IllConditionedError, ParameterError, ShapeError

__all__ = ["LSTDQFactorization", "lstdq", "lstdq_factorize"]

#: Largest condition number of ``Â`` accepted before :class:`IllConditionedError` is raised.
MAX_CONDITION = 1e12


@dataclass(frozen=True)
class LSTDQFactorization:
    """LU factorization of ``Â(γ) + ridge·I`` for one dataset and one discount γ."""

    psi: FloatArray
    """(n, d) features ``ψ(s, a)`` of the dataset."""
    gamma: float
    """Discount factor the factorization was made for."""
    ridge: float
    """Ridge term added to the diagonal of ``Â``."""
    lu: tuple[FloatArray, Any]
    """``scipy.linalg.lu_factor`` output of ``Â + ridge·I``."""
    condition: float
    """Condition number (2-norm) of ``Â + ridge·I``."""

    @property
    def n(self) -> int:
        """Number of transitions."""
        return int(self.psi.shape[0])

    @property
    def dim(self) -> int:
        """Feature dimension d."""
        return int(self.psi.shape[1])

    def reward_moments(self, rewards: Any) -> FloatArray:
        """``Ψᵀ r / n`` for rewards (n,) or (n, k); (d,) or (d, k)."""
        r = as_float_array("rewards", rewards, ndim=(1, 2))
        check_rows("rewards", r, self.n)
        return np.asarray(self.psi.T @ r / self.n, dtype=np.float64)

    def solve_moments(self, b: Any) -> FloatArray:
        """``(Â + ridge·I)⁻¹ b`` for precomputed moments ``b`` (d,) or (d, k)."""
        b = as_float_array("b", b, ndim=(1, 2))
        if b.shape[0] != self.dim:
            raise ShapeError(f"b has {b.shape[0]} rows, expected {self.dim}")
        return np.asarray(scipy.linalg.lu_solve(self.lu, b), dtype=np.float64)

    def solve(self, rewards: Any) -> FloatArray:
        """Q-weights ``ω`` for rewards (n,) → (d,), or k rewards at once (n, k) → (d, k)."""
        return self.solve_moments(self.reward_moments(rewards))


def lstdq_factorize(
    psi: Any,
    psi_next: Any,
    gamma: float,
    *,
    terminated: Any | None = None,
    ridge: float = 0.0,
    max_condition: float = MAX_CONDITION,
) -> LSTDQFactorization:
    """Build and factorize ``Â(γ) = Ψᵀ(Ψ - γΨ')/n + ridge·I`` (2.33).

    Args:
        psi: (n, d) features ``ψ(s_i, a_i)``.
        psi_next: (n, d) features ``ψ(s'_i, π(s'_i))`` of the target policy.
        gamma: discount in [0, 1).
        terminated: optional (n,) booleans; where True, ``ψ(s', π(s'))`` is taken as zero.
        ridge: non-negative Tikhonov term added to the diagonal.
        max_condition: a larger condition number raises :class:`IllConditionedError`.

    Raises:
        IllConditionedError: ``Â`` is singular or its condition number exceeds ``max_condition``
            (typically linearly dependent features or too little exploration in the data).
    """
    gamma = check_discount(gamma)
    psi = as_float_array("psi", psi, ndim=2)
    psi_next = as_float_array("psi_next", psi_next, ndim=2)
    if psi.shape[0] == 0:
        raise EmptyDataError("LSTDQ needs at least one transition")
    if psi_next.shape != psi.shape:
        raise ShapeError(f"psi_next has shape {psi_next.shape}, expected {psi.shape}")
    if ridge < 0 or not np.isfinite(ridge):
        raise ParameterError(f"ridge must be a finite number >= 0, got {ridge!r}")
    if not (np.isfinite(max_condition) and max_condition > 1):
        raise ParameterError(f"max_condition must be a finite number > 1, got {max_condition!r}")
    if terminated is not None:
        raw = np.asarray(terminated).reshape(-1)
        if raw.dtype != np.bool_ and not np.all(np.isin(raw, (0, 1))):
            raise ShapeError("terminated must hold booleans (or 0/1)")
        term = raw.astype(bool)
        check_rows("terminated", term, psi.shape[0])
        psi_next = np.where(term[:, None], 0.0, psi_next)
    n, d = psi.shape
    A = psi.T @ (psi - gamma * psi_next) / n
    if ridge:
        A = A + ridge * np.eye(d)
    cond = float(np.linalg.cond(A))
    if not np.isfinite(cond) or cond > max_condition:
        raise IllConditionedError(
            f"the LSTDQ matrix Â (d={d}, n={n}) has condition number {cond:.3g} > "
            f"{max_condition:.0e}: the features are linearly dependent on the data or the data "
            "do not explore enough; add exploration noise, remove redundant features, or set a "
            "ridge term"
        )
    lu = scipy.linalg.lu_factor(A, check_finite=False)
    return LSTDQFactorization(psi=psi, gamma=gamma, ridge=float(ridge), lu=lu, condition=cond)


def lstdq(
    psi: Any,
    psi_next: Any,
    rewards: Any,
    gamma: float,
    *,
    terminated: Any | None = None,
    ridge: float = 0.0,
) -> FloatArray:
    """LSTDQ weights ``ω = Â(γ)⁻¹ b̂`` (2.34) so that ``Q̂(s, a) = ψ(s, a)ᵀ ω``.

    ``rewards`` may be (n,) or (n, k); the result is (d,) or (d, k).
    """
    fac = lstdq_factorize(psi, psi_next, gamma, terminated=terminated, ridge=ridge)
    return fac.solve(rewards)
