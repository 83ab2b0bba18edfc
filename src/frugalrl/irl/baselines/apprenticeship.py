"""Apprenticeship learning by feature-expectation matching (Abbeel & Ng 2004, ICML).

With a reward ``r_w = φᵀw``, ``‖w‖₂ ≤ 1``, the value of a policy is ``wᵀμ(π)`` with its feature
expectations ``μ(π) = E Σ_t γ^t φ(s_t, a_t)`` (eq. 4). Both algorithms alternate a forward solve of
the current reward (an "RL oracle" ``w ↦ π``) with an update of w that moves the learner's feature
expectations towards the expert's ``μ_E``:

- **max-margin** (§3, eq. 6-8): ``t⁽ⁱ⁾ = max_{t, ‖w‖₂ ≤ 1} t`` s.t.
  ``wᵀμ_E ≥ wᵀμ⁽ʲ⁾ + t`` for all j < i, a second-order-cone program solved with cvxpy + Clarabel;
- **projection** (§3.1): ``μ̄⁽ⁱ⁻¹⁾`` is the orthogonal projection of ``μ_E`` onto the line through
  ``μ̄⁽ⁱ⁻²⁾`` and ``μ⁽ⁱ⁻¹⁾``; ``w⁽ⁱ⁾ = μ_E - μ̄⁽ⁱ⁻¹⁾``, ``t⁽ⁱ⁾ = ‖μ_E - μ̄⁽ⁱ⁻¹⁾‖₂``.

Both stop when ``t ≤ ε`` or after ``max_iter`` oracle calls. The oracle and the feature
expectations are callables, so the same code runs on finite MDPs (value iteration, exact
occupancies) and on LQG (Riccati, :func:`~.lq.lq_feature_expectations`). If the oracle raises
:class:`~frugalrl.errors.InfeasibleError` (a reward with no optimal policy, e.g. a convex LQ
reward), the loop stops and the result says so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, Literal, TypeVar

import cvxpy
import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import InfeasibleError, ParameterError, ShapeError

cp: Any = cvxpy  # cvxpy's type hints do not export its atoms (norm, sum_squares, ...)

__all__ = ["ApprenticeshipResult", "apprenticeship_learning"]

P = TypeVar("P")


@dataclass(frozen=True)
class ApprenticeshipResult(Generic[P]):
    """The iterates of apprenticeship learning."""

    weights: FloatArray
    """(k,) the last reward weights w (unit norm)."""
    margins: FloatArray
    """(i,) the margins ``t⁽ⁱ⁾`` (max-margin) or distances ``‖μ_E - μ̄‖`` (projection)."""
    policies: tuple[P, ...]
    """The oracle's policies ``π⁽⁰⁾, π⁽¹⁾, …`` (π⁽⁰⁾ is the initial policy)."""
    feature_expectations: FloatArray
    """(i+1, k) ``μ(π⁽ʲ⁾)``."""
    best: int
    """Index of the policy whose ``μ`` is closest to ``μ_E``."""
    converged: bool
    """Whether ``t ≤ ε`` was reached."""
    stopped: str
    """Why the loop ended: ``"converged"``, ``"max_iter"`` or ``"oracle_failed: …"``."""
    method: str
    """``"max_margin"`` or ``"projection"``."""


def _max_margin_step(mu_e: FloatArray, mus: FloatArray) -> tuple[FloatArray, float]:
    w = cp.Variable(mu_e.size)
    t = cp.Variable()
    cons = [cp.norm(w, 2) <= 1, (mu_e[None, :] - mus) @ w >= t]
    prob = cp.Problem(cp.Maximize(t), cons)
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise InfeasibleError(f"the max-margin program failed: {exc}") from None
    if w.value is None or t.value is None:
        raise InfeasibleError(f"the max-margin program ended with status {prob.status}")
    return np.asarray(w.value, dtype=np.float64), float(t.value)


def apprenticeship_learning(
    mu_expert: ArrayLike,
    oracle: Callable[[FloatArray], P],
    feature_expectations: Callable[[P], Any],
    initial_policy: P,
    *,
    method: Literal["projection", "max_margin"] = "projection",
    epsilon: float = 1e-3,
    max_iter: int = 30,
) -> ApprenticeshipResult[P]:
    """Abbeel & Ng (2004) apprenticeship learning (module docstring).

    Args:
        mu_expert: (k,) the expert's feature expectations ``μ_E`` (from demonstrations).
        oracle: optimal policy for the reward ``φᵀw`` (forward RL or a closed form).
        feature_expectations: ``μ(π)`` (k,) of a policy.
        initial_policy: ``π⁽⁰⁾`` (e.g. a random or zero policy).
        method: ``"projection"`` (§3.1) or ``"max_margin"`` (§3).
        epsilon: stop when the margin ``t ≤ ε``.
        max_iter: oracle calls at most.
    """
    mu_e = as_float_array("mu_expert", mu_expert, ndim=1, allow_empty=False)
    if method not in ("projection", "max_margin"):
        raise ParameterError(f"method must be 'projection' or 'max_margin', got {method!r}")
    if not (np.isfinite(epsilon) and epsilon > 0):
        raise ParameterError(f"epsilon must be > 0, got {epsilon!r}")
    if isinstance(max_iter, bool) or int(max_iter) < 1:
        raise ParameterError(f"max_iter must be an integer >= 1, got {max_iter!r}")

    def mu_of(pi: P) -> FloatArray:
        mu = as_float_array("feature_expectations(policy)", feature_expectations(pi), ndim=1)
        if mu.shape != mu_e.shape:
            raise ShapeError(f"feature_expectations returned {mu.shape}, expected {mu_e.shape}")
        return mu

    policies: list[P] = [initial_policy]
    mus = [mu_of(initial_policy)]
    margins: list[float] = []
    mu_bar = mus[0]
    w = np.zeros_like(mu_e)
    stopped = "max_iter"
    for i in range(int(max_iter)):
        if method == "max_margin":
            w, t = _max_margin_step(mu_e, np.asarray(mus))
        else:
            if i > 0:
                d = mus[-1] - mu_bar
                dd = float(d @ d)
                if dd > 0:
                    mu_bar = mu_bar + float(d @ (mu_e - mu_bar)) / dd * d
            w = mu_e - mu_bar
            t = float(np.linalg.norm(w))
            w = w / t if t > 0 else w
        margins.append(t)
        if t <= epsilon:
            stopped = "converged"
            break
        try:
            pi = oracle(w)
        except InfeasibleError as exc:
            stopped = f"oracle_failed: {exc}"
            break
        policies.append(pi)
        mus.append(mu_of(pi))
    M = np.asarray(mus)
    best = int(np.argmin(np.linalg.norm(M - mu_e, axis=1)))
    return ApprenticeshipResult(
        weights=np.asarray(w, dtype=np.float64),
        margins=np.asarray(margins),
        policies=tuple(policies),
        feature_expectations=M,
        best=best,
        converged=stopped == "converged",
        stopped=stopped,
        method=method,
    )
