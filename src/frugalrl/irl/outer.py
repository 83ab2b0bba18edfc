"""Outer minimization of sample-aware IRL: ``min_{θ ∈ Θ, γ ∈ [0, γ_max]} F(θ, γ)`` (thesis
§3.4.2.5, eq. 3.57), and the vectorized evaluation of ``F`` on (γ, θ) grids (Fig 3.1).

- :func:`potential_grid` evaluates ``F`` on a whole grid; with the closed-form inner solver it
  needs one LSTDQ factorization per γ and is vectorized over every θ.
- :func:`solve_irl` runs the projected-gradient iteration (3.57): ``θ ← proj_Θ(θ - t α_θ dF/dθ)``
  and ``γ ← proj_[0, γ_max](γ - t α_γ dF/dγ)`` with the envelope-theorem derivatives of
  :func:`frugalrl.irl.inner.potential_gradient`. The learning rates of (3.57) are ``t·α_θ`` and
  ``t·α_γ``: ``α`` are fixed preconditioners and the scale ``t`` is adapted by an Armijo
  backtracking line search (grown after each accepted step), because ``F`` is nonconvex and not
  differentiable everywhere (it has cusps where the feasible set degenerates). It stops on a
  small gradient mapping, a tiny step, ``F`` at its lower bound 0, a failed line search, or the
  iteration cap; several start points may be given and the best run is kept.
- :func:`solve_irl_grid_refine` takes the lowest grid points as start points (the landscape is
  nonconvex).
"""

from __future__ import annotations

import contextlib
import contextvars
import dataclasses
import itertools
import math
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize

from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.errors import InfeasibleError, ParameterError, ShapeError
from frugalrl.irl.features import QuadraticFormFeatures
from frugalrl.irl.inner import (
    _INFEASIBLE_REASON,
    _UNBOUNDED_REASON,
    STATUS_CODES,
    InnerOptions,
    InnerSolution,
    PotentialGradient,
    SolverName,
    _exact_batch,
    _gradients_from,
    _solve,
    _solve_many,
    resolve_solver,
)
from frugalrl.irl.problem import (
    ExpertQ,
    IRLProblem,
    expert_q,
    expert_q_batch,
    project_gamma,
    project_theta,
)
from frugalrl.irl.result import IRLHistory, IRLResult
from frugalrl.irl.validation import IRLValidation

__all__ = [
    "COST_FIT_R2",
    "OuterOptions",
    "PotentialGrid",
    "cost_direction",
    "potential_grid",
    "simplex_lattice",
    "solve_irl",
    "solve_irl_grid_refine",
    "solve_progress",
    "two_feature_thetas",
]


_BAR: contextvars.ContextVar[Any] = contextvars.ContextVar("frugalrl_irl_progress", default=None)


@contextlib.contextmanager
def solve_progress(desc: str = "IRL solve", *, enabled: bool = True) -> Iterator[None]:
    """A progress bar (tqdm, on stderr) of the work done inside the ``with`` block: grid points
    of :func:`potential_grid` and outer-loop iterations of :func:`solve_irl` (with the current
    ``F``). Nothing is computed differently; ``enabled=False`` shows nothing."""
    if not enabled:
        yield
        return
    from tqdm.auto import tqdm

    bar = tqdm(desc=desc, unit=" steps", leave=False, file=sys.stderr, dynamic_ncols=True)
    token = _BAR.set(bar)
    try:
        yield
    finally:
        _BAR.reset(token)
        bar.close()


def _tick(n: int = 1, **postfix: str) -> None:
    bar = _BAR.get()
    if bar is not None:
        bar.update(n)
        if postfix:
            bar.set_postfix(postfix, refresh=False)


def two_feature_thetas(theta0: Any) -> FloatArray:
    """Weights ``(θ₀, 1 - θ₀)`` of a 2-feature reward on the simplex (Fig 3.1 plots θ₀): (T, 2)."""
    t0 = as_float_array("theta0", theta0, ndim=(0, 1)).reshape(-1)
    if t0.size == 0:
        raise ShapeError("theta0 must hold at least one value")
    if np.any(t0 < 0) or np.any(t0 > 1):
        raise ParameterError("θ₀ values must lie in [0, 1] to be on the simplex")
    return np.stack([t0, 1.0 - t0], axis=1)


def simplex_lattice(dim: int, resolution: int) -> FloatArray:
    """All points of the simplex in ``R^dim`` with coordinates ``k/resolution``: (T, dim)."""
    if dim < 1 or resolution < 1:
        raise ParameterError("dim and resolution must be >= 1")
    pts = [
        c for c in itertools.product(range(resolution + 1), repeat=dim - 1) if sum(c) <= resolution
    ]
    arr = np.array([[*c, resolution - sum(c)] for c in pts], dtype=np.float64)
    return arr / resolution


