"""Targeted tests of the IRL experiments (Figs 3.1-3.6): curve bookkeeping (samples to a
tolerance, crossovers), the exact scalar REINFORCE objective, the claim bookkeeping of the
landscape, config validation, determinism of units and the Mountain Car / pitch helpers. The
quick presets themselves run in ``test_quick_presets.py``."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.envs.lqg import optimal_policy
from frugalrl.envs.scalar import scalar_lqg_system
from frugalrl.errors import ConfigError, ParameterError, ShapeError
from frugalrl.evaluation.returns import evaluate_policy
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.base import Unit
from frugalrl.experiments.config import config_to_dict
from frugalrl.experiments.irl_common import (
    ci_text,
    find_crossover,
    fmt_samples,
    samples_to_reach,
    scalar_reinforce_objective,
    scalar_reinforce_optimum,
    solve_scalar_irl,
)
from frugalrl.experiments.irl_landscape import LandscapeConfig, claim_hits
from frugalrl.experiments.irl_mountaincar import (
    ClippedLinearPolicy,
    GoalActionReward,
    ImitationReward,
    MountainCarFeatures,
    search_expert,
)
from frugalrl.experiments.irl_pitch import reward_keys, shifted_expert_q, solve_pitch_irl
from frugalrl.experiments.irl_sample_efficiency import reach_ratios
from frugalrl.runner import run_unit_by_name

# -- samples to tolerance -------------------------------------------------------------------------


def test_samples_to_reach_bookkeeping() -> None:
    s = np.array([0, 100, 200, 300, 400, 500])
    target = -1.0
    # Inside from 200 on.
    assert samples_to_reach(s, [0, -0.5, -0.97, -1.02, -1.0, -0.99], target, 0.05) == 200
    # Enters at 100, leaves at 300, back for good at 400: the last entry counts.
    assert samples_to_reach(s, [0, -1.0, -1.0, -0.5, -1.0, -1.0], target, 0.05) == 400
    # Inside from the start.
    assert samples_to_reach(s, [-1.0] * 6, target, 0.05) == 0
    # Outside at the end: never (by the end of the budget).
    assert math.isinf(samples_to_reach(s, [-1.0] * 5 + [-0.5], target, 0.05))
    # The band is relative to |target| and inclusive.
    assert samples_to_reach(s[:2], [-3.0, -1.5], -2.0, 0.25) == 100


def test_samples_to_reach_bad_input() -> None:
    with pytest.raises(ShapeError, match="values has shape"):
        samples_to_reach([0, 1, 2], [1.0, 2.0], 1.0, 0.1)
    with pytest.raises(ParameterError, match="rel_tol"):
        samples_to_reach([0, 1], [1.0, 1.0], 1.0, 0.0)
    with pytest.raises(ParameterError, match="non-decreasing"):
        samples_to_reach([2, 1], [1.0, 1.0], 1.0, 0.1)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-3, 3, allow_nan=False), min_size=1, max_size=30),
    st.floats(0.01, 0.5),
)
def test_samples_to_reach_is_an_entry_into_a_final_run_of_inside_points(
    vals: list[float], tol: float
) -> None:
    s = np.arange(len(vals), dtype=float) * 10
    v = np.asarray(vals)
    r = samples_to_reach(s, v, 1.0, tol)
    inside = np.abs(v - 1.0) <= tol
    if math.isinf(r):
        assert not inside[-1]
    else:
        k = int(r // 10)
        assert inside[k:].all()
        assert k == 0 or not inside[k - 1]


# -- crossovers -----------------------------------------------------------------------------------


def test_find_crossover_on_synthetic_curves() -> None:
    x = np.arange(11, dtype=float)
    lead = np.full(11, 1.0)
    other = x / 5.0  # below 1 until x = 5, above after
    c = find_crossover(x, lead, other)
    assert c.kind == "crossover" and c.x == pytest.approx(5.0)
    assert c.lead_max_gap == pytest.approx(1.0)
    # Between grid points: linear interpolation.
    c2 = find_crossover(x, lead, (x - 0.5) / 4.5)
    assert c2.kind == "crossover" and c2.x == pytest.approx(5.0)
    # Overtakes, falls behind again, then overtakes for good: the last crossing counts.
    other3 = np.array([0, 2, 2, 0, 0, 2, 2, 2, 2, 2, 2], dtype=float)
    assert find_crossover(x, lead, other3).x == pytest.approx(4.5)
    assert find_crossover(x, lead, other3[::-1] * 0).kind == "never_overtakes"
    assert find_crossover(x, lead, lead + 1).kind == "never_behind"
    # Equal at the start (same initial policy) is not "behind".
    assert find_crossover(x, lead, np.where(x == 0, 1.0, 2.0)).kind == "never_behind"
    assert "overtakes" in c.describe("r1", "r0") and "5" in c.describe("r1", "r0")


def test_find_crossover_bad_input() -> None:
    with pytest.raises(ShapeError, match="same shape"):
        find_crossover([0, 1, 2], [1, 2], [1, 2, 3])
    with pytest.raises(ParameterError, match="strictly increasing"):
        find_crossover([0, 0, 1], [1, 2, 3], [1, 2, 3])


def test_reach_ratios_pairs_seeds() -> None:
    ratios, never = reach_ratios([200.0, math.inf, 300.0, 50.0], [100.0, 100.0, math.inf, 50.0])
    assert ratios == [2.0, 1.0]
    assert never == 1


def test_text_helpers() -> None:
    assert fmt_samples(12345.4) == "12 345"
    assert fmt_samples(math.inf) == "never"
    assert ci_text([]) == "n/a"
    assert ci_text([2.0]) == "2"
    assert "95 % bootstrap CI over 3 seeds" in ci_text([1.0, 2.0, 3.0])
    assert ci_text([1000.0, 3000.0], samples=True).startswith("2 000")


# -- the exact scalar REINFORCE objective ---------------------------------------------------------


def test_scalar_reinforce_objective_closed_form_and_monte_carlo(rng: np.random.Generator) -> None:
    # H = 1: E[-s² - a²] = -(1 + η²) m0 - σ².
    assert scalar_reinforce_objective(-0.5, horizon=1, gamma=0.9, policy_std=0.3) == pytest.approx(
        -(1 + 0.25) / 3 - 0.09
    )
    # Monte Carlo over s0 ~ U[-1, 1], a ~ N(ηs, σ²), s' = s + a, H = 4.
    eta, sig, g, H = -0.4, 0.3, 0.9, 4
    s = rng.uniform(-1, 1, 400_000)
    total = np.zeros_like(s)
    for t in range(H):
        a = eta * s + sig * rng.standard_normal(s.size)
        total += g**t * (-(s**2) - a**2)
        s = s + a
    exact = scalar_reinforce_objective(eta, horizon=H, gamma=g, policy_std=sig)
    assert float(np.mean(total)) == pytest.approx(exact, rel=5e-3)


def test_scalar_reinforce_optimum_tends_to_the_expert_gain() -> None:
    K, _ = optimal_policy(scalar_lqg_system(), 0.9)
    eta_e = -float(K[0, 0])
    assert scalar_reinforce_optimum(horizon=200, gamma=0.9, policy_std=0.0) == pytest.approx(
        eta_e, abs=1e-5
    )
    h2 = scalar_reinforce_optimum(horizon=2, gamma=0.9, policy_std=0.3)
    assert abs(h2 - eta_e) > 0.15  # short horizons bias REINFORCE on the real reward
    h10 = scalar_reinforce_optimum(horizon=10, gamma=0.9, policy_std=0.3)
    assert abs(h2 - eta_e) > abs(h10 - eta_e)
    # Stationarity: the derivative vanishes at the optimum.
    d = 1e-5
    f = [scalar_reinforce_objective(h2 + e, horizon=2, gamma=0.9, policy_std=0.3) for e in (-d, d)]
    assert abs(f[1] - f[0]) / (2 * d) < 1e-4


# -- the landscape --------------------------------------------------------------------------------


def test_claim_hits_counts_seeds() -> None:
    cfg = LandscapeConfig()
    argmin = np.zeros((3, len(cfg.goals), 2))
    argmin[0, -1] = (0.9, 1.0)  # hit
    argmin[1, -1] = (0.9, 0.9)  # θ₀ too small
    argmin[2, -1] = (0.86, 0.97)  # within both tolerances
    argmin[1, 0] = (0.02, 0.0)  # still a hit at x̄ = 0 (γ ≤ 0.05)
    argmin[2, 0] = (0.0, 0.1)  # θ₀ too large: r is not Q^{π^E}
    zero, real = claim_hits(cfg, argmin)
    assert zero.tolist() == [True, True, False]
    assert real.tolist() == [True, False, True]


def test_landscape_config_validation() -> None:
    with pytest.raises(ConfigError, match="unknown variants entry"):
        resolve_config(LandscapeConfig, overrides={"variants": "literal,nonsense"})
    with pytest.raises(ConfigError, match="verdict_variant"):
        resolve_config(LandscapeConfig, overrides={"variants": "exact_repr"})
    with pytest.raises(ConfigError, match=r"include 0\.0"):
        resolve_config(LandscapeConfig, overrides={"goals": "0.1,0.4"})
    with pytest.raises(ConfigError, match="claim_goal"):
        resolve_config(LandscapeConfig, overrides={"goals": "0,0.2"})


def test_landscape_unit_seed0_reproduces_the_documented_argmins() -> None:
    exp = get_experiment("irl-landscape")
    cfg = config_to_dict(resolve_config(exp.config_cls))
    for variant in ("literal", "exact_repr"):
        unit = Unit(key=f"variant={variant}/seed=0", seed=0, params={"variant": variant})
        res, _ = run_unit_by_name("irl-landscape", cfg, unit)
        a = np.asarray(res["argmin"])
        # docs/irl.md, data seed 0: (0, 0) at x̄ = 0 and (0.90, 1.00) at every x̄ ≥ 0.1.
        np.testing.assert_allclose(a[0, :2], [0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(a[1:, :2], [[0.9, 1.0]] * 4, atol=1e-9)
        assert a[0, 3] == pytest.approx(-0.5884, abs=1e-4)
        assert "grids" not in res  # only the first seed of a run stores the grids
        # BC on the same demonstrations is near the expert; the argmins' Riccati gains are the
        # expert's (the argmin (0.9, 1) is the true reward and discount).
        assert abs(res["bc_gain"] + 0.5884) < 0.05 * 0.5884
        np.testing.assert_allclose(res["irl_gain"], -0.5884, atol=2e-4)


def test_landscape_summary_has_the_bc_row_beside_the_irl_argmin() -> None:
    exp = get_experiment("irl-landscape")
    cfg = resolve_config(exp.config_cls, overrides={"n_gammas": 5, "n_theta0": 6})
    d = config_to_dict(cfg)
    results = {}
    for seed in (0, 1):
        unit = Unit(key=f"variant=literal/seed={seed}", seed=seed, params={"variant": "literal"})
        results[unit.key], _ = run_unit_by_name("irl-landscape", d, unit)
    cfg = resolve_config(
        exp.config_cls, overrides={"n_gammas": 5, "n_theta0": 6, "variants": "literal"}
    )
    out = exp.aggregate(cfg, results)
    header, rows = out.tables["gain_errors"]
    bc_rows = [r for r in rows if r[1].startswith("behavioural cloning")]
    assert len(bc_rows) == 1 and len(rows) == 1 + len(cfg.goals)
    assert bc_rows[0][header.index("n_seeds")] == 2
    lo, hi = bc_rows[0][header.index("ci_lo")], bc_rows[0][header.index("ci_hi")]
    assert 0.0 <= lo <= bc_rows[0][header.index("mean_rel_gain_error")] <= hi
    assert "behavioural cloning on the same demonstrations" in out.measured
    assert "95 % bootstrap CI over 2 seeds" in out.measured
    assert any(k.startswith("BC within ±5%") for k in out.key_numbers)


# -- the scalar REINFORCE experiments -------------------------------------------------------------


def test_sample_efficiency_units_are_deterministic_and_use_the_irl_solution() -> None:
    exp = get_experiment("irl-sample-efficiency")
    cfg = config_to_dict(
        resolve_config(
            exp.config_cls,
            overrides={"sample_budget": 600, "eval_horizon": 10, "n_eval_states": 5},
        )
    )
    unit = Unit(key="setting=irl/seed=3", seed=3, params={"setting": "irl"})
    a, _ = run_unit_by_name("irl-sample-efficiency", cfg, unit)
    b, _ = run_unit_by_name("irl-sample-efficiency", cfg, unit)
    np.testing.assert_array_equal(a["eta"], b["eta"])
    np.testing.assert_array_equal(a["eval_return"], b["eval_return"])
    assert a["gamma"] == 0.0 and np.allclose(a["theta"], [0.0, 1.0])
    assert a["limit"] == pytest.approx(-0.5884, abs=1e-4)  # greedy gain of Q^{π^E}
    assert a["samples"][-1] <= 600
    real = Unit(key="setting=real_H6/seed=3", seed=3, params={"setting": "real_H6"})
    r, _ = run_unit_by_name("irl-sample-efficiency", cfg, real)
    assert r["horizon"] == 6 and r["eval_return"][0] == pytest.approx(a["eval_return"][0])


def test_solve_scalar_irl_picks_the_q_feature_at_goal_zero(rng: np.random.Generator) -> None:
    res = solve_scalar_irl(rng, n_gammas=20, n_theta0=11)
    assert res.gamma == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(res.theta, [0.0, 1.0], atol=1e-6)
    with pytest.raises(ConfigError, match="unknown variant"):
        solve_scalar_irl(rng, variant="nope")


def test_scalar_config_validation() -> None:
    exp = get_experiment("irl-vs-real")
    with pytest.raises(ConfigError, match="irl_variant"):
        resolve_config(exp.config_cls, overrides={"irl_variant": "bad"})
    with pytest.raises(ConfigError, match="early_samples"):
        resolve_config(exp.config_cls, overrides={"early_samples": 10**9})
    exp3 = get_experiment("irl-sample-efficiency")
    with pytest.raises(ConfigError, match="twice"):
        resolve_config(exp3.config_cls, overrides={"real_horizons": "2,2"})


# -- pitch ----------------------------------------------------------------------------------------


def test_pitch_r1_is_the_q_function_of_the_shifted_expert(rng: np.random.Generator) -> None:
    q, k = shifted_expert_q(0.9)
    from frugalrl.envs.pitch import pitch_control_system

    K, _ = optimal_policy(pitch_control_system(), 0.9)
    assert float(k[0]) == pytest.approx(0.267, abs=1e-3)
    # The greedy action of Q_s̄ is the shifted expert u = -K s + k (same gain K).
    s = rng.uniform(-1, 1, size=(5, 3))
    grid = np.linspace(-3, 3, 6001)
    for row in s:
        vals = q(np.repeat(row[None], grid.size, axis=0), grid[:, None])
        assert grid[int(np.argmax(vals))] == pytest.approx(float(-K[0] @ row + k[0]), abs=2e-3)
    with pytest.raises(ConfigError, match="policies"):
        resolve_config(get_experiment("irl-pitch").config_cls, overrides={"policies": "affine"})


def test_pitch_r1_comes_from_the_solver_per_budget() -> None:
    """r₁(M) is the solver's (θ*, γ*) for budget M: converged, validated, deterministic."""
    cfg = get_experiment("irl-pitch").config_cls()
    assert reward_keys(cfg) == ["r0", "r1_M=2000", "r1_M=16000", "r1_M=100000"]
    a = solve_pitch_irl(cfg, 2_000.0, False, np.random.default_rng(0))
    b = solve_pitch_irl(cfg, 2_000.0, False, np.random.default_rng(0))
    assert a.converged and a.validation is not None and a.validation.method == "lqg_riccati"
    assert not a.flagged
    assert a.settings["problem"]["M"] == 2000.0 and a.settings["problem"]["distance"] == "w2"
    assert a.settings["problem"]["w2_cell_enumeration"]  # d_η = 3: exact W₂ inner solver
    np.testing.assert_array_equal(a.theta, b.theta)
    assert a.gamma == b.gamma
    for bad in ({"irl_budgets": "0"}, {"irl_budgets": "2000,2000"}, {"irl_preset": "x"}):
        with pytest.raises(ConfigError):
            resolve_config(get_experiment("irl-pitch").config_cls, overrides=bad)


