"""Non-adversarial alignment of two transition sets by Gromov–Wasserstein optimal transport
(a baseline and initialiser for the state map of :mod:`frugalrl.transfer.structured`).

Gromov–Wasserstein (GW) couples two point clouds living in different spaces by comparing their
*internal* distances only: ``min_π Σ_{i,j,k,l} (C^S_{ik} − C^T_{jl})² π_{ij} π_{kl}`` over
couplings ``π`` of the two empirical distributions (Mémoli 2011; POT's ``ot.gromov``). Matched
points keep their pairwise distances, so GW recovers a correspondence up to an isometry of the
data — the property cross-domain imitation via GW relies on (Fickinger et al. 2022). Here the
points are normalized triplets ``(s, a, s' − s)`` of each domain.

:func:`gw_coupling` computes the coupling on (sub-sampled) source and target sets;
:func:`barycentric_targets` turns it into one target point per matched source point (the
barycentric projection ``ŷ_i = Σ_j π_ij y_j / Σ_j π_ij``), the regression targets the state and
action maps are fitted to. With ``mass < 1`` the partial GW problem matches only that share of
the mass, so a source set that covers more than the target data need not be squeezed onto it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.config import Count, PositiveFraction, Rows, check_fields
from frugalrl.errors import EmptyDataError, ParameterError

__all__ = ["GWAlignment", "GWConfig", "barycentric_targets", "gw_coupling", "gw_features"]

GWFeatures = Literal["delta", "triplet"]


@dataclass(frozen=True)
class GWConfig:
    """Gromov–Wasserstein alignment of source and target transition sets."""

    max_source_points: Rows = 400
    """Source rows drawn (without replacement) for the coupling; GW costs O(n_S² n_T + n_S n_T²)
    per iteration, so a few hundred rows keep it well under a second."""
    max_target_points: Rows = 400
    """Target rows used (all of them when there are fewer)."""
    features: GWFeatures = "delta"
    """Points compared: ``"delta"`` = ``(s, a, s' − s)`` (the transition's position and its
    change, so the dynamics shape the distances), ``"triplet"`` = ``(s, a, s')``."""
    mass: PositiveFraction = 1.0
    """Transported mass in (0, 1]: 1 is balanced GW (``ot.gromov.gromov_wasserstein``); less
    solves partial GW (``ot.gromov.partial_gromov_wasserstein``), leaving the rest unmatched."""
    normalize_costs: bool = True
    """Divide each domain's distance matrix by its mean, so GW matches shapes, not scales (the
    two domains are normalized separately, and their dimensions differ)."""
    restarts: Count = 4
    """Solves from different initial couplings (the first the product coupling, the others a
    random vertex of the coupling polytope: the exact OT plan of a random cost drawn from
    ``rng``); the lowest GW cost is kept. GW is not convex: restarts guard against a poor local
    optimum and pick among near-isometries."""
    max_iter: Count = 500
    """Outer iterations of each GW solve."""

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True, eq=False)
class GWAlignment:
    """The coupling between a source and a target subsample."""

    source_index: np.ndarray
    """(n_S,) rows of the source set that were coupled."""
    target_index: np.ndarray
    """(n_T,) rows of the target set that were coupled."""
    coupling: FloatArray
    """(n_S, n_T) transport plan ``π`` (sums to ``mass``)."""
    cost: float
    """GW objective of ``coupling`` (on the cost matrices as used, i.e. normalized if so)."""


def gw_features(
    obs: FloatArray, acts: FloatArray, next_obs: FloatArray, kind: GWFeatures
) -> FloatArray:
    """The points GW compares: ``[s, a, s' − s]`` (``"delta"``) or ``[s, a, s']``."""
    last = next_obs - obs if kind == "delta" else next_obs
    out: FloatArray = np.hstack([obs, acts, last])
    return out


def _cost_matrix(x: FloatArray, normalize: bool) -> FloatArray:
    from scipy.spatial.distance import cdist

    c: FloatArray = cdist(x, x)
    if normalize:
        mean = float(c.mean())
        if mean > 0:
            c = c / mean
    return c


