"""GIRL and Σ-GIRL: reward weights under which the expert's policy gradient vanishes.

For a reward linear in features, ``r_ω = φᵀω``, the gradient of the expected return of the
expert's parametric policy ``π_η`` is linear in ω: ``∇_η J(η; ω) = D(η) ω`` with the Jacobian
``D = [∇_η J_1, …, ∇_η J_k]`` of the per-feature returns. If the expert is optimal for some ω in
the policy class, its gradient vanishes there.

- **GIRL** (Pirotta & Restelli 2016, "Inverse reinforcement learning through policy gradient
  minimization", AAAI, eq. 7 with the squared ℓ₂ norm): ``ω̂ = argmin_{ω ∈ Δ} ‖D̂ ω‖²₂`` over the
  simplex, a convex quadratic program (solved with cvxpy + Clarabel).
- **Σ-GIRL** (Ramponi, Likmeta, Metelli, Tirinzoni & Restelli 2020, "Truly batch model-free inverse
  reinforcement learning about multiple intentions", AISTATS, §4): the Jacobian estimate is
  Gaussian, ``vec(D̂) ~ N(vec(D), Σ/n)``; find the closest (Mahalanobis) Jacobian that has a zero
  gradient for some ω ∈ Δ. For fixed ω, minimizing over D under ``Dω = 0`` has the closed form
  ``(D̂ω)ᵀ Σ_ω⁻¹ (D̂ω)`` with ``Σ_ω = Cov(D̂ᵢω)/n`` the covariance of the gradient estimate of
  ``r_ω`` — the statistic minimized here over the simplex (SLSQP from the vertices and the centre).

:func:`policy_gradient_jacobians` estimates the per-trajectory ``D̂ᵢ`` with G(PO)MDP (Baxter &
Bartlett 2001) and its component-wise optimal per-step baseline, from demonstrations and the
expert's policy (usually its behavioural-cloning fit, :func:`~.bc.behavioural_cloning`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import cvxpy
import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.errors import EmptyDataError, InfeasibleError, ParameterError, ShapeError
from frugalrl.irl.baselines.demos import Demonstrations

cp: Any = cvxpy  # cvxpy's type hints do not export its atoms (norm, sum_squares, ...)

__all__ = ["GIRLResult", "girl", "policy_gradient_jacobians", "sigma_girl"]

_TIGHT = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12}
"""Clarabel tolerances: the optimum often lies on a face of the simplex."""

ScoreFn = Callable[[FloatArray, FloatArray], Any]
"""Batched score ``∇_η log π_η(a|s)``: (states (N, d_s), actions (N, d_a)) → (N, d_η)."""
FeatureFn = Callable[[FloatArray, FloatArray], Any]
"""Batched reward features ``φ(s, a)``: (N, d_s), (N, d_a) → (N, k)."""


@dataclass(frozen=True)
class GIRLResult:
    """Reward weights of GIRL or Σ-GIRL."""

    weights: FloatArray
    """(k,) weights ω on the simplex (on the unit sphere with ``girl(..., weights="sphere")``)."""
    objective: float
    """``‖D̂ω‖²`` (GIRL) or the Mahalanobis statistic (Σ-GIRL) at ω."""
    gradient_norm: float
    """``‖D̂ω‖₂``: the norm of the expert's estimated policy gradient under ``r_ω``."""
    method: str
    """``"girl"``, ``"girl_sphere"`` (``girl(..., weights="sphere")``) or ``"sigma_girl"``."""


def policy_gradient_jacobians(
    demos: Demonstrations,
    score: ScoreFn,
    features: FeatureFn,
    gamma: float,
) -> FloatArray:
    """Per-trajectory G(PO)MDP estimates ``D̂ᵢ`` (n, d_η, k) of the Jacobian ``∂∇_η J/∂ω``.

    ``D̂ᵢ[j, c] = Σ_t Cᵢₜⱼ (γ^t φ_c(sᵢₜ, aᵢₜ) - b_{t j c})`` with
    ``Cᵢₜ = Σ_{t'≤t} ∇_η log π(aᵢₜ'|sᵢₜ')`` and the component-wise optimal baseline
    ``b_{tjc} = E[C²ₜⱼ γ^t φ_c] / E[C²ₜⱼ]``; the mean over
    trajectories is the usual G(PO)MDP gradient of each feature's return.
    """
    g = check_discount(gamma, allow_one=True)
    n, h = demos.n_trajectories, demos.horizon
    s, a = demos.flat()
    sc = as_float_array("score(states, actions)", score(s, a), ndim=2)
    ph = as_float_array("features(states, actions)", features(s, a), ndim=(1, 2))
    ph = ph.reshape(-1, 1) if ph.ndim == 1 else ph
    if sc.shape[0] != n * h or ph.shape[0] != n * h:
        raise ShapeError(
            f"score and features must return one row per demonstrated step ({n * h}), got "
            f"{sc.shape[0]} and {ph.shape[0]}"
        )
    C = np.cumsum(sc.reshape(n, h, -1), axis=1)  # (n, h, d)
    R = ph.reshape(n, h, -1) * (g ** np.arange(h))[None, :, None]  # (n, h, k)
    C2 = C * C
    num = np.einsum("itj,itk->tjk", C2, R) / n
    den = np.mean(C2, axis=0)[:, :, None]
    b = np.divide(num, den, out=np.zeros_like(num), where=den > 0)
    return np.asarray(
        np.einsum("itj,itk->ijk", C, R) - np.einsum("itj,tjk->ijk", C, b), dtype=np.float64
    )


