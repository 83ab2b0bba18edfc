"""Inner problem of (3.55): F(θ, γ), the two solvers, ±∞ statuses and the envelope gradient."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.errors import ParameterError, ShapeError
from frugalrl.irl import InnerOptions, IRLProblem, LinearPolicy, expert_q, potential
from frugalrl.irl.inner import potential_gradient, resolve_solver
from frugalrl.irl.policies import LinearPolicyClass


def _interval_by_hand(p: IRLProblem, theta: np.ndarray, gamma: float) -> tuple[float, float]:
    """Scalar closed form: Σ_s Q̂(s, ηs) = S₂(ω₁ + ω₂η² + ω₃η) for ψ = [s², a², sa]; the feasible
    set is an interval, f = |η - η^E| Σ|s|, F = max at the end further from η^E."""
    w = expert_q(p, gamma).omega(theta)
    s = p.irl_states[:, 0]
    S2, S1 = float(np.sum(s**2)), float(np.sum(np.abs(s)))
    eta_e = p.fitted_expert_eta[0]
    slack = p.slack_value(gamma)
    # S2 (w2 η² + w3 η - w2 ηE² - w3 ηE) + slack >= 0, with w2 < 0.
    a, b, c = S2 * w[1], S2 * w[2], -S2 * (w[1] * eta_e**2 + w[2] * eta_e) + slack
    disc = math.sqrt(b * b - 4 * a * c)
    roots = sorted([(-b - disc) / (2 * a), (-b + disc) / (2 * a)])
    ends = [abs(r - eta_e) * S1 for r in roots]
    best = int(np.argmax(ends))
    return ends[best], roots[best]


@pytest.mark.parametrize(("theta0", "gamma"), [(0.0, 0.0), (0.5, 0.5), (1.0, 0.9), (0.2, 0.95)])
def test_exact_scalar_matches_hand_closed_form(
    scalar0: IRLProblem, theta0: float, gamma: float
) -> None:
    theta = np.array([theta0, 1 - theta0])
    sol = potential(scalar0, theta, gamma)
    F, eta = _interval_by_hand(scalar0, theta, gamma)
    assert sol.status == "optimal" and sol.solver == "exact"
    # (0, 0) is the degenerate point F ≈ 0 where both are rounding noise of size ~1e-6.
    assert sol.value == pytest.approx(F, rel=1e-7, abs=1e-5)
    assert sol.eta is not None and sol.eta[0] == pytest.approx(eta, rel=1e-7, abs=1e-7)
    assert abs(sol.constraint) < 1e-9 * (1 + abs(F))


def test_f_and_g_of_the_solution(scalar0: IRLProblem) -> None:
    """η* is feasible, the constraint is active, and F = f(η*)."""
    theta, gamma = np.array([0.4, 0.6]), 0.7
    sol = potential(scalar0, theta, gamma)
    assert sol.eta is not None
    assert sol.value == pytest.approx(scalar0.distance_value(sol.eta))
    omega = expert_q(scalar0, gamma).omega(theta)
    neg_g = (scalar0.learner_q_features(sol.eta) - scalar0.expert_q_features) @ omega + (
        scalar0.slack_value(gamma)
    )
    assert neg_g == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    "case", [(1, 1, False), (2, 1, False), (1, 1, True), (2, 2, False), (3, 1, False)]
)
def test_exact_and_general_solvers_agree(
    random_problem: Callable[..., IRLProblem], case: tuple[int, int, bool]
) -> None:
    d_s, d_a, offset = case
    seen_optimal = 0
    for seed in range(3):
        p = random_problem(seed, d_s=d_s, d_a=d_a, offset=offset)
        rng = np.random.default_rng(seed + 100)
        theta, gamma = rng.dirichlet(np.ones(3)), float(rng.uniform(0, 0.9))
        e = potential(p, theta, gamma, solver="exact")
        g = potential(p, theta, gamma, solver="general")
        assert e.status == g.status
        if e.finite:
            seen_optimal += 1
            assert g.value == pytest.approx(e.value, rel=1e-6)
            assert g.multiplier == pytest.approx(e.multiplier, rel=1e-4)
            assert e.eta is not None and g.eta is not None
            assert p.distance_value(g.eta) == pytest.approx(p.distance_value(e.eta), rel=1e-6)
    assert seen_optimal >= 1


def test_exact_and_general_agree_with_w2_on_scalar(
    random_problem: Callable[..., IRLProblem],
) -> None:
    p = random_problem(5, d_s=1, d_a=1, distance="w2")
    theta = np.array([0.2, 0.5, 0.3])
    e = potential(p, theta, 0.6, solver="exact")
    g = potential(p, theta, 0.6, solver="general")
    assert e.finite and g.value == pytest.approx(e.value, rel=1e-6)


def test_vector_w2_solver_selection(random_problem: Callable[..., IRLProblem]) -> None:
    p = random_problem(1, d_s=2, d_a=1, distance="w2")
    assert p.w2_candidates is not None
    assert resolve_solver(p, "auto") == "exact"
    four = random_problem(1, d_s=4, d_a=1, distance="w2")  # d_η = 4: no enumeration
    assert four.w2_candidates is None
    assert resolve_solver(four, "auto") == "ascent"
    with pytest.raises(ParameterError, match="w2_squared"):
        resolve_solver(four, "exact")
    two_actions = random_problem(1, d_s=2, d_a=2, distance="w2")
    assert resolve_solver(two_actions, "auto") == "general"
    with pytest.raises(ParameterError, match="ascent"):
        resolve_solver(two_actions, "ascent")
    with pytest.raises(ParameterError, match="solver must be"):
        resolve_solver(p, "fast")  # type: ignore[arg-type]


@pytest.mark.parametrize(("d_s", "offset"), [(1, True), (2, False), (2, True)])
def test_vector_w2_exact_matches_general_and_ascent(
    random_problem: Callable[..., IRLProblem], d_s: int, offset: bool
) -> None:
    """Cell enumeration (d_η = 2, 3) = SLSQP multi-start = sign-fixing ascent, on random points."""
    rng = np.random.default_rng(3)
    seen = 0
    for seed in range(2):
        p = random_problem(seed, d_s=d_s, d_a=1, offset=offset, distance="w2")
        assert p.w2_candidates is not None
        for _ in range(3):
            theta = rng.dirichlet(np.ones(3))
            gamma = float(rng.uniform(0, 0.95))
            e = potential(p, theta, gamma, solver="exact")
            a = potential(p, theta, gamma, solver="ascent")
            g = potential(p, theta, gamma, solver="general", options=InnerOptions(n_restarts=6))
            assert e.status == a.status == g.status
            if e.status != "optimal":
                continue
            seen += 1
            assert e.eta is not None
            assert e.value == pytest.approx(p.distance_value(e.eta), rel=1e-10)
            assert abs(e.constraint) <= 1e-7 * (1 + e.value)
            # The exact value is the global maximum: no other solver finds more.
            assert g.value <= e.value * (1 + 1e-6) + 1e-9
            assert g.value == pytest.approx(e.value, rel=1e-5)
            assert a.value == pytest.approx(e.value, rel=1e-9)
    assert seen >= 4


def test_vector_w2_exact_is_a_global_maximum_on_a_dense_boundary_scan(
    random_problem: Callable[..., IRLProblem],
) -> None:
    """d_η = 2: f on 20 000 points of the ellipse's boundary never exceeds the exact F."""
    p = random_problem(2, d_s=1, d_a=1, offset=True, distance="w2")
    theta, gamma = np.array([0.3, 0.3, 0.4]), 0.5
    sol = potential(p, theta, gamma)
    assert sol.finite and sol.solver == "exact" and sol.eta is not None
    qd = p.quadratic
    assert qd is not None
    omega = expert_q(p, gamma).omega(theta)
    P = np.einsum("w,wij->ij", omega, qd.quad)
    E = -0.5 * (P + P.T)
    m = 0.5 * np.linalg.solve(E, omega @ qd.lin)
    rho = m @ E @ m + omega @ (qd.const - p.expert_q_features) + p.slack_value(gamma)
    L = np.linalg.cholesky(np.linalg.inv(E))
    ang = np.linspace(0, 2 * np.pi, 20_000, endpoint=False)
    pts = m + np.sqrt(rho) * (np.stack([np.cos(ang), np.sin(ang)], axis=1) @ L.T)
    scan = max(p.distance_value(e) for e in pts)
    assert scan <= sol.value * (1 + 1e-12)
    assert scan == pytest.approx(sol.value, rel=1e-6)