# -- Mountain Car ---------------------------------------------------------------------------------


def test_mountaincar_rewards_and_features() -> None:
    obs = np.array([[-0.5, 0.0], [0.3, 0.07]])
    nxt = np.array([[-0.5, 0.001], [0.46, 0.01]])
    act = np.array([[0.5], [-1.0]])
    r0 = GoalActionReward(200.0)
    np.testing.assert_allclose(r0(obs, act, nxt), [-0.25, 200.0 - 1.0])
    np.testing.assert_allclose(r0(obs, act, nxt * [1, -1]), [-0.25, -1.0])  # v < 0: no goal
    x = MountainCarFeatures()(obs)
    np.testing.assert_allclose(x, [[-2 / 9, 0.0, 1.0], [2 / 3, 1.0, 1.0]])
    pol = ClippedLinearPolicy((0.0, 2.0, 0.2))
    np.testing.assert_allclose(pol(obs), [[0.2], [1.0]])  # clipped to [-1, 1]
    r1 = ImitationReward(pol)
    np.testing.assert_allclose(r1(obs, act, nxt), [-(0.3**2), -(2.0**2)])
    with pytest.raises(ShapeError, match="2 columns"):
        MountainCarFeatures()(np.zeros((2, 3)))


def test_mountaincar_expert_reaches_the_goal_and_search_ranks() -> None:
    env = gym.make("MountainCarContinuous-v0")
    cfg = get_experiment("irl-mountaincar").config_cls()
    for w, steps in ((cfg.expert_weights, 130), (cfg.perturbed_weights, 260)):
        stats = evaluate_policy(env, ClippedLinearPolicy(w), 3, seed=0)
        assert stats.terminated.all() and stats.lengths.max() < steps
    ranked = search_expert(
        velocity_gains=(0.2, 5.0), offsets=(0.0,), position_gains=(0.0,), n_episodes=2
    )
    assert [w for _, w in ranked] == [(0.0, 5.0, 0.0), (0.0, 0.2, 0.0)]
    assert ranked[0][0] > ranked[1][0]