@dataclass(frozen=True, eq=False)
class PotentialGrid:
    """``F`` on a (γ, θ) grid (Fig 3.1), with the inner maximizers and statuses."""

    gammas: FloatArray
    """(G,) discounts."""
    thetas: FloatArray
    """(T, d_θ) reward weights."""
    values: FloatArray
    """(G, T) ``F(θ_j, γ_i)``; ``±∞`` where the inner problem is unbounded or infeasible."""
    etas: FloatArray
    """(G, T, d_η) maximizers ``η*`` (zeros where ``status`` is not optimal)."""
    status: Any
    """(G, T) int8 :data:`~frugalrl.irl.inner.STATUS_CODES`: 0 optimal, 1 unbounded,
    2 infeasible."""
    multipliers: FloatArray
    """(G, T) KKT multipliers ``λ*``."""
    solver: str
    """Inner solver used."""
    reasons: dict[str, str] = field(default_factory=dict)
    """Reason for each non-optimal status present in the grid."""

    def argmin(self) -> tuple[int, int]:
        """Indices ``(i, j)`` of the smallest finite ``F``.

        Raises:
            InfeasibleError: no grid point has a finite ``F``.
        """
        finite = np.isfinite(self.values)
        if not np.any(finite):
            raise InfeasibleError(
                "F is infinite at every grid point: " + "; ".join(self.reasons.values())
            )
        flat = np.where(finite, self.values, np.inf)
        i, j = np.unravel_index(int(np.argmin(flat)), flat.shape)
        return int(i), int(j)

    def best(self) -> tuple[float, FloatArray, float]:
        """``(γ, θ, F)`` at the grid minimum."""
        i, j = self.argmin()
        return float(self.gammas[i]), self.thetas[j].copy(), float(self.values[i, j])

    def lowest(self, k: int) -> list[tuple[int, int]]:
        """Indices of the ``k`` smallest finite values, smallest first."""
        flat = np.where(np.isfinite(self.values), self.values, np.inf).reshape(-1)
        order = np.argsort(flat, kind="stable")[:k]
        order = order[np.isfinite(flat[order])]
        return [divmod(int(o), self.values.shape[1]) for o in order]


def _as_thetas(problem: IRLProblem, thetas: Any) -> FloatArray:
    t = as_float_array("thetas", thetas, ndim=(1, 2))
    if t.ndim == 1:
        if problem.reward_dim != 2 or problem.theta_set != "simplex":
            raise ShapeError(
                "a 1-D thetas is read as θ₀ values of a 2-feature simplex reward; this problem "
                f"has d_θ = {problem.reward_dim} on a {problem.theta_set}: pass (T, d_θ) weights"
            )
        return two_feature_thetas(t)
    if t.shape[1] != problem.reward_dim or t.shape[0] == 0:
        raise ShapeError(f"thetas must have shape (T, {problem.reward_dim}), got {t.shape}")
    return t


def _as_gammas(gammas: Any) -> FloatArray:
    g = as_float_array("gammas", gammas, ndim=(0, 1)).reshape(-1)
    if g.size == 0:
        raise ShapeError("gammas must hold at least one discount")
    for v in g:
        check_discount(float(v), name="every grid gamma")
    return g