def test_vector_w2_envelope_gradient_matches_finite_differences(
    random_problem: Callable[..., IRLProblem],
) -> None:
    p = random_problem(4, d_s=2, d_a=1, distance="w2")
    theta, gamma = np.array([0.5, 0.2, 0.3]), 0.4
    grad = potential_gradient(p, theta, gamma)
    assert grad.differentiable and grad.solution.solver == "exact"
    h = 1e-6
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        fd = (potential(p, theta + e, gamma).value - potential(p, theta - e, gamma).value) / (2 * h)
        assert grad.dtheta[i] == pytest.approx(fd, rel=1e-4, abs=1e-6)
    fd_g = (potential(p, theta, gamma + h).value - potential(p, theta, gamma - h).value) / (2 * h)
    assert grad.dgamma == pytest.approx(fd_g, rel=1e-4, abs=1e-6)


def test_unbounded_when_q_hat_is_convex_in_the_action(
    random_problem: Callable[..., IRLProblem],
) -> None:
    p = random_problem(0, d_s=1, d_a=1, concave=False)
    for solver in ("exact", "general"):
        sol = potential(p, np.array([0.3, 0.3, 0.4]), 0.0, solver=solver)
        assert sol.status == "unbounded"
        assert sol.value == math.inf and sol.eta is None
        assert "unbounded" in sol.reason


