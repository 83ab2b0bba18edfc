"""Benchmarks of sample-aware IRL (thesis §3.4, Fig 3.1) and the interpretation study (docs/irl.md).

Usage::

    python benchmarks/bench_irl.py                    # timings (targets: solve < 1 s, grid < 2 s)
    python benchmarks/bench_irl.py --interpretations  # Fig 3.1 argmins per interpretation choice
    python benchmarks/bench_irl.py --interpretations --seeds 50 --markdown

Timings: (1) one scalar-LQG solve, outer loop (3.57) to convergence from the default start and
by grid-then-refine; (2) the Fig 3.1 landscape, 100 γ × 101 θ₀ × 5 goals, with the closed-form
inner solver. The interpretation study evaluates the Fig 3.1 grid for every variant of the
ambiguous choices (SPEC §5) over several data seeds and reports the argmin (γ*, θ₀*) per goal.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

import numpy as np

from frugalrl.irl import potential_grid, scalar_lqg_irl_problem, solve_irl, solve_irl_grid_refine

GOALS = (0.0, 0.1, 0.2, 0.3, 0.4)
GAMMAS = np.linspace(0.0, 0.99, 100)
THETA0 = np.linspace(0.0, 1.0, 101)

EXACT_REPR: dict[str, Any] = {"psi_linear": True, "psi_constant": True, "policy_offset": True}
VARIANTS: dict[str, dict[str, Any]] = {
    "default (sum, once, W2, std 0.05, ψ=[s²,a²,sa], π=ηs)": {},
    "aggregate=mean": {"aggregate": "mean"},
    "slack=per_state": {"slack": "per_state"},
    "distance=w2_squared": {"distance": "w2_squared"},
    "noise_is_variance": {"noise_is_variance": True},
    "noise_is_variance + aggregate=mean": {"noise_is_variance": True, "aggregate": "mean"},
    "psi_linear+psi_constant": {"psi_linear": True, "psi_constant": True},
    "policy_offset (w2_squared)": {"policy_offset": True, "distance": "w2_squared"},
    "q_feature_policy=expert": {"q_feature_policy": "expert"},
    "N=40": {"N": 40},
    "exact repr.: psi lin+const, offset (w2_squared)": {**EXACT_REPR, "distance": "w2_squared"},
    "exact repr. + aggregate=mean (w2_squared)": {
        **EXACT_REPR,
        "distance": "w2_squared",
        "aggregate": "mean",
    },
    "exact repr. + noise_is_variance (w2_squared)": {
        **EXACT_REPR,
        "distance": "w2_squared",
        "noise_is_variance": True,
    },
}


def bench_solve(repeats: int = 3) -> None:
    """Outer loop to convergence on the scalar LQG (target < 1 s)."""
    for goal in (0.0, 0.4):
        p = scalar_lqg_irl_problem(goal, rng=np.random.default_rng(0))
        for name in ("solve_irl (default start)", "solve_irl_grid_refine"):
            times = []
            for _ in range(repeats):
                t = time.perf_counter()
                r = solve_irl(p) if name.startswith("solve_irl ") else solve_irl_grid_refine(p)
                times.append(time.perf_counter() - t)
            print(
                f"x̄={goal:.1f} {name:26s} {min(times):6.3f} s (best of {repeats})  "
                f"γ*={r.gamma:.4f} θ*={np.round(r.theta, 4).tolist()} η*={r.eta[0]:+.4f} "
                f"F*={r.value:.4g} iters={r.n_iterations} converged={r.converged}"
            )


def bench_grid(repeats: int = 3) -> None:
    """Fig 3.1: 100 γ × 101 θ₀ × 5 goals with the closed-form inner solver (target < 2 s)."""
    problems = [scalar_lqg_irl_problem(g, rng=np.random.default_rng(0)) for g in GOALS]
    times = []
    grids = []
    for _ in range(repeats):
        t = time.perf_counter()
        grids = [potential_grid(p, GAMMAS, THETA0) for p in problems]
        times.append(time.perf_counter() - t)
    t = time.perf_counter()
    for g in GOALS:
        scalar_lqg_irl_problem(g, rng=np.random.default_rng(0))
    t_build = time.perf_counter() - t
    print(
        f"Fig 3.1 grid 100 γ × 101 θ₀ × 5 goals: {min(times):.3f} s (best of {repeats}; "
        f"first {times[0]:.3f} s) + {t_build:.3f} s to build the 5 problems"
    )
    for goal, grid in zip(GOALS, grids, strict=True):
        gamma, theta, value = grid.best()
        i, j = grid.argmin()
        print(
            f"  x̄={goal:.1f}: argmin γ*={gamma:.2f} θ₀*={theta[0]:.2f} F*={value:.4g} "
            f"η*={grid.etas[i, j, 0]:+.4f}"
        )


def interpretations(seeds: int, markdown: bool) -> None:
    """Fig 3.1 grid argmins for every interpretation variant over ``seeds`` data seeds."""
    if markdown:
        print(
            "| variant | argmins (γ*, θ₀*) at x̄ = 0, 0.1, 0.2, 0.3, 0.4, seed 0 "
            "| median over seeds | x̄=0 → (0, 0) | x̄=0.4 → (γ^E, r^E) |"
        )
        print("|---|---|---|---|---|")
    for name, kw in VARIANTS.items():
        t = time.perf_counter()
        res = np.zeros((seeds, len(GOALS), 2))
        for seed in range(seeds):
            for k, goal in enumerate(GOALS):
                p = scalar_lqg_irl_problem(goal, rng=np.random.default_rng(seed), **kw)
                gamma, theta, _ = potential_grid(p, GAMMAS, THETA0).best()
                res[seed, k] = gamma, theta[0]
        zero = float(np.mean((res[:, 0, 0] == 0.0) & (res[:, 0, 1] == 0.0)))
        real = float(
            np.mean((np.abs(res[:, -1, 0] - 0.9) <= 0.05 + 1e-9) & (res[:, -1, 1] >= 0.95 - 1e-9))
        )
        s0 = " ".join(f"({res[0, k, 0]:.2f}, {res[0, k, 1]:.2f})" for k in range(len(GOALS)))
        med = " ".join(
            f"({np.median(res[:, k, 0]):.2f}, {np.median(res[:, k, 1]):.2f})"
            for k in range(len(GOALS))
        )
        if markdown:
            print(f"| {name} | {s0} | {med} | {zero:.0%} | {real:.0%} |", flush=True)
        else:
            print(
                f"{name}\n  seed 0: {s0}\n  median: {med}\n  x̄=0→(0,0) in {zero:.0%} of "
                f"seeds, x̄=0.4→(γ^E±0.05, θ₀≥0.95) in {real:.0%} "
                f"[{time.perf_counter() - t:.1f} s]",
                flush=True,
            )


def bench_pitch() -> None:
    """Pitch-control solve (§3.4.3.2, target < 30 s) on the closed-form fast path (W₂²).

    With the default W₂ the 3-D learner parameter goes through the general SLSQP solver inside
    every potential evaluation; that solve did not finish within 300 s here, so it is not run.
    """
    from frugalrl.envs import PITCH_SHIFTED_GOAL, cost_equivalent_goal, pitch_control_system
    from frugalrl.irl import lqg_irl_problem

    system = pitch_control_system()
    goal = cost_equivalent_goal(system.A, system.B, system.Q, PITCH_SHIFTED_GOAL)
    for M in (math.inf, 1000.0):
        prob = lqg_irl_problem(
            system, goal, rng=np.random.default_rng(0), distance="w2_squared", M=M
        )
        t = time.perf_counter()
        res = solve_irl(prob)
        dt = time.perf_counter() - t
        print(
            f"pitch control (W2², M={M}) solve_irl {dt:.3f} s  γ*={res.gamma:.3f} "
            f"θ*={np.round(res.theta, 3).tolist()} F*={res.value:.3g}"
        )


def main() -> None:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interpretations", action="store_true", help="run the interpretation study")
    ap.add_argument("--seeds", type=int, default=20, help="data seeds of the study")
    ap.add_argument("--markdown", action="store_true", help="print the study as a markdown table")
    args = ap.parse_args()
    if args.interpretations:
        interpretations(args.seeds, args.markdown)
        return
    bench_solve()
    bench_grid()
    bench_pitch()


if __name__ == "__main__":
    main()
