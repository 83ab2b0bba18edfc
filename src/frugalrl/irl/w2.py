"""Maximizing the (non-squared) W₂ objective of (3.55) over the ellipsoidal feasible set, for a
vector ``η`` (thesis §3.4.2.5, eqs. 3.38 and 3.55; SPEC §5).

For a linear learner ``π_η(s) = η x(s)`` with one action dimension and an expert inside the
class (``π^E(s) = η^Eᵀ x(s)``), (3.55)'s objective with (3.38) is

    f(η) = w Σ_i |x_iᵀ(η - η^E)| = max_σ c_σᵀ(η - η^E),   c_σ = w Σ_i σ_i x_i,  σ ∈ {±1}^n,

a convex, piecewise linear function; the feasible set of a quadratic ``Q̂`` is the ellipsoid
``{(η - m)ᵀE(η - m) ≤ ρ}``. A linear function's maximum on an ellipsoid has a closed form, so

    F = max_σ [c_σᵀ(m - η^E) + √(ρ c_σᵀE⁻¹c_σ)],   η* = m + √ρ E⁻¹c*/√(c*ᵀE⁻¹c*),

and only sign vectors σ = sign(X v) of the cells of the central hyperplane arrangement
``{x_iᵀv = 0}`` matter: their ``c_σ`` are the vertices of the zonotope ``w Σ_i [-x_i, x_i]``.
:func:`w2_vertices` enumerates them once per problem (they do not depend on θ or γ): every cell
touches a ray where ``p - 1`` hyperplanes meet, ``v = null(x_{i_1}, …, x_{i_{p-1}})``, and the
cells around that ray take every sign on those ``p - 1`` generators. There are ``O(n^{p-1})``
of them, so the enumeration is used for ``p ≤ 3`` (the scalar LQG with an offset has ``p = 2``,
pitch control without one ``p = 3``). Any ``c_σ`` with σ ∈ {±1}^n gives a lower bound, so
duplicate or extra candidates never overestimate ``F``.

:func:`w2_ascent` is the fallback for larger ``p`` or an expert outside the class: from several
points of the ellipsoid's boundary, repeat "take the sign vector of the current point, jump to
the maximizer of that linear piece on the ellipsoid" — each step cannot decrease ``f`` (``f ≥``
every linear piece), so it stops at a point whose cell's linear maximum lies in the cell: a local
maximum. It is exact on every instance where one start reaches the global maximum's cell
(compared with the enumeration in the tests), but it carries no certificate.
"""

from __future__ import annotations

import itertools

import numpy as np

from frugalrl._validation import FloatArray

__all__ = ["MAX_W2_VERTICES", "w2_ascent", "w2_max_on_ellipsoid", "w2_vertices"]

MAX_W2_VERTICES = 400_000
"""Largest candidate set :func:`w2_vertices` builds (beyond it the ascent is used)."""

_DEGENERATE_RTOL = 1e-10


def _merge_parallel(x: FloatArray, weight: float) -> FloatArray:
    """Generators ``w x_i`` with parallel (or opposite) rows merged: ``|a| + |b|`` along one."""
    norms = np.linalg.norm(x, axis=1)
    keep = norms > 0
    x = x[keep]
    norms = norms[keep]
    u = x / norms[:, None]
    # Canonical orientation: first non-zero coordinate positive.
    first = np.argmax(np.abs(u) > 1e-12, axis=1)
    sgn = np.sign(u[np.arange(u.shape[0]), first])
    u = u * sgn[:, None]
    key = np.round(u, 10)
    _, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    merged = np.zeros((int(inv.max()) + 1, x.shape[1]))
    np.add.at(merged, inv, u * norms[:, None])
    return np.asarray(weight * merged, dtype=np.float64)