def potential_grid(
    problem: IRLProblem,
    gammas: Any,
    thetas: Any,
    *,
    solver: SolverName = "auto",
    options: InnerOptions | None = None,
    max_chunk_elements: int = 4_000_000,
) -> PotentialGrid:
    """``F(θ, γ)`` on the grid ``gammas × thetas`` (Fig 3.1).

    Args:
        problem: the IRL problem.
        gammas: (G,) discounts in [0, 1).
        thetas: (T, d_θ) weights, or (T,) values of θ₀ for a 2-feature simplex reward
            (``θ = (θ₀, 1 - θ₀)``, the convention of Fig 3.1).
        solver: inner solver; ``"auto"`` uses the closed form when it applies (vectorized over
            every θ of a γ row), the SLSQP multi-start otherwise (one point at a time).
        options: settings of the general solver.
        max_chunk_elements: memory bound of the vectorized evaluation (points × D_IRL states).
    """
    g = _as_gammas(gammas)
    th = _as_thetas(problem, thetas)
    which = resolve_solver(problem, solver)
    opts = options or InnerOptions()
    G, T, p = g.size, th.shape[0], problem.n_params
    values = np.empty((G, T))
    etas = np.zeros((G, T, p))
    status = np.zeros((G, T), dtype=np.int8)
    mult = np.zeros((G, T))
    reasons: dict[str, str] = {}
    if which in ("exact", "ascent"):
        n_i = problem.irl_states.shape[0]
        rows = max(1, max_chunk_elements // max(1, T * n_i * problem.action_dim * 2))
        for start in range(0, G, rows):
            block = g[start : start + rows]
            omegas = np.concatenate([eq.omega(th) for eq in expert_q_batch(problem, block)])
            slacks = np.repeat(np.asarray(problem.slack_value(block), dtype=np.float64), T)
            b = _exact_batch(problem, omegas, slacks.reshape(-1), ascent=which == "ascent")
            sl = slice(start, start + block.size)
            values[sl] = b.values.reshape(block.size, T)
            etas[sl] = b.etas.reshape(block.size, T, p)
            status[sl] = b.status.reshape(block.size, T)
            mult[sl] = b.multipliers.reshape(block.size, T)
            _tick(block.size * T, phase="grid")
        if np.any(status == STATUS_CODES["unbounded"]):
            reasons["unbounded"] = _UNBOUNDED_REASON
        if np.any(status == STATUS_CODES["infeasible"]):
            reasons["infeasible"] = _INFEASIBLE_REASON
    else:
        for i, gi in enumerate(g):
            eq = expert_q(problem, float(gi))
            for j in range(T):
                sol = _solve(problem, th[j], float(gi), eq, "general", opts)
                values[i, j] = sol.value
                status[i, j] = STATUS_CODES[sol.status]
                mult[i, j] = sol.multiplier
                if sol.eta is not None:
                    etas[i, j] = sol.eta
                if sol.status != "optimal":
                    reasons.setdefault(sol.status, sol.reason)
                _tick(1, phase="grid")
    for arr in (g, th, values, etas, status, mult):
        arr.setflags(write=False)
    return PotentialGrid(g, th, values, etas, status, mult, which, reasons)


@dataclass(frozen=True)
class OuterOptions:
    """Settings of the projected-gradient outer loop (3.57)."""

    step_theta: float = 1.0
    """Preconditioner ``α_θ`` of the θ step (the learning rate is ``t·α_θ``)."""
    step_gamma: float = 1.0
    """Preconditioner ``α_γ`` of the γ step (the learning rate is ``t·α_γ``)."""
    initial_step: float = 0.05
    """Length of the first trial step (in the α-scaled norm); fixes the initial scale ``t``."""
    max_iter: int = 300
    """Cap on accepted iterations per start."""
    gtol: float = 1e-8
    """Stop when the gradient mapping ``‖x - proj(x - tα∇F)‖/t`` (α-scaled) is below this."""
    xtol: float = 1e-10
    """Steps (and sampling radii) shorter than this count as no progress."""
    ftol: float = 1e-12
    """Stop when ``F ≤ ftol`` (``F ≥ 0`` always: its lower bound is reached)."""
    rtol: float = 1e-5
    """Stop when ``F`` fell by less than ``rtol·F`` over the last ``stall_window`` accepted
    iterations (the iterates creep along a kink of ``F``; 0 disables the test)."""
    stall_window: int = 10
    """Accepted iterations the ``rtol`` test looks back over."""
    gamma_steps: bool = True
    """After each accepted step, also try a step along ``-dF/dγ`` alone with its own adaptive
    scale (block steps of 3.57: kinks of F in θ otherwise cap the γ step)."""
    backtrack: float = 0.5
    """Factor applied to ``t`` after a rejected trial step."""
    armijo: float = 1e-4
    """Sufficient-decrease constant σ: accept if ``F⁺ ≤ F - σ‖Δx‖²/t`` (α-scaled)."""
    max_backtracks: int = 60
    """Rejected trials before the line search gives up."""
    grow: float = 2.0
    """Factor applied to ``t`` after an accepted step."""
    nonsmooth: bool = True
    """When a gradient step fails (F has kinks: where the inner maximizer jumps between two
    boundary points, e.g. the valley where Q̂'s greedy policy equals the expert), take a
    gradient-sampling step instead: the min-norm element of the convex hull of gradients at
    random points within ``sampling_radius`` (Burke, Lewis & Overton 2005); the radius shrinks
    tenfold when no descent is found, down to ``xtol``. False: plain (3.57) only."""
    sampling_radius: float = 1e-3
    """Initial sampling radius of the gradient-sampling steps."""
    seed: int = 0
    """Seed of the gradient-sampling points (runs are deterministic for a fixed seed)."""
    solver: SolverName = "auto"
    """Inner solver."""
    validation_restarts: int = 4
    """When the best run's validation is flagged (its reward's optimal policy is far from the
    expert), further starts tried before returning it: the lowest points of a coarse
    12-discount grid not yet started from (0: none)."""
    tie_rtol: float = 1e-3
    """Runs whose ``F`` is within ``tie_rtol · agg_s ‖π^E(s)‖`` of the lowest are equally good
    minima; among them an unflagged one is returned."""
    inner: InnerOptions = field(default_factory=InnerOptions)
    """Settings of the general inner solver."""

    def __post_init__(self) -> None:
        positive = (
            "step_theta",
            "step_gamma",
            "initial_step",
            "gtol",
            "xtol",
            "armijo",
            "sampling_radius",
        )
        for name in positive:
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"OuterOptions.{name} must be a finite number > 0, got {v!r}")
        if not 0 < self.backtrack < 1:
            raise ParameterError(f"OuterOptions.backtrack must lie in (0, 1), got {self.backtrack}")
        if self.grow < 1:
            raise ParameterError(f"OuterOptions.grow must be >= 1, got {self.grow}")
        if self.max_iter < 0 or self.max_backtracks < 1:
            raise ParameterError("max_iter must be >= 0 and max_backtracks >= 1")
        if self.ftol < 0:
            raise ParameterError("OuterOptions.ftol must be >= 0")
        if self.validation_restarts < 0 or not (
            math.isfinite(self.tie_rtol) and self.tie_rtol >= 0
        ):
            raise ParameterError("validation_restarts and tie_rtol must be >= 0")
        if not (math.isfinite(self.rtol) and self.rtol >= 0) or self.stall_window < 1:
            raise ParameterError("OuterOptions.rtol must be >= 0 and stall_window >= 1")


@dataclass
class _Run:
    theta: list[FloatArray]
    gamma: list[float]
    value: list[float]
    gtheta: list[FloatArray]
    ggamma: list[float]
    step: list[float]
    final: PotentialGradient
    converged: bool
    reason: str
    n_sampling_steps: int = 0