def test_zero_reward_on_the_ball_is_unbounded(random_problem: Callable[..., IRLProblem]) -> None:
    p = random_problem(0, d_s=1, d_a=1, theta_set="ball")
    sol = potential(p, np.zeros(3), 0.5)
    assert sol.status == "unbounded" and sol.value == math.inf
    grad = potential_gradient(p, np.zeros(3), 0.5)
    assert not grad.differentiable and np.all(grad.dtheta == 0)


def _non_representable(scalar0: IRLProblem, infeasible_as: str) -> IRLProblem:
    """Expert u = -Ks + 0.3 (an offset the learner ηs lacks) and a reward whose greedy policy is
    that expert: at γ = 0 (no slack) every ηs is strictly worse, so g ≤ 0 has no solution."""
    from frugalrl.irl import QuadraticFormFeatures

    K = -scalar0.fitted_expert_eta[0]
    expert = LinearPolicy(LinearPolicyClass.identity(1, 1, offset=True), np.array([-K, 0.3]))
    # r(s, a) = -(a - (-K s + 0.3))² - s²
    H = np.array([[-1.0 - K * K, -K, 0.3 * K], [-K, -1.0, 0.3], [0.3 * K, 0.3, -0.09]])
    phi = QuadraticFormFeatures(H[None], 1)
    from frugalrl.irl import QuadraticQFeatures

    return IRLProblem(
        expert=expert,
        lstd=scalar0.lstd,
        irl_states=scalar0.irl_states,
        reward_features=phi,
        q_features=QuadraticQFeatures(linear=True, constant=True),
        infeasible_as=infeasible_as,  # type: ignore[arg-type]
    )


def test_infeasible_inner_problem(scalar0: IRLProblem) -> None:
    p = _non_representable(scalar0, "exclude")
    assert not p.expert_representable
    for solver in ("exact", "general"):
        sol = potential(p, np.array([1.0]), 0.0, solver=solver)
        assert sol.status == "infeasible", solver
        assert sol.value == math.inf and "+∞" in sol.reason
    sup = _non_representable(scalar0, "sup")
    sol = potential(sup, np.array([1.0]), 0.0)
    assert sol.status == "infeasible" and sol.value == -math.inf and "-∞" in sol.reason
    # With enough slack (large γ) the learner's class becomes feasible again.
    assert potential(p, np.array([1.0]), 0.98).status == "optimal"


@settings(max_examples=40, deadline=None)
@given(theta0=st.floats(0, 1), gamma=st.floats(0, 0.99))
def test_potential_is_never_nan(scalar0: IRLProblem, theta0: float, gamma: float) -> None:
    sol = potential(scalar0, np.array([theta0, 1 - theta0]), gamma)
    assert not math.isnan(sol.value)
    assert sol.value >= 0
    assert sol.finite == math.isfinite(sol.value)
    grad = potential_gradient(scalar0, np.array([theta0, 1 - theta0]), gamma)
    assert np.all(np.isfinite(grad.dtheta)) and math.isfinite(grad.dgamma)