def test_irl_vs_real_reports_behavioural_cloning_beside_irl(tmp_path: Path) -> None:
    from frugalrl.runner import run_experiment

    exp = get_experiment("irl-vs-real")
    cfg = resolve_config(
        exp.config_cls,
        preset=exp.quick,
        overrides={"sample_budget": 2_000, "irl_n_gammas": 5, "irl_n_theta0": 5},
    )
    summary = run_experiment(
        "irl-vs-real", cfg, tmp_path / "run", seeds=[0, 1], backend="serial", progress=False
    )
    bc = summary.outcome.results["envs"]["same"]["bc"]
    assert bc["n_runs"] == 2
    # 200 noisy demonstrations of u = -0.588 s: least squares recovers the gain.
    assert np.allclose(bc["eta"], -0.588, atol=0.05)
    assert "behavioural cloning" in summary.outcome.measured
    assert "same env: BC (0 samples) within tolerance" in summary.outcome.key_numbers


def test_irl_sample_efficiency_reports_behavioural_cloning(tmp_path: Path) -> None:
    from frugalrl.runner import run_experiment

    exp = get_experiment("irl-sample-efficiency")
    cfg = resolve_config(
        exp.config_cls,
        preset=exp.quick,
        overrides={"step_size_grid": False, "irl_n_gammas": 5, "irl_n_theta0": 5},
    )
    summary = run_experiment(
        "irl-sample-efficiency", cfg, tmp_path / "r", seeds=[0, 1], backend="serial", progress=False
    )
    assert "behavioural cloning" in summary.outcome.measured
    assert summary.outcome.key_numbers["BC (0 samples) within ±5 %"] == "2/2"