class _Evaluator:
    """``F`` and its envelope gradient at points ``(θ, γ)`` during one solve.

    The LSTDQ estimate of each discount is computed once and kept (the descent revisits the same
    γ, e.g. γ = 0 on the boundary, thousands of times), and several points are evaluated in one
    closed-form batch (:func:`~frugalrl.irl.inner._solve_many`): the trial steps of a line
    search and the points of a gradient-sampling step. The numbers are those of one-point
    evaluations, to rounding.
    """

    _MAX_CACHE = 20_000

    def __init__(self, problem: IRLProblem, opts: OuterOptions, which: Any) -> None:
        self.problem, self.opts, self.which = problem, opts, which
        self._q: dict[float, ExpertQ] = {}

    def expert_q(self, gammas: Sequence[float]) -> list[ExpertQ]:
        missing = sorted({g for g in gammas if g not in self._q})
        if missing:
            if len(self._q) + len(missing) > self._MAX_CACHE:
                self._q.clear()
            for g, eq in zip(missing, expert_q_batch(self.problem, missing), strict=True):
                self._q[g] = eq
        return [self._q[g] for g in gammas]

    def many(
        self, thetas: Sequence[FloatArray], gammas: Sequence[float]
    ) -> list[PotentialGradient]:
        eqs = self.expert_q(gammas)
        sols = _solve_many(self.problem, thetas, gammas, eqs, self.which, self.opts.inner)
        return _gradients_from(self.problem, sols, eqs)

    def one(self, theta: FloatArray, gamma: float) -> PotentialGradient:
        return self.many([theta], [gamma])[0]


class _Stepper:
    """Projected steps and the Armijo line search in the α-scaled metric."""

    #: Trial steps of a backtracking line search evaluated in one batch after the first trial,
    #: doubling after each batch without an acceptable step (the first acceptable one in
    #: backtracking order is taken, as a sequential search would).
    BATCH = 6

    def __init__(self, problem: IRLProblem, opts: OuterOptions, which: Any) -> None:
        self.problem, self.opts, self.which = problem, opts, which
        self.ev = _Evaluator(problem, opts, which)

    def move(
        self, theta: FloatArray, gamma: float, dt: FloatArray, dg: float, t: float
    ) -> tuple[FloatArray, float]:
        o = self.opts
        th = project_theta(theta - t * o.step_theta * dt, self.problem.theta_set)
        return th, project_gamma(gamma - t * o.step_gamma * dg, self.problem.gamma_max)

    def dist2(self, dth: FloatArray, dga: float) -> float:
        o = self.opts
        return float(dth @ dth) / o.step_theta**2 + dga**2 / o.step_gamma**2

    def search(
        self,
        theta: FloatArray,
        gamma: float,
        F: float,
        dt: FloatArray,
        dg: float,
        t: float,
        max_backtracks: int | None = None,
    ) -> tuple[FloatArray, float, PotentialGradient, float] | None:
        """Backtracking from scale ``t`` along ``-(dt, dg)``; ``None`` if no acceptable step
        longer than ``xtol`` is found."""
        o = self.opts
        left = o.max_backtracks if max_backtracks is None else max_backtracks
        chunk = 1
        while left > 0:
            trials: list[tuple[FloatArray, float, float, float]] = []  # θ, γ, t, ‖Δx‖²_α
            short = False
            for _ in range(min(chunk, left)):
                th_new, ga_new = self.move(theta, gamma, dt, dg, t)
                dth, dga = th_new - theta, ga_new - gamma
                if math.sqrt(float(dth @ dth) + dga**2) <= o.xtol:
                    short = True
                    break
                trials.append((th_new, ga_new, t, self.dist2(dth, dga)))
                t *= o.backtrack
            left -= len(trials)
            cands = self.ev.many([tr[0] for tr in trials], [tr[1] for tr in trials])
            for (th_new, ga_new, t_k, d2), cand in zip(trials, cands, strict=True):
                if cand.solution.finite and cand.solution.value <= F - o.armijo * d2 / t_k:
                    return th_new, ga_new, cand, t_k
            if short:
                return None
            chunk = self.BATCH if chunk == 1 else 2 * chunk
        return None


def _min_norm_in_hull(grads: FloatArray) -> FloatArray:
    """Min-norm point of the convex hull of the rows of ``grads`` (small NNLS)."""
    m, n = grads.shape
    big = 1e3 * max(1.0, float(np.max(np.abs(grads))))
    A = np.vstack([grads.T, np.full((1, m), big)])
    b = np.concatenate([np.zeros(n), [big]])
    lam, _ = scipy.optimize.nnls(A, b)
    total = float(lam.sum())
    lam = lam / total if total > 0 else np.full(m, 1.0 / m)
    return np.asarray(lam @ grads, dtype=np.float64)


def _sampling_step(
    st: _Stepper,
    theta: FloatArray,
    gamma: float,
    cur: PotentialGradient,
    radius: float,
    rng: np.random.Generator,
) -> tuple[tuple[FloatArray, float, PotentialGradient, float] | None, float]:
    """One gradient-sampling step; shrinks the radius until a descent step is found or the radius
    drops below ``xtol``. Returns ``(step or None, radius)``."""
    problem, o = st.problem, st.opts
    d = problem.reward_dim
    F = cur.solution.value
    while radius > o.xtol:
        grads = [np.concatenate([cur.dtheta, [cur.dgamma]])] if cur.differentiable else []
        pts_th, pts_ga = [], []
        for _ in range(2 * (d + 1)):
            u = rng.standard_normal(d + 1)
            u *= radius * rng.uniform() ** (1.0 / (d + 1)) / np.linalg.norm(u)
            pts_th.append(project_theta(theta + o.step_theta * u[:d], problem.theta_set))
            pts_ga.append(project_gamma(gamma + o.step_gamma * u[d], problem.gamma_max))
        for ev in st.ev.many(pts_th, pts_ga):  # one batch (the same draws as one at a time)
            if ev.differentiable:
                grads.append(np.concatenate([ev.dtheta, [ev.dgamma]]))
        if grads:
            g = np.array(grads)
            scaled = g * np.concatenate([np.full(d, o.step_theta), [o.step_gamma]])
            if problem.theta_set == "simplex":  # only moves within Σθ = 1 matter
                scaled[:, :d] -= scaled[:, :d].mean(axis=1, keepdims=True)
            dirn = _min_norm_in_hull(scaled)
            norm = float(np.linalg.norm(dirn))
            if norm > o.gtol:
                dt = dirn[:d] / o.step_theta
                dg = float(dirn[d]) / o.step_gamma
                step = st.search(theta, gamma, F, dt, dg, 10.0 * radius / norm)
                if step is not None:
                    return step, radius
        radius *= 0.1
    return None, radius