def _fd_gradient(
    p: IRLProblem, theta: np.ndarray, gamma: float, solver: str, h: float = 1e-6
) -> tuple[np.ndarray, float]:
    def pot(t: np.ndarray, g: float) -> float:
        return potential(p, t, g, solver=solver).value  # type: ignore[arg-type]

    dt = np.array(
        [
            (pot(theta + h * e, gamma) - pot(theta - h * e, gamma)) / (2 * h)
            for e in np.eye(theta.size)
        ]
    )
    dg = (pot(theta, gamma + h) - pot(theta, gamma - h)) / (2 * h)
    return dt, dg


@pytest.mark.parametrize(("theta0", "gamma"), [(0.5, 0.5), (0.9, 0.3), (0.1, 0.8)])
def test_scalar_gradient_matches_finite_differences(
    scalar0: IRLProblem, theta0: float, gamma: float
) -> None:
    theta = np.array([theta0, 1 - theta0])
    grad = potential_gradient(scalar0, theta, gamma)
    assert grad.differentiable
    dt, dg = _fd_gradient(scalar0, theta, gamma, "exact")
    np.testing.assert_allclose(grad.dtheta, dt, rtol=1e-4, atol=1e-6)
    assert grad.dgamma == pytest.approx(dg, rel=1e-4, abs=1e-6)


def test_scalar_gradient_equals_implicit_function_formula(scalar0: IRLProblem) -> None:
    """(3.56): dF/dθ = (∂f/∂η)(-∂g/∂θ / ∂g/∂η) for a scalar η equals the envelope form."""
    theta, gamma = np.array([0.3, 0.7]), 0.6
    grad = potential_gradient(scalar0, theta, gamma)
    sol = grad.solution
    assert sol.eta is not None
    h = 1e-7
    df = (scalar0.distance_value(sol.eta + h) - scalar0.distance_value(sol.eta - h)) / (2 * h)
    omega = expert_q(scalar0, gamma).omega(theta)

    def g_of(eta: np.ndarray) -> float:
        return -float((scalar0.learner_q_features(eta) - scalar0.expert_q_features) @ omega)

    dg_deta = (g_of(sol.eta + h) - g_of(sol.eta - h)) / (2 * h)
    dpsi = scalar0.learner_q_features(sol.eta) - scalar0.expert_q_features
    dg_dtheta = -expert_q(scalar0, gamma).weights.T @ dpsi
    np.testing.assert_allclose(grad.dtheta, df * (-dg_dtheta / dg_deta), rtol=1e-5)


@pytest.mark.parametrize("case", [(2, 1, False), (1, 1, True), (2, 2, False)])
def test_vector_gradient_matches_finite_differences(
    random_problem: Callable[..., IRLProblem], case: tuple[int, int, bool]
) -> None:
    d_s, d_a, offset = case
    for seed in range(6):
        p = random_problem(seed, d_s=d_s, d_a=d_a, offset=offset)
        theta, gamma = np.array([0.2, 0.3, 0.5]), 0.5
        grad = potential_gradient(p, theta, gamma)
        if grad.differentiable:
            break
    assert grad.differentiable
    dt, dg = _fd_gradient(p, theta, gamma, "exact")
    np.testing.assert_allclose(grad.dtheta, dt, rtol=1e-4, atol=1e-6)
    assert grad.dgamma == pytest.approx(dg, rel=1e-4, abs=1e-6)


def test_general_solver_gradient_matches_exact(random_problem: Callable[..., IRLProblem]) -> None:
    p = random_problem(2, d_s=2, d_a=1)
    theta, gamma = np.array([0.2, 0.3, 0.5]), 0.4
    e = potential_gradient(p, theta, gamma, solver="exact")
    g = potential_gradient(p, theta, gamma, solver="general")
    np.testing.assert_allclose(g.dtheta, e.dtheta, rtol=1e-4, atol=1e-8)
    assert g.dgamma == pytest.approx(e.dgamma, rel=1e-4)


class _TanhPolicy:
    """A nonlinear differentiable class π_η(s) = η₀ tanh(η₁ s) (tests the protocol)."""

    n_params = 2
    action_dim = 1

    def action(self, eta: np.ndarray, states: np.ndarray) -> np.ndarray:
        return np.asarray(eta[0] * np.tanh(eta[1] * states[:, :1]))

    def jacobian(self, eta: np.ndarray, states: np.ndarray) -> np.ndarray:
        s = states[:, 0]
        t = np.tanh(eta[1] * s)
        return np.stack([t, eta[0] * s * (1 - t * t)], axis=1)[:, None, :]