def w2_vertices(x: FloatArray, weight: float) -> FloatArray | None:
    """Candidate vectors ``c_σ = w Σ_i σ_i x_i`` covering every cell of ``{x_iᵀv = 0}``, one of
    each pair ``±c_σ`` (both are candidates): (V, p).

    ``x`` (n, p) are the learner's state features on D_IRL. Returns ``None`` when the
    enumeration does not apply: ``p > 3``, more than :data:`MAX_W2_VERTICES` candidates, or
    generators in degenerate position (more than ``p - 1`` hyperplanes through one ray after
    merging parallel rows), where the ascent is used instead.
    """
    n_raw, p = x.shape
    if p == 1:
        return np.array([[weight * float(np.sum(np.abs(x)))]])
    if p > 3 or n_raw == 0:
        return None
    g = _merge_parallel(np.asarray(x, dtype=np.float64), weight)
    n = g.shape[0]
    if n < p - 1:
        return None
    subsets = np.array(list(itertools.combinations(range(n), p - 1)), dtype=np.int64)
    if subsets.shape[0] * 2 ** (p - 1) * 2 > MAX_W2_VERTICES:
        return None
    if p == 2:
        v = np.stack([-g[subsets[:, 0], 1], g[subsets[:, 0], 0]], axis=1)
    else:
        v = np.cross(g[subsets[:, 0]], g[subsets[:, 1]])
    vn = np.linalg.norm(v, axis=1)
    if np.any(vn <= 1e-14 * np.max(np.linalg.norm(g, axis=1)) ** (p - 1)):
        return None  # two generators parallel after merging: cannot happen unless degenerate
    v = v / vn[:, None]
    dots = v @ g.T  # (S, n)
    scale = np.linalg.norm(g, axis=1)[None, :]
    zero = np.abs(dots) <= _DEGENERATE_RTOL * scale
    rows = np.arange(subsets.shape[0])[:, None]
    zero[rows, subsets] = False
    if np.any(zero):
        return None
    signs = np.sign(dots)
    signs[rows, subsets] = 0.0
    rest = signs @ g  # (S, p)
    combos = np.array(list(itertools.product((-1.0, 1.0), repeat=p - 1)))  # (2^{p-1}, p-1)
    local = np.einsum("cj,sjp->scp", combos, g[subsets])  # (S, 2^{p-1}, p)
    cand = (rest[:, None, :] + local).reshape(-1, p)
    # A cell is found at each of its boundary rays, and -c_σ is a vertex with c_σ: keep one
    # representative of each ± pair (first non-zero coordinate > 0) and drop duplicates.
    first = np.argmax(np.abs(cand) > 0, axis=1)
    cand = cand * np.where(cand[np.arange(cand.shape[0]), first] < 0, -1.0, 1.0)[:, None]
    tol = 1e-9 * float(np.max(np.abs(cand)))
    _, idx = np.unique(np.round(cand / tol), axis=0, return_index=True)
    return np.asarray(cand[np.sort(idx)], dtype=np.float64)


