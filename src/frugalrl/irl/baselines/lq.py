"""Linear-quadratic building blocks of the baselines on LQG (thesis Appendix A.1-A.7).

A reward given as a quadratic form ``r(s, a) = zᵀ H z``, ``z = [s; a; 1]`` (the features of
:class:`~frugalrl.irl.QuadraticFormFeatures` weighted by θ), has on an LQG ``s' = As + Ba + v`` an
optimal affine policy ``a = -K s + k`` given by the discounted Riccati equation on the augmented
state ``y = [s; 1]`` with a cross term (A.5-A.7 with ``(A, B) → (√γA, √γB)``), solved by
``scipy.linalg.solve_discrete_are``. :func:`lq_optimal_policy` returns it with the Q-function's
quadratic part, which MaxEnt IRL's linear-Gaussian policy needs. :func:`lq_feature_expectations`
gives exact discounted feature expectations of an affine Gaussian policy over a finite horizon from
given initial states (second moments propagated in closed form), the inner quantity of
apprenticeship learning (Abbeel & Ng 2004).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.errors import InfeasibleError, ShapeError

__all__ = ["LQPolicy", "lq_feature_expectations", "lq_optimal_policy"]


@dataclass(frozen=True)
class LQPolicy:
    """The optimal affine policy ``a = -K s + k`` of a quadratic reward, and its Q-function's
    action block (for the MaxEnt policy ``N(-Ks + k, (-2 M_aa)⁻¹)``)."""

    K: FloatArray
    """(m, n) gain."""
    k: FloatArray
    """(m,) offset."""
    M_aa: FloatArray
    """(m, m) negative-definite action block of ``Q(s, a) = [s; 1; a]ᵀ M [s; 1; a] + const``."""

    def mean(self, states: FloatArray) -> FloatArray:
        """(N, m) actions ``-K s + k``."""
        return np.asarray(states @ -self.K.T + self.k, dtype=np.float64)


def _offset(c: ArrayLike, n: int) -> FloatArray:
    """The constant term ``c`` of the dynamics as an (n,) vector."""
    out = as_float_array("c", c, ndim=(0, 1)).reshape(-1)
    if out.size == 1 and n > 1 and float(out[0]) == 0.0:
        out = np.zeros(n)
    if out.shape != (n,):
        raise ShapeError(f"c must have {n} entries, got {out.size}")
    return out


def _split(H: FloatArray, n: int, m: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``H`` over ``[s; a; 1]`` as blocks ``(H_yy, H_ya, H_aa)`` over ``y = [s; 1]`` and ``a``."""
    y_idx = np.r_[np.arange(n), n + m]
    a_idx = np.arange(n, n + m)
    return H[np.ix_(y_idx, y_idx)], H[np.ix_(y_idx, a_idx)], H[np.ix_(a_idx, a_idx)]


def lq_optimal_policy(
    A: ArrayLike, B: ArrayLike, H: ArrayLike, gamma: float, *, c: ArrayLike | None = None
) -> LQPolicy:
    """Optimal affine policy of ``max E Σ_t γ^t zᵀ H z`` under ``s' = As + Ba + c + v``.

    On ``y = [s; 1]`` the dynamics are ``y' = Ā y + B̄ a`` (``Ā = [[A, c], [0, 1]]``, ``c = 0``
    when omitted, e.g. linear dynamics fitted with a constant term; ``B̄ = [B; 0]``);
    with the cost ``-H`` split into ``C_yy, C_ya, C_aa`` the value is ``V(y) = -yᵀXy`` with X the
    stabilizing solution of the discounted Riccati equation with cross term
    ``X = C_yy + γĀᵀXĀ - (C_ya + γĀᵀXB̄)(C_aa + γB̄ᵀXB̄)⁻¹(C_yaᵀ + γB̄ᵀXĀ)`` (A.7 generalized).
    Zero-mean process noise changes only the value's constant, not the policy.

    Raises:
        ShapeError: inconsistent ``A``, ``B``, ``H``.
        InfeasibleError: the reward is not concave in the action, or no stabilizing solution exists
            (the reward is unbounded: no optimal policy).
    """
    A_ = np.atleast_2d(as_float_array("A", A))
    n = A_.shape[0]
    B_ = as_float_array("B", B).reshape(n, -1)
    m = B_.shape[1]
    H_ = as_float_array("H", H, ndim=2)
    if A_.shape != (n, n) or H_.shape != (n + m + 1, n + m + 1):
        raise ShapeError(
            f"A must be ({n}, {n}) and H ({n + m + 1}, {n + m + 1}) over [s; a; 1], got "
            f"{A_.shape} and {H_.shape}"
        )
    g = check_discount(gamma)
    H_ = 0.5 * (H_ + H_.T)
    Hyy, Hya, Haa = _split(H_, n, m)
    Cyy, Cya, Caa = -Hyy, -Hya, -Haa
    if np.min(np.linalg.eigvalsh(Caa)) <= 1e-12 * max(1.0, float(np.max(np.abs(H_)))):
        raise InfeasibleError(
            "the reward is not strictly concave in the action (its action block is not negative "
            "definite): it has no optimal policy; use non-negative weights on concave features"
        )
    Abar = scipy.linalg.block_diag(A_, np.ones((1, 1)))
    if c is not None:
        Abar[:n, n] = _offset(c, n)
    Bbar = np.vstack([B_, np.zeros((1, m))])
    sg = np.sqrt(g)
    try:
        X = scipy.linalg.solve_discrete_are(sg * Abar, sg * Bbar, Cyy, Caa, s=Cya)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise InfeasibleError(
            f"no stabilizing Riccati solution for this reward at γ = {g} ({exc}): the reward is "
            "unbounded above; use concave reward weights"
        ) from None
    X = 0.5 * (X + X.T)
    P = -X
    Mya = Hya + g * Abar.T @ P @ Bbar
    Maa = Haa + g * Bbar.T @ P @ Bbar
    if np.max(np.linalg.eigvalsh(0.5 * (Maa + Maa.T))) >= 0:
        raise InfeasibleError("the Q-function is not concave in the action: no optimal policy")
    Kaug = np.linalg.solve(Maa, Mya.T)  # a = -Kaug y
    K = Kaug[:, :n]
    k = -Kaug[:, n]
    rho = float(np.max(np.abs(np.linalg.eigvals(A_ - B_ @ K))))
    if sg * rho >= 1.0 + 1e-9:
        raise InfeasibleError(
            f"the Riccati solution's policy does not stabilize the discounted system "
            f"(√γ·ρ = {sg * rho:.3g}); the reward has no finite optimum"
        )
    return LQPolicy(np.asarray(K), np.asarray(k), np.asarray(0.5 * (Maa + Maa.T)))


