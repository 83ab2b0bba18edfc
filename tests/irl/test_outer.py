"""Outer problem (3.57), potential grids (Fig 3.1) and the thesis's x̄ = 0 claim."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from frugalrl.errors import InfeasibleError, ParameterError, ShapeError
from frugalrl.irl import (
    IRLProblem,
    OuterOptions,
    potential,
    potential_grid,
    scalar_lqg_irl_problem,
    solve_irl,
    solve_irl_grid_refine,
)
from frugalrl.irl.inner import STATUS_CODES, potential_gradient
from frugalrl.irl.outer import simplex_lattice, two_feature_thetas

GAMMAS = np.linspace(0.0, 0.99, 100)
THETA0 = np.linspace(0.0, 1.0, 101)


def test_grid_matches_pointwise_evaluation(scalar0: IRLProblem) -> None:
    gammas, th0 = np.array([0.0, 0.3, 0.9]), np.array([0.0, 0.25, 1.0])
    grid = potential_grid(scalar0, gammas, th0)
    assert grid.values.shape == (3, 3) and grid.etas.shape == (3, 3, 1)
    for i, g in enumerate(gammas):
        for j, t in enumerate(th0):
            sol = potential(scalar0, [t, 1 - t], g)
            assert grid.values[i, j] == pytest.approx(sol.value, rel=1e-10, abs=1e-12)
            assert grid.multipliers[i, j] == pytest.approx(sol.multiplier, rel=1e-8)
    general = potential_grid(scalar0, gammas[1:], th0[1:], solver="general")
    np.testing.assert_allclose(general.values, grid.values[1:, 1:], rtol=1e-6)


def test_grid_in_chunks_equals_one_block(scalar0: IRLProblem) -> None:
    a = potential_grid(scalar0, GAMMAS[::10], THETA0[::10])
    b = potential_grid(scalar0, GAMMAS[::10], THETA0[::10], max_chunk_elements=1)
    np.testing.assert_array_equal(a.values, b.values)


def test_fig31_goal_zero_grid_optimum(scalar0: IRLProblem) -> None:
    """§3.4.3.1: at x̄ = 0 the optimum is γ* = 0 with r_θ* = Q^{π^E} (θ₀ = 0) and η* = expert."""
    grid = potential_grid(scalar0, GAMMAS, THETA0)
    gamma, theta, value = grid.best()
    assert gamma == 0.0
    assert theta[0] == 0.0 and theta[1] == 1.0
    assert value < 1e-4
    i, j = grid.argmin()
    assert grid.etas[i, j, 0] == pytest.approx(scalar0.fitted_expert_eta[0], abs=1e-6)
    assert grid.etas[i, j, 0] == pytest.approx(-0.588, abs=1e-3)
    # The real reward at the expert's discount is nearly as good (only the slack separates it).
    j1 = int(np.argmin(np.abs(THETA0 - 1.0)))
    i9 = int(np.argmin(np.abs(GAMMAS - 0.9)))
    assert grid.values[i9, j1] < 0.05 * grid.values[0, j1]


def test_fig31_goal_zero_solver(scalar0: IRLProblem) -> None:
    for result in (solve_irl(scalar0), solve_irl_grid_refine(scalar0)):
        assert result.gamma == pytest.approx(0.0, abs=1e-3)
        assert result.theta[0] == pytest.approx(0.0, abs=1e-3)
        assert result.eta[0] == pytest.approx(-0.588, abs=2e-3)
        assert result.value < 1e-3
        assert result.converged


def test_default_seed_goal_04_moves_to_expert_discount_and_real_reward() -> None:
    """Measured, default interpretation, seed 0 (docs/irl.md): at x̄ = 0.4 the grid argmin is
    (γ^E, r^E) as the thesis claims. Over 50 seeds this holds only for a minority; see the doc."""
    p = scalar_lqg_irl_problem(0.4, preset="thesis-literal", rng=np.random.default_rng(0))
    gamma, theta, _ = potential_grid(p, GAMMAS, THETA0).best()
    assert gamma == pytest.approx(0.9, abs=0.05)
    assert theta[0] >= 0.95


def test_outer_loop_decreases_and_respects_the_sets(scalar0: IRLProblem) -> None:
    p = scalar_lqg_irl_problem(
        0.2, preset="thesis-literal", rng=np.random.default_rng(1), gamma_max=0.95
    )
    res = solve_irl(
        p,
        starts=[([0.5, 0.5], 0.8), ([2.0, -1.0], 1.0 - 1e-9)],
        options=OuterOptions(validation_restarts=0),
    )
    h = res.history
    assert np.all(np.diff(h.value) <= 1e-12)
    assert np.all(h.gamma >= 0) and np.all(h.gamma <= 0.95)
    np.testing.assert_allclose(h.theta.sum(axis=1), 1.0)
    assert np.all(h.theta >= 0)
    assert res.value == pytest.approx(min(res.start_values))
    assert res.value == pytest.approx(potential(p, res.theta, res.gamma).value)
    assert res.start_points.shape == (2, 3)
    assert math.isfinite(res.value) and res.inner_status == "optimal"


def test_plain_gradient_steps_without_nonsmooth_fallback(scalar0: IRLProblem) -> None:
    res = solve_irl(scalar0, options=OuterOptions(nonsmooth=False, max_iter=50))
    smooth = solve_irl(scalar0)
    assert res.settings["n_sampling_steps"] == 0
    assert res.value >= smooth.value - 1e-12
    assert np.all(np.diff(res.history.value) <= 1e-12)


def test_solver_is_deterministic() -> None:
    def run() -> tuple[np.ndarray, float, float]:
        p = scalar_lqg_irl_problem(0.3, preset="thesis-literal", rng=np.random.default_rng(3))
        r = solve_irl(p, options=OuterOptions(validation_restarts=0))
        return r.theta, r.gamma, r.value

    a, b = run(), run()
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1] and a[2] == b[2]


def test_grid_refine_improves_on_the_grid() -> None:
    p = scalar_lqg_irl_problem(0.2, preset="thesis-literal", rng=np.random.default_rng(0))
    grid = potential_grid(p, GAMMAS, THETA0)
    res = solve_irl_grid_refine(p, grid=grid, n_starts=2)
    assert res.value <= grid.best()[2] + 1e-12
    assert res.settings["grid"]["argmin_value"] == pytest.approx(grid.best()[2])
    assert res.start_points.shape[0] == 2


def test_all_starts_infinite_raises(random_problem: Callable[..., IRLProblem]) -> None:
    p = random_problem(0, d_s=1, d_a=1, concave=False)
    with pytest.raises(InfeasibleError, match="every start") as info:
        solve_irl(p, starts=[(np.ones(3) / 3, 0.0)])
    message = str(info.value)  # says where it started and how to start elsewhere (issue 18)
    assert "γ=0" in message and "start_theta" in message and "starts=" in message
    grid = potential_grid(p, [0.0, 0.5], np.ones((1, 3)) / 3)
    assert np.all(grid.status == STATUS_CODES["unbounded"]) and "unbounded" in grid.reasons
    with pytest.raises(InfeasibleError, match="infinite at every grid point"):
        grid.argmin()


def test_vector_eta_outer_loop(random_problem: Callable[..., IRLProblem]) -> None:
    p = random_problem(1, d_s=2, d_a=1)
    grid = potential_grid(p, np.linspace(0, 0.9, 10), simplex_lattice(3, 4))
    res = solve_irl_grid_refine(p, grid=grid)
    assert res.value <= grid.best()[2] + 1e-12
    assert res.eta.shape == (2,)


def test_grid_helpers_and_bad_input(scalar0: IRLProblem) -> None:
    np.testing.assert_allclose(two_feature_thetas([0.0, 0.3]), [[0.0, 1.0], [0.3, 0.7]])
    lat = simplex_lattice(3, 2)
    assert lat.shape == (6, 3)
    np.testing.assert_allclose(lat.sum(axis=1), 1.0)
    with pytest.raises(ParameterError, match="θ₀"):
        two_feature_thetas([1.5])
    with pytest.raises(ShapeError, match="thetas"):
        potential_grid(scalar0, [0.5], np.ones((2, 3)))
    with pytest.raises(ParameterError, match="gamma"):
        potential_grid(scalar0, [0.5, 1.0], THETA0)
    with pytest.raises(ParameterError, match="start"):
        solve_irl(scalar0, starts=[([0.5, 0.5], 1.0)])
    with pytest.raises(ParameterError, match="backtrack"):
        OuterOptions(backtrack=1.0)
    with pytest.raises(ParameterError, match="initial_step"):
        OuterOptions(initial_step=0.0)


# Argmins of solve_irl_grid_refine at x̄ = 0.4 before the outer loop batched its evaluations and
# cached the per-γ LSTDQ solves (one point at a time): (preset, data seed) → (γ*, θ*). The
# literal seeds are flagged, so they also run the 4 validation restarts. Only the argmin is kept:
# F there is recomputed in the test by the one-point path (`potential`), on the machine that runs
# it, since F* near its floor 0 is set by the solvers' tolerances and differs from one BLAS kernel
# to another (seed 1: 6.25e-07 on one kernel, 1.15e-06 on another; seed 5: 1.25e-05 vs 1.19e-05).
_BEFORE_BATCHING = {
    ("thesis-literal", 1): (0.0, [0.9080259484654545, 0.09197405153454555]),
    ("thesis-literal", 5): (0.0, [0.8132791379604588, 0.18672086203954116]),
    ("thesis-literal", 9): (0.9344078460181808, [0.928811300447805, 0.07118869955219498]),
    ("recover-expert", 3): (0.896037325806282, [0.9999466371858269, 5.336281417307196e-05]),
}


@pytest.mark.parametrize(("preset", "seed"), list(_BEFORE_BATCHING))
def test_batched_outer_loop_gives_the_results_of_one_point_at_a_time(
    preset: str, seed: int
) -> None:
    """The batched loop lands on the one-point loop's argmin with the same F, up to the solvers'
    tolerances: the outer loop stops once F falls by less than ``rtol·F`` (OuterOptions.rtol =
    1e-5), and near F = 0 the inner problem resolves F only to ≈ 1e-6 of its scale
    ``Σ‖π^E(s)‖`` (the tie scale of ``_pick``): measured F* ≈ 1e-5..1e-7 of it at seeds 1, 5."""
    problem = scalar_lqg_irl_problem(0.4, preset=preset, rng=np.random.default_rng(seed))  # type: ignore[arg-type]
    res = solve_irl_grid_refine(problem)
    gamma, theta = _BEFORE_BATCHING[(preset, seed)]
    # the reported F is F at the reported point, by the one-point path
    assert res.value == pytest.approx(potential(problem, res.theta, res.gamma).value, rel=1e-9)
    # the same argmin (a few 1e-7 apart across BLAS kernels)
    assert res.gamma == pytest.approx(gamma, abs=1e-5)
    np.testing.assert_allclose(res.theta, theta, atol=1e-5)
    # F* equals F at the one-point argmin, evaluated here, within the stopping tolerance
    scale = problem.weight * float(np.sum(np.linalg.norm(problem.expert_actions, axis=1)))
    old = potential(problem, theta, gamma).value
    tol = OuterOptions().rtol * old + 1e-6 * scale
    assert abs(res.value - old) <= tol
    assert res.validation is not None
    assert res.validation.flagged == (preset == "thesis-literal")


def test_batched_evaluations_equal_single_point_gradients(scalar0: IRLProblem) -> None:
    from frugalrl.irl.inner import resolve_solver
    from frugalrl.irl.outer import _Evaluator

    ev = _Evaluator(scalar0, OuterOptions(), resolve_solver(scalar0, "auto"))
    pts = [
        (np.array([t0, 1.0 - t0]), g) for t0, g in ((0.2, 0.0), (0.7, 0.5), (1.0, 0.9), (0.4, 0.5))
    ]
    batch = ev.many([p[0] for p in pts], [p[1] for p in pts])
    for (theta, gamma), b in zip(pts, batch, strict=True):
        one = potential_gradient(scalar0, theta, gamma)
        assert b.solution.status == one.solution.status
        assert b.solution.value == pytest.approx(one.solution.value, rel=1e-12, abs=1e-15)
        np.testing.assert_allclose(b.dtheta, one.dtheta, rtol=1e-10, atol=1e-14)
        assert b.dgamma == pytest.approx(one.dgamma, rel=1e-10, abs=1e-14)
        assert b.differentiable == one.differentiable