_Step = tuple[FloatArray, float, PotentialGradient, float]
"""An accepted step of the outer loop: ``(θ, γ, F and its gradient there, scale t)``."""


@dataclass
class _Iterate:
    """The changing state of one :func:`_descend` run between iterations."""

    theta: FloatArray
    """Current θ."""
    gamma: float
    """Current γ."""
    cur: PotentialGradient
    """``F`` and its envelope gradient at ``(θ, γ)``."""
    t: float
    """Scale of the joint (θ, γ) gradient steps."""
    t_g: float = 0.0
    """Scale of the γ-only steps."""
    radius: float = 0.0
    """Current gradient-sampling radius."""
    kink_mode: bool = False
    """Whether the last step that moved was a gradient-sampling step (the next one tries one
    first)."""


def _initial_scale(opts: OuterOptions, cur: PotentialGradient) -> float:
    """The scale ``t`` that makes the first trial step ``initial_step`` long (α-scaled)."""
    gnorm = math.sqrt(
        opts.step_theta**2 * float(cur.dtheta @ cur.dtheta) + opts.step_gamma**2 * cur.dgamma**2
    )
    return opts.initial_step / gnorm if gnorm > 0 else 1.0


def _lower_bound_reason(
    problem: IRLProblem, opts: OuterOptions, cur: PotentialGradient
) -> str | None:
    """Report the progress of an iteration; the reason to stop when ``F`` is at its lower bound
    (``ftol``, or a single-point feasible set when the expert is representable), else None."""
    F = cur.solution.value
    _tick(1, phase="outer loop", F=f"{F:.4g}")
    if opts.ftol >= F:
        return f"F = {F:.3g} reached its lower bound 0"
    if (
        not cur.differentiable
        and math.isinf(cur.solution.multiplier)
        and problem.expert_representable
    ):
        # The feasible set is a single point, which must be η^E (it is always feasible when
        # the expert is in the class): F = f(η^E) is F's lower bound everywhere.
        return (
            "global minimum (to rounding): the feasible set is numerically the single point "
            "η^E, so F = f(η^E), F's lower bound"
        )
    return None


def _kink_step(st: _Stepper, it: _Iterate, run: _Run, rng: np.random.Generator) -> _Step | None:
    """In kink mode, a gradient-sampling step first: on success the radius grows back (up to
    ``sampling_radius``); on failure kink mode ends and the radius is reset."""
    opts = st.opts
    step, it.radius = _sampling_step(st, it.theta, it.gamma, it.cur, it.radius, rng)
    if step is not None:
        run.n_sampling_steps += 1
        it.radius = min(it.radius * 2.0, opts.sampling_radius)
    else:
        it.kink_mode = False
        it.radius = opts.sampling_radius
    return step


def _sampling_fallback(
    st: _Stepper, it: _Iterate, run: _Run, rng: np.random.Generator, why: str
) -> _Step | str:
    """A gradient-sampling step after the gradient step failed for reason ``why`` (entering kink
    mode), or the reason to stop (``nonsmooth=False``, or no descent direction was found)."""
    opts = st.opts
    if not opts.nonsmooth:
        return why + "; stopped (nonsmooth=False)"
    step, it.radius = _sampling_step(st, it.theta, it.gamma, it.cur, it.radius, rng)
    if step is None:
        return (
            why + "; no descent direction from sampled gradients down to radius "
            f"{opts.xtol:g}: Clarke-stationary within tolerance"
        )
    run.n_sampling_steps += 1
    it.kink_mode = True
    return step


def _accept(st: _Stepper, it: _Iterate, run: _Run, step: _Step) -> None:
    """Move to an accepted ``step`` (growing ``t``), then try a γ-only step with its own scale."""
    opts = st.opts
    it.theta, it.gamma, it.cur, it.t = step
    _record(run, step)
    it.t *= opts.grow
    if opts.gamma_steps and it.cur.differentiable and it.cur.dgamma != 0.0:
        # A γ-only step with its own scale: kinks of F in θ (the inner maximizer switching
        # cells) cap the joint step, while F is smooth along γ (docs/irl.md).
        it.t_g = max(it.t_g, it.t)
        g_step = st.search(
            it.theta,
            it.gamma,
            it.cur.solution.value,
            np.zeros_like(it.theta),
            it.cur.dgamma,
            it.t_g,
            6,
        )
        if g_step is not None:
            it.theta, it.gamma, it.cur, it.t_g = g_step
            _record(run, g_step)
            it.t_g *= opts.grow
        else:
            it.t_g = it.t