def lq_feature_expectations(
    A: ArrayLike,
    B: ArrayLike,
    forms: ArrayLike,
    K: ArrayLike,
    k: ArrayLike,
    *,
    action_std: float,
    init_states: ArrayLike,
    horizon: int,
    gamma: float,
    V: ArrayLike | None = None,
    c: ArrayLike | None = None,
) -> FloatArray:
    """Exact ``μ_j = (1/n) Σ_i E Σ_{t<H} γ^t zₜᵀ H_j zₜ`` of ``a = -Ks + k + σε`` from ``n`` states.

    The second moment ``S_t = E[yₜyₜᵀ]`` of ``y = [s; 1]`` is propagated in closed form
    (``z = Π y + [0; σε; 0]``, ``y' = L y + noise``), so the feature expectations of apprenticeship
    learning (Abbeel & Ng 2004, eq. 4 truncated at H) carry no Monte-Carlo error.

    Args:
        forms: (k_φ, n+m+1, n+m+1) feature matrices over ``[s; a; 1]``.
        action_std: std of the Gaussian action noise (the expert's demonstration noise).
        init_states: (N, n) initial states (e.g. the demonstrations' first states).
        V: (n, n) process-noise covariance (zero when omitted).
        c: (n,) constant term of the dynamics ``s' = As + Ba + c + v`` (zero when omitted).
    """
    A_ = np.atleast_2d(as_float_array("A", A))
    n = A_.shape[0]
    B_ = as_float_array("B", B).reshape(n, -1)
    m = B_.shape[1]
    Hs = as_float_array("forms", forms, ndim=3)
    if Hs.shape[1:] != (n + m + 1, n + m + 1):
        raise ShapeError(f"forms must be (k, {n + m + 1}, {n + m + 1}), got {Hs.shape}")
    K_ = as_float_array("K", K).reshape(m, n)
    k_ = as_float_array("k", k).reshape(m)
    x0 = as_float_array("init_states", init_states, ndim=2, allow_empty=False)
    if x0.shape[1] != n:
        raise ShapeError(f"init_states must have {n} columns, got {x0.shape}")
    g = check_discount(gamma, allow_one=True)
    Vn = np.zeros((n, n)) if V is None else as_float_array("V", V).reshape(n, n)
    Pi = np.zeros((n + m + 1, n + 1))
    Pi[:n, :n] = np.eye(n)
    Pi[n : n + m, :n] = -K_
    Pi[n : n + m, n] = k_
    Pi[-1, -1] = 1.0
    Eu = np.zeros((n + m + 1, n + m + 1))
    Eu[n : n + m, n : n + m] = float(action_std) ** 2 * np.eye(m)
    G = np.zeros((n + 1, n + m + 1))
    G[:n, :n] = A_
    G[:n, n : n + m] = B_
    if c is not None:
        G[:n, -1] = _offset(c, n)
    G[-1, -1] = 1.0
    Wn = np.zeros((n + 1, n + 1))
    Wn[:n, :n] = Vn
    y0 = np.hstack([x0, np.ones((x0.shape[0], 1))])
    S = y0.T @ y0 / x0.shape[0]
    mu = np.zeros(Hs.shape[0])
    for t in range(int(horizon)):
        Z = Pi @ S @ Pi.T + Eu
        mu += g**t * np.einsum("kij,ij->k", Hs, Z)
        S = G @ Z @ G.T + Wn
    return np.asarray(mu, dtype=np.float64)