def _linear_max(
    c: FloatArray, m: FloatArray, Einv: FloatArray, rho: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Maximizers and ``√(ρ cᵀE⁻¹c)`` of ``cᵀη`` on ``(η - m)ᵀE(η - m) ≤ ρ``, batched: c (K, S, p),
    m (K, p), Einv (K, p, p), ρ (K,)."""
    Ec = np.einsum("kij,ksj->ksi", Einv, c)
    q = np.sqrt(np.maximum(np.einsum("ksi,ksi->ks", c, Ec), 0.0))
    sr = np.sqrt(rho)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        step = np.where(q[..., None] > 0, Ec / np.where(q > 0, q, 1.0)[..., None], 0.0)
    return m[:, None, :] + sr[..., None] * step, sr * q


def w2_max_on_ellipsoid(
    vertices: FloatArray,
    E: FloatArray,
    m: FloatArray,
    rho: FloatArray,
    eta_expert: FloatArray,
    *,
    max_elements: int = 4_000_000,
) -> FloatArray:
    """Global maximizers of ``f(η) = max_σ c_σᵀ(η - η^E)`` on ``(η - m)ᵀE(η - m) ≤ ρ``, batched
    over K problems (E (K, p, p) ≻ 0, m (K, p), ρ (K,) ≥ 0) with the candidate set of
    :func:`w2_vertices` (V, p; each row stands for ``±c``):
    ``F = max_σ |c_σᵀ(m - η^E)| + √(ρ c_σᵀE⁻¹c_σ)``. Returns (K, p)."""
    K, p = m.shape
    Einv = np.asarray(np.linalg.inv(E), dtype=np.float64)
    Einv = 0.5 * (Einv + np.transpose(Einv, (0, 2, 1)))
    best_c = np.zeros((K, p))
    d = m - eta_expert[None]
    V = vertices.shape[0]
    # cᵀE⁻¹c for every (problem, vertex) as one matrix product with the vertices' outer products.
    outer = np.einsum("vi,vj->vij", vertices, vertices).reshape(V, p * p)
    chunk = max(1, max_elements // max(1, V))
    for s in range(0, K, chunk):
        sl = slice(s, min(K, s + chunk))
        quad = Einv[sl].reshape(-1, p * p) @ outer.T  # (k, V)
        lin = d[sl] @ vertices.T
        vals = np.abs(lin) + np.sqrt(rho[sl])[:, None] * np.sqrt(np.maximum(quad, 0.0))
        j = np.argmax(vals, axis=1)
        sign = np.where(lin[np.arange(j.size), j] < 0, -1.0, 1.0)
        best_c[sl] = sign[:, None] * vertices[j]
    eta, _ = _linear_max(best_c[:, None, :], m, Einv, rho)
    return np.asarray(eta[:, 0, :], dtype=np.float64)


def _sphere_starts(p: int, n_starts: int) -> FloatArray:
    """Fixed start directions: ±e_i and quasi-random unit vectors (deterministic)."""
    rng = np.random.default_rng(7919)
    eye = np.eye(p)
    extra = rng.standard_normal((max(0, n_starts - 2 * p), p))
    u = np.vstack([eye, -eye, extra])
    return np.asarray(u / np.linalg.norm(u, axis=1, keepdims=True), dtype=np.float64)


def w2_ascent(
    x: FloatArray,
    targets: FloatArray,
    weight: float,
    E: FloatArray,
    m: FloatArray,
    rho: FloatArray,
    *,
    n_starts: int = 64,
    max_iter: int = 200,
) -> FloatArray:
    """Local maximizers of ``f(η) = w Σ_i |x_iᵀη - t_i|`` on ``(η - m)ᵀE(η - m) ≤ ρ``, batched
    over K problems, by the monotone sign-fixing ascent (module docstring) from ``n_starts``
    boundary points each; the best end point per problem is returned: (K, p).

    ``x`` (n, p) are the state features on D_IRL and ``targets`` (n,) the expert's actions.
    """
    K, p = m.shape
    Einv = np.asarray(np.linalg.inv(E), dtype=np.float64)
    Einv = 0.5 * (Einv + np.transpose(Einv, (0, 2, 1)))
    Lc = np.linalg.cholesky(Einv)
    u = _sphere_starts(p, n_starts)  # (S, p)
    sr = np.sqrt(rho)
    # Start points m + √ρ L u lie on the boundary ((η - m)ᵀE(η - m) = ρ ‖u‖²).
    eta = m[:, None, :] + sr[:, None, None] * np.einsum("kij,sj->ksi", Lc, u)
    sigma = np.sign(eta @ x.T - targets)  # (K, S, n)
    sigma[sigma == 0] = 1.0
    for _ in range(max_iter):
        c = weight * sigma @ x  # (K, S, p)
        eta, _ = _linear_max(c, m, Einv, rho)
        new = np.sign(eta @ x.T - targets)
        new[new == 0] = 1.0
        if np.array_equal(new, sigma):
            break
        sigma = new
    fv = weight * np.sum(np.abs(eta @ x.T - targets), axis=2)  # (K, S)
    j = np.argmax(fv, axis=1)
    return np.asarray(eta[np.arange(K), j], dtype=np.float64)