def _take_step(st: _Stepper, it: _Iterate, run: _Run, rng: np.random.Generator) -> str | None:
    """One iteration's move (a sampling step in kink mode, else a projected-gradient step, else
    a sampling step), recorded in ``run``; the reason to stop instead, if any."""
    opts = st.opts
    cur = it.cur
    step = None
    why = ""
    if it.kink_mode and opts.nonsmooth:
        step = _kink_step(st, it, run, rng)
    if step is None and cur.differentiable:
        th_full, ga_full = st.move(it.theta, it.gamma, cur.dtheta, cur.dgamma, it.t)
        if math.sqrt(st.dist2(th_full - it.theta, ga_full - it.gamma)) / it.t <= opts.gtol:
            return "stationary: gradient mapping below gtol"
        step = st.search(it.theta, it.gamma, cur.solution.value, cur.dtheta, cur.dgamma, it.t)
        why = "the gradient step found no decrease (a kink of F)"
    elif step is None:
        why = (
            "F is not differentiable here ("
            + (cur.solution.reason or "single-point feasible set")
            + ")"
        )
    if step is None:
        fallback = _sampling_fallback(st, it, run, rng, why)
        if isinstance(fallback, str):
            return fallback
        step = fallback
    _accept(st, it, run, step)
    return None


def _stall_reason(opts: OuterOptions, run: _Run) -> str | None:
    """The reason to stop when ``F`` fell by at most ``rtol·F`` over the last ``stall_window``
    accepted iterations, else None."""
    w = opts.stall_window
    if opts.rtol > 0 and len(run.value) > w:
        drop = run.value[-w - 1] - run.value[-1]
        if drop <= opts.rtol * abs(run.value[-1]):
            return (
                f"F fell by {drop:.3g} (≤ rtol·F = {opts.rtol:g}·{run.value[-1]:.4g}) over the "
                f"last {w} iterations"
            )
    return None


def _descend(
    problem: IRLProblem, theta0: FloatArray, gamma0: float, opts: OuterOptions, which: Any
) -> _Run:
    """One run of the outer loop (3.57) from ``(θ₀, γ₀)`` (projected onto Θ × [0, γ_max])."""
    st = _Stepper(problem, opts, which)
    theta = project_theta(theta0, problem.theta_set)
    gamma = project_gamma(gamma0, problem.gamma_max)
    cur = st.ev.one(theta, gamma)
    run = _Run(
        [theta], [gamma], [cur.solution.value], [cur.dtheta], [cur.dgamma], [0.0], cur, False, ""
    )
    if not cur.solution.finite:
        run.reason = f"the start point has F = {cur.solution.value} ({cur.solution.reason})"
        return run
    rng = np.random.default_rng(opts.seed)
    it = _Iterate(theta, gamma, cur, _initial_scale(opts, cur), radius=opts.sampling_radius)
    for _ in range(opts.max_iter):
        reason = _lower_bound_reason(problem, opts, it.cur)
        if reason is None:
            reason = _take_step(st, it, run, rng)
        if reason is None:
            reason = _stall_reason(opts, run)
        if reason is not None:
            run.converged, run.reason = True, reason
            return run
    run.reason = f"iteration cap max_iter={opts.max_iter} reached"
    return run


def _record(run: _Run, step: tuple[FloatArray, float, PotentialGradient, float]) -> None:
    theta, gamma, cur, t = step
    run.theta.append(theta)
    run.gamma.append(gamma)
    run.value.append(cur.solution.value)
    run.gtheta.append(cur.dtheta)
    run.ggamma.append(cur.dgamma)
    run.step.append(t)
    run.final = cur


def _default_start(problem: IRLProblem) -> tuple[FloatArray, float]:
    """The start of :func:`solve_irl` without ``starts``: the simplex's center; on the ball the
    direction of a concave quadratic cost (:func:`cost_direction`) where the reward features
    can express one, else the unit vector along (1, …, 1); γ = γ_max / 2."""
    d = problem.reward_dim
    theta: FloatArray | None = (
        np.full(d, 1.0 / d) if problem.theta_set == "simplex" else cost_direction(problem)
    )
    if theta is None:
        theta = np.full(d, 1.0 / math.sqrt(d))
    return theta, 0.5 * problem.gamma_max


COST_FIT_R2 = 0.9
"""Smallest R² of :func:`cost_direction`'s fit for its direction to be used."""


def cost_direction(problem: IRLProblem) -> FloatArray | None:
    """The unit θ of the reward ``θ·φ(s, a) ≈ −(‖s‖² + ‖a‖²)`` on the demonstrations (least
    squares), a reward that is concave in the action — so ``F`` is finite — for any features
    that contain the squares (``quadratic``, ``polynomial``); None when the fit's R² is below
    :data:`COST_FIT_R2` (the features cannot express such a cost).

    The centre of the ball (θ = 0, every policy optimal) and a positive direction (a convex
    reward, no optimal action) both make ``F`` infinite for such features."""
    rows = problem.lstd
    phi = np.asarray(problem.reward_features(rows.obs, rows.acts), dtype=np.float64)
    target = -(np.sum(rows.obs**2, axis=1) + np.sum(rows.acts**2, axis=1))
    coef, *_ = np.linalg.lstsq(phi, target, rcond=None)
    resid = target - phi @ coef
    spread = float(np.sum((target - target.mean()) ** 2))
    norm = float(np.linalg.norm(coef))
    if spread <= 0 or norm == 0 or 1.0 - float(resid @ resid) / spread < COST_FIT_R2:
        return None
    out: FloatArray = coef / norm
    return out