def _jacobian(jac: ArrayLike) -> FloatArray:
    D = as_float_array("jacobian", jac, ndim=(2, 3))
    if D.size == 0:
        raise EmptyDataError("the Jacobian estimate is empty")
    return D


def girl(jacobian: ArrayLike, *, weights: Literal["simplex", "sphere"] = "simplex") -> GIRLResult:
    """GIRL: ``argmin_{ω ∈ Δ} ‖D̂ω‖²`` (Pirotta & Restelli 2016, eq. 7), a QP solved by Clarabel.

    ``jacobian`` is the (d_η, k) estimate ``D̂``, or per-trajectory estimates (n, d_η, k) whose
    mean is used. ``weights = "sphere"``: ``argmin_{‖ω‖₂ = 1} ‖D̂ω‖²`` instead, for features
    whose weights take both signs: the right singular vector of ``D̂`` of its smallest singular
    value (a null vector when k > d_η), defined up to its sign, returned with its
    largest-magnitude entry negative; ``±ω`` give the same gradient norm, and only one of
    ``r_{±ω}`` can be concave in the action. The minimizer is unique only when the smallest
    singular value is simple, e.g. not when k > d_η + 1.
    """
    D = _jacobian(jacobian)
    D = D.mean(axis=0) if D.ndim == 3 else D
    if weights == "sphere":
        scale = float(np.max(np.abs(D))) or 1.0
        _, _, vt = np.linalg.svd(D / scale, full_matrices=True)
        ws = np.asarray(vt[-1], dtype=np.float64)
        ws = -ws if ws[int(np.argmax(np.abs(ws)))] > 0 else ws
        gn = float(np.linalg.norm(D @ ws))
        return GIRLResult(ws, gn**2, gn, "girl_sphere")
    if weights != "simplex":
        raise ParameterError(f"weights must be 'simplex' or 'sphere', got {weights!r}")
    k = D.shape[1]
    scale = float(np.max(np.abs(D))) or 1.0
    w = cp.Variable(k)
    prob = cp.Problem(cp.Minimize(cp.sum_squares((D / scale) @ w)), [w >= 0, cp.sum(w) == 1])
    try:
        prob.solve(solver=cp.CLARABEL, **_TIGHT)
    except cp.error.SolverError as exc:
        raise InfeasibleError(f"GIRL's quadratic program failed: {exc}") from None
    if w.value is None:
        raise InfeasibleError(f"GIRL's quadratic program ended with status {prob.status}")
    ww = np.clip(np.asarray(w.value, dtype=np.float64), 0.0, None)
    ww = ww / ww.sum()
    gn = float(np.linalg.norm(D @ ww))
    return GIRLResult(ww, gn**2, gn, "girl")


def sigma_girl(jacobians: ArrayLike, *, ridge: float = 1e-8) -> GIRLResult:
    """Σ-GIRL: ``argmin_{ω ∈ Δ} (D̂ω)ᵀ Σ_ω⁻¹ (D̂ω)`` (Ramponi et al. 2020, §4; module docstring).

    ``jacobians`` (n, d_η, k) are per-trajectory estimates (n ≥ 2); ``Σ_ω`` is the sample
    covariance of ``D̂ᵢω`` divided by n, plus ``ridge·tr/d`` for conditioning.
    """
    Ds = _jacobian(jacobians)
    if Ds.ndim != 3 or Ds.shape[0] < 2:
        raise ShapeError(
            f"sigma_girl needs per-trajectory Jacobians of shape (n >= 2, d_eta, k), got {Ds.shape}"
        )
    n, d, k = Ds.shape
    scale = float(np.max(np.abs(Ds))) or 1.0
    Ds = Ds / scale
    Dm = Ds.mean(axis=0)
    dev = Ds - Dm

    def stat(w: FloatArray) -> float:
        gvec = Dm @ w
        e = dev @ w  # (n, d)
        cov = e.T @ e / (n - 1) / n
        cov += (ridge * max(float(np.trace(cov)) / d, 1e-300)) * np.eye(d)
        return float(gvec @ np.linalg.solve(cov, gvec))

    starts = [*np.eye(k), np.full(k, 1.0 / k)]
    best: tuple[float, FloatArray] | None = None
    cons = ({"type": "eq", "fun": lambda w: float(np.sum(w) - 1.0)},)
    for w0 in starts:
        res = scipy.optimize.minimize(
            stat, w0, method="SLSQP", bounds=[(0.0, 1.0)] * k, constraints=cons
        )
        w = np.clip(np.asarray(res.x, dtype=np.float64), 0.0, None)
        w = w / w.sum() if w.sum() > 0 else np.full(k, 1.0 / k)
        v = stat(w)
        if np.isfinite(v) and (best is None or v < best[0]):
            best = (v, w)
    if best is None:
        raise InfeasibleError("Σ-GIRL found no weights with a finite statistic")
    v, w = best
    return GIRLResult(w, v, float(np.linalg.norm(Dm @ w)) * scale, "sigma_girl")