def gw_coupling(
    source_points: FloatArray,
    target_points: FloatArray,
    config: GWConfig | None = None,
    *,
    rng: np.random.Generator,
) -> GWAlignment:
    """Gromov–Wasserstein coupling of two point sets of possibly different dimensions.

    ``source_points`` (n, d_1) and ``target_points`` (m, d_2): e.g. :func:`gw_features` of each
    domain. Rows are subsampled to the config's maxima with ``rng``; uniform weights.
    """
    import ot  # POT loads slowly (its backends): only when a coupling is computed

    cfg = config if config is not None else GWConfig()
    xs = as_float_array("source_points", source_points, ndim=2)
    xt = as_float_array("target_points", target_points, ndim=2)
    if xs.shape[0] < 2 or xt.shape[0] < 2:
        raise EmptyDataError(
            f"GW alignment needs at least 2 rows per domain, got {xs.shape[0]} and {xt.shape[0]}"
        )
    if not isinstance(rng, np.random.Generator):
        raise ParameterError(f"rng must be a numpy Generator, got {type(rng).__name__}")
    i_s = np.sort(rng.choice(xs.shape[0], min(cfg.max_source_points, xs.shape[0]), replace=False))
    i_t = np.sort(rng.choice(xt.shape[0], min(cfg.max_target_points, xt.shape[0]), replace=False))
    c1 = _cost_matrix(xs[i_s], cfg.normalize_costs)
    c2 = _cost_matrix(xt[i_t], cfg.normalize_costs)
    n, m = c1.shape[0], c2.shape[0]
    p, q = np.full(n, 1.0 / n), np.full(m, 1.0 / m)
    best: tuple[float, FloatArray] | None = None
    for r in range(cfg.restarts):
        # restart 0 from the product coupling, the others from a random vertex of the polytope
        g0 = np.outer(p, q) if r == 0 else ot.emd(p, q, rng.random((n, m)))
        with warnings.catch_warnings():  # POT warns about slow convergence; the cost decides
            warnings.simplefilter("ignore")
            if cfg.mass >= 1.0:
                plan, log = ot.gromov.gromov_wasserstein(
                    c1, c2, p, q, "square_loss", G0=g0, log=True, max_iter=cfg.max_iter
                )
                cost = float(log["gw_dist"])
            else:
                plan, log = ot.gromov.partial_gromov_wasserstein(
                    c1,
                    c2,
                    p,
                    q,
                    m=cfg.mass,
                    G0=g0 * cfg.mass,
                    log=True,
                    numItermax=cfg.max_iter,
                    warn=False,
                )
                cost = float(log["partial_gw_dist"])
        plan = np.asarray(plan, dtype=np.float64)
        if np.all(np.isfinite(plan)) and (best is None or cost < best[0]):
            best = (cost, plan)
    if best is None:
        raise ParameterError("every GW solve failed (non-finite plan); check the inputs")
    return GWAlignment(i_s, i_t, best[1], best[0])


def barycentric_targets(
    alignment: GWAlignment, target_values: FloatArray, *, min_mass: float = 0.25
) -> tuple[np.ndarray, FloatArray]:
    """Barycentric projection of a coupling: for each coupled source row ``i``,
    ``ŷ_i = Σ_j π_ij y_j / Σ_j π_ij`` with ``y = target_values[target_index]``.

    Returns ``(rows, ŷ)``: the source rows (indices into the full source set) whose transported
    mass is at least ``min_mass`` times the uniform share (all of them for balanced GW), and
    their targets (len(rows), d).
    """
    y = as_float_array("target_values", target_values, ndim=2)[alignment.target_index]
    plan = alignment.coupling
    row_mass = plan.sum(axis=1)
    keep = row_mass >= min_mass * (1.0 / plan.shape[0]) * float(plan.sum())
    proj: FloatArray = (plan[keep] @ y) / row_mass[keep, None]
    return alignment.source_index[keep], proj