def _settings(problem: IRLProblem, opts: OuterOptions, extra: dict[str, Any]) -> dict[str, Any]:
    return {"problem": problem.summary(), "outer": dataclasses.asdict(opts), **extra}


@dataclass(frozen=True, eq=False)
class _Selection:
    """The runs of :func:`solve_irl` and the one returned."""

    runs: list[_Run]
    """Every run, in the order of ``start_points``."""
    checks: list[IRLValidation | None]
    """Validation of each run's final point (None where ``F`` is infinite)."""
    start_points: FloatArray
    """(R, d_θ + 1) start points ``(θ, γ)`` of the runs."""
    finals: FloatArray
    """(R,) final ``F`` of each run (``∞`` where it is infinite)."""
    pick: int
    """Index of the returned run."""
    extra_tried: int
    """Runs started from further points because the first pick's validation was flagged."""


def _checked_starts(
    problem: IRLProblem, starts: Sequence[tuple[Any, float]] | None
) -> list[tuple[FloatArray, float]]:
    """The start points of :func:`solve_irl` (the default one when omitted), checked."""
    pts = list(starts) if starts is not None else [_default_start(problem)]
    if not pts:
        raise ParameterError("starts must hold at least one (theta, gamma) pair")
    checked = []
    for theta0, gamma0 in pts:
        th0 = problem.check_theta(theta0)
        g0 = float(gamma0)
        if not (math.isfinite(g0) and 0 <= g0 < 1):
            raise ParameterError(f"a start γ must lie in [0, 1), got {gamma0!r}")
        checked.append((th0, g0))
    return checked


def _raise_if_all_infinite(
    checked: Sequence[tuple[FloatArray, float]], runs: Sequence[_Run], finals: FloatArray
) -> None:
    """Raise :class:`InfeasibleError` (saying how to start elsewhere) when every run ended at an
    infinite ``F``."""
    if not np.any(np.isfinite(finals)):
        tried = ", ".join(f"(θ={np.round(th, 3).tolist()}, γ={g:.3g})" for th, g in checked)
        raise InfeasibleError(
            "F is infinite at every start point: "
            + "; ".join(r.reason for r in runs)
            + f". Tried {tried}; start where F is finite: [solver] start_theta and start_gamma "
            "in a frugalrl irl config, starts=[(theta, gamma)] in Python, or method = "
            '"grid_refine", which starts from the best point of a grid'
        )


def _run_and_select(
    problem: IRLProblem,
    opts: OuterOptions,
    which: Any,
    checked: Sequence[tuple[FloatArray, float]],
) -> _Selection:
    """Descend from every start, validate the runs and pick the best; when the pick's validation
    is flagged, first descend from further starts (:func:`_extra_starts`)."""
    runs: list[_Run] = []
    start_arr: list[FloatArray] = []
    for th0, g0 in checked:
        start_arr.append(np.concatenate([th0, [g0]]))
        runs.append(_descend(problem, th0, g0, opts, which))
    finals = _finals(runs)
    _raise_if_all_infinite(checked, runs, finals)
    checks: list[IRLValidation | None] = [_validate_run(problem, r) for r in runs]
    pick = _pick(problem, opts, finals, checks)
    extra_tried = 0
    chk = checks[pick]
    if chk is not None and chk.flagged and opts.validation_restarts > 0:
        for th0, g0 in _extra_starts(problem, opts, which, np.array(start_arr)):
            start_arr.append(np.concatenate([th0, [g0]]))
            run = _descend(problem, th0, g0, opts, which)
            runs.append(run)
            checks.append(_validate_run(problem, run))
            extra_tried += 1
        finals = _finals(runs)
        pick = _pick(problem, opts, finals, checks)
    return _Selection(runs, checks, np.array(start_arr), finals, pick, extra_tried)


def _history(run: _Run) -> IRLHistory:
    """The iterates of ``run`` as arrays."""
    return IRLHistory(
        np.array(run.theta),
        np.array(run.gamma),
        np.array(run.value),
        np.array(run.gtheta),
        np.array(run.ggamma),
        np.array(run.step),
    )


def _result(
    problem: IRLProblem,
    opts: OuterOptions,
    sel: _Selection,
    extra_settings: dict[str, Any] | None,
) -> IRLResult:
    """The :class:`IRLResult` of the picked run of ``sel``."""
    best = sel.runs[sel.pick]
    validation = sel.checks[sel.pick]
    sol: InnerSolution = best.final.solution
    assert sol.eta is not None
    history = _history(best)
    rf = problem.reward_features
    extra = {
        "n_sampling_steps": best.n_sampling_steps,
        "validation_restarts": {
            "tried": sel.extra_tried,
            "picked_start": int(sel.pick),
            "flagged_runs": int(sum(1 for c in sel.checks if c is not None and c.flagged)),
        },
        **(extra_settings or {}),
    }
    return IRLResult(
        theta=sol.theta,
        gamma=sol.gamma,
        eta=sol.eta,
        value=sol.value,
        multiplier=sol.multiplier,
        inner_status=sol.status,
        converged=best.converged,
        stop_reason=best.reason,
        n_iterations=len(best.theta) - 1,
        history=history,
        start_points=sel.start_points,
        start_values=sel.finals,
        settings=_settings(problem, opts, extra),
        reward_features=rf if isinstance(rf, QuadraticFormFeatures) else None,
        validation=validation,
    )