def test_general_solver_with_nonlinear_policy(scalar0: IRLProblem) -> None:
    p = IRLProblem(
        expert=scalar0.expert,
        lstd=scalar0.lstd,
        irl_states=scalar0.irl_states,
        reward_features=scalar0.reward_features,
        q_features=scalar0.q_features,
        policy=_TanhPolicy(),
    )
    assert p.quadratic is None and resolve_solver(p, "auto") == "general"
    assert not p.expert_representable  # -K s is not η₀ tanh(η₁ s) exactly
    sol = potential(p, np.array([0.5, 0.5]), 0.5, options=InnerOptions(n_restarts=6))
    assert sol.status == "optimal" and sol.eta is not None
    assert sol.value > 0 and abs(sol.constraint) < 1e-6
    # An ε'-check: no feasible point of a dense 2-D scan is better.
    omega = expert_q(p, 0.5).omega(np.array([0.5, 0.5]))
    best = 0.0
    for a in np.linspace(-3, 3, 61):
        for b in np.linspace(-3, 3, 61):
            eta = np.array([a, b])
            neg_g = (p.learner_q_features(eta) - p.expert_q_features) @ omega + p.slack_value(0.5)
            if neg_g >= 0:
                best = max(best, p.distance_value(eta))
    assert sol.value >= best - 1e-6 * (1 + best)


def test_theta_shape_checked(scalar0: IRLProblem) -> None:
    with pytest.raises(ShapeError, match="theta"):
        potential(scalar0, np.ones(3), 0.5)
    with pytest.raises(ParameterError, match="gamma"):
        potential(scalar0, np.ones(2) / 2, 1.0)


def test_inner_options_validated() -> None:
    bad: list[dict[str, Any]] = [{"n_restarts": 0}, {"eta_bound": 0.0}, {"ftol": -1.0}]
    for kw in bad:
        with pytest.raises(ParameterError):
            InnerOptions(**kw)


def test_exact_vector_solutions_are_feasible(random_problem: Callable[..., IRLProblem]) -> None:
    """η* lies on the ellipsoid (g(η*) ≈ 0, never > 0), including near-hard secular cases."""
    from frugalrl.irl import scalar_lqg_irl_problem

    p = scalar_lqg_irl_problem(
        0.4,
        rng=np.random.default_rng(2),
        preset="thesis-literal",
        distance="w2_squared",
        policy_offset=True,
    )
    # (γ^E, r^E): Q̂'s greedy policy is the expert, f is constant on the ellipsoid (hard case).
    for theta0, gamma in ((1.0, 0.9), (0.5, 0.5), (0.0, 0.3)):
        sol = potential(p, np.array([theta0, 1 - theta0]), gamma)
        assert sol.finite and sol.constraint <= 1e-10 * (1 + sol.value)
    q = random_problem(3, d_s=2, d_a=2)
    for gamma in (0.0, 0.4, 0.8):
        sol = potential(q, np.array([0.2, 0.3, 0.5]), gamma)
        if sol.finite:
            assert abs(sol.constraint) <= 1e-9 * (1 + sol.value)


def test_offset_without_linear_psi_changes_nothing() -> None:
    """With ψ = [s², a², sa] and W₂², P = ω₂Σxxᵀ is proportional to f's Gram matrix and the
    ellipsoid's center has zero offset, so F with π = η[s; 1] equals F with π = ηs (docs/irl.md)."""
    from frugalrl.irl import potential_grid, scalar_lqg_irl_problem

    gam, th = np.linspace(0, 0.99, 12), np.linspace(0, 1, 11)
    for goal in (0.0, 0.4):
        kw = {"rng": np.random.default_rng(2), "distance": "w2_squared"}
        a = potential_grid(scalar_lqg_irl_problem(goal, preset="thesis-literal", **kw), gam, th)  # type: ignore[arg-type]
        kw["rng"] = np.random.default_rng(2)
        b = potential_grid(
            scalar_lqg_irl_problem(goal, preset="thesis-literal", policy_offset=True, **kw),  # type: ignore[arg-type]
            gam,
            th,
        )
        big = a.values > 1e-3
        np.testing.assert_allclose(b.values[big], a.values[big], rtol=1e-9)