def solve_irl(
    problem: IRLProblem,
    *,
    starts: Sequence[tuple[Any, float]] | None = None,
    options: OuterOptions | None = None,
    _extra_settings: dict[str, Any] | None = None,
) -> IRLResult:
    """Solve ``min_{θ ∈ Θ, γ ∈ [0, γ_max]} F(θ, γ)`` by projected gradient steps (3.57).

    Args:
        problem: the IRL problem.
        starts: start points ``(θ, γ)`` (projected onto Θ × [0, γ_max]); the center of Θ with
            ``γ_max/2`` when omitted. The run ending with the lowest ``F`` is returned.
        options: outer-loop settings.

    Raises:
        InfeasibleError: ``F`` is infinite at every start point.
    """
    opts = options or OuterOptions()
    which = resolve_solver(problem, opts.solver)
    checked = _checked_starts(problem, starts)
    selection = _run_and_select(problem, opts, which, checked)
    return _result(problem, opts, selection, _extra_settings)


def _finals(runs: Sequence[_Run]) -> FloatArray:
    return np.array([r.final.solution.value if r.final.solution.finite else math.inf for r in runs])


def _validate_run(problem: IRLProblem, run: _Run) -> IRLValidation | None:
    sol = run.final.solution
    if not sol.finite:
        return None
    return problem.validate(sol.theta, sol.gamma, sol.value)


def _pick(
    problem: IRLProblem,
    opts: OuterOptions,
    finals: FloatArray,
    checks: Sequence[IRLValidation | None],
) -> int:
    """Lowest ``F``; among near-ties (``tie_rtol``) prefer a run whose validation passed."""
    best = int(np.argmin(finals))
    scale = problem.weight * float(np.sum(np.linalg.norm(problem.expert_actions, axis=1)))
    tie = finals[best] + opts.tie_rtol * scale
    good = [
        i
        for i in range(len(finals))
        if np.isfinite(finals[i])
        and finals[i] <= tie
        and checks[i] is not None
        and not checks[i].flagged  # type: ignore[union-attr]
    ]
    if good and (checks[best] is None or checks[best].flagged):  # type: ignore[union-attr]
        return min(good, key=lambda i: float(finals[i]))
    return best


def _extra_starts(
    problem: IRLProblem, opts: OuterOptions, which: Any, tried: FloatArray
) -> list[tuple[FloatArray, float]]:
    """The lowest points of a coarse grid (12 discounts × a θ lattice) away from ``tried``."""
    gammas = np.linspace(0.0, problem.gamma_max, 12)
    d = problem.reward_dim
    if problem.theta_set == "simplex":
        thetas = simplex_lattice(d, 10 if d == 2 else 4)
    else:
        eye = np.eye(d)
        thetas = np.vstack([eye, -eye, np.full((1, d), 1.0 / math.sqrt(d))])
    grid = potential_grid(problem, gammas, thetas, solver=which, options=opts.inner)
    out: list[tuple[FloatArray, float]] = []
    for i, j in grid.lowest(grid.values.size):
        pt = np.concatenate([grid.thetas[j], [grid.gammas[i]]])
        if np.min(np.linalg.norm(tried - pt, axis=1)) < 0.05:
            continue
        if out and min(float(np.linalg.norm(np.concatenate([t, [g]]) - pt)) for t, g in out) < 0.05:
            continue
        out.append((grid.thetas[j].copy(), float(grid.gammas[i])))
        if len(out) >= opts.validation_restarts:
            break
    return out


def solve_irl_grid_refine(
    problem: IRLProblem,
    gammas: Any | None = None,
    thetas: Any | None = None,
    *,
    n_starts: int = 1,
    grid: PotentialGrid | None = None,
    options: OuterOptions | None = None,
) -> IRLResult:
    """Grid search then refinement: the ``n_starts`` lowest grid points start :func:`solve_irl`.

    Defaults: 100 discounts in ``[0, γ_max]``; θ₀ in ``{0, 0.01, ..., 1}`` for a 2-feature simplex
    reward, the lattice of step 0.1 on a larger simplex (pass ``thetas`` for a ball). A
    precomputed ``grid`` may be passed instead. The grid minimum is recorded in
    ``result.settings["grid"]``.
    """
    opts = options or OuterOptions()
    if n_starts < 1:
        raise ParameterError(f"n_starts must be >= 1, got {n_starts}")
    if grid is None:
        gs = np.linspace(0.0, problem.gamma_max, 100) if gammas is None else gammas
        if thetas is None:
            if problem.theta_set != "simplex":
                raise ParameterError("pass thetas: there is no default grid on a ball")
            ths: Any = (
                np.linspace(0.0, 1.0, 101)
                if problem.reward_dim == 2
                else simplex_lattice(problem.reward_dim, 10)
            )
        else:
            ths = thetas
        grid = potential_grid(problem, gs, ths, solver=opts.solver, options=opts.inner)
    picks = grid.lowest(n_starts)
    if not picks:
        grid.argmin()  # raises InfeasibleError with the reasons
    starts = [(grid.thetas[j], float(grid.gammas[i])) for i, j in picks]
    g_best, th_best, f_best = grid.best()
    extra = {
        "grid": {
            "shape": list(grid.values.shape),
            "gamma_range": [float(grid.gammas.min()), float(grid.gammas.max())],
            "argmin_gamma": g_best,
            "argmin_theta": th_best.tolist(),
            "argmin_value": f_best,
            "solver": grid.solver,
        }
    }
    return solve_irl(problem, starts=starts, options=opts, _extra_settings=extra)
