"""Benchmarks of sample-aware IRL (thesis §3.4, Fig 3.1) and the interpretation study (docs/irl.md).

Usage::

    python benchmarks/bench_irl.py                    # timings (targets: solve < 1 s, grid < 2 s,
                                                      # pitch W₂ solve ≤ 5 s and converged)
    python benchmarks/bench_irl.py --recovery         # validated recovery over 20 data seeds
    python benchmarks/bench_irl.py --goal04-seeds     # x̄ = 0.4 grid-refine solve, seeds 0-9,
                                                      # both presets: median and max time
    python benchmarks/bench_irl.py --interpretations  # Fig 3.1 argmins per interpretation choice
    python benchmarks/bench_irl.py --interpretations --seeds 50 --markdown

Timings (wall and CPU time of this process): (1) one scalar-LQG solve, outer loop (3.57) to
convergence from the default start and by grid-then-refine, for the thesis-literal preset and the
recover-expert default; (2) the pitch-control solve with the default W₂; (3) the Fig 3.1
landscape, 100 γ × 101 θ₀ × 5 goals, with the closed-form inner solver. The interpretation study
evaluates the Fig 3.1 grid for every variant of the ambiguous choices (SPEC §5) over several data
seeds and reports the argmin (γ*, θ₀*) per goal.
"""

from __future__ import annotations

import argparse
import functools
import math
import time
from typing import Any

import numpy as np

from frugalrl.irl import (
    IRLResult,
    potential_grid,
    scalar_lqg_irl_problem,
    solve_irl,
    solve_irl_grid_refine,
)

GOALS = (0.0, 0.1, 0.2, 0.3, 0.4)
GAMMAS = np.linspace(0.0, 0.99, 100)
THETA0 = np.linspace(0.0, 1.0, 101)

EXACT_REPR: dict[str, Any] = {"psi_linear": True, "psi_constant": True, "policy_offset": True}
LIT: dict[str, Any] = {"preset": "thesis-literal"}
VARIANTS: dict[str, dict[str, Any]] = {
    "default (sum, once, W2, std 0.05, ψ=[s²,a²,sa], π=ηs)": dict(LIT),
    "aggregate=mean": {**LIT, "aggregate": "mean"},
    "slack=per_state": {**LIT, "slack": "per_state"},
    "distance=w2_squared": {**LIT, "distance": "w2_squared"},
    "noise_is_variance": {**LIT, "noise_is_variance": True},
    "noise_is_variance + aggregate=mean": {**LIT, "noise_is_variance": True, "aggregate": "mean"},
    "psi_linear+psi_constant": {**LIT, "psi_linear": True, "psi_constant": True},
    "policy_offset (w2_squared)": {**LIT, "policy_offset": True, "distance": "w2_squared"},
    "q_feature_policy=expert": {**LIT, "q_feature_policy": "expert"},
    "N=40": {**LIT, "N": 40},
    "exact repr.: psi lin+const, offset (w2_squared)": {
        **LIT,
        **EXACT_REPR,
        "distance": "w2_squared",
    },
    "exact repr. + aggregate=mean (w2_squared)": {
        **LIT,
        **EXACT_REPR,
        "distance": "w2_squared",
        "aggregate": "mean",
    },
    "exact repr. + noise_is_variance (w2_squared)": {
        **LIT,
        **EXACT_REPR,
        "distance": "w2_squared",
        "noise_is_variance": True,
    },
}


def _timed(fn: Any) -> tuple[Any, float, float]:
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t, time.process_time() - c


def _describe(r: IRLResult) -> str:
    v = r.validation
    check = "—" if v is None else ("FLAGGED" if v.flagged else "ok")
    gain = "" if v is None or v.gain_error is None else f" gain err {100 * v.gain_error:.1f} %"
    return (
        f"γ*={r.gamma:.4f} θ*={np.round(r.theta, 4).tolist()} F*={r.value:.4g} "
        f"iters={r.n_iterations} converged={r.converged} validation={check}{gain}"
    )


def bench_solve(repeats: int = 3) -> None:
    """Outer loop to convergence on the scalar LQG (target: literal x̄ = 0.4 solve ≤ 1 s)."""
    for preset, goal, seed in (
        ("thesis-literal", 0.0, 0),
        ("thesis-literal", 0.4, 0),
        ("thesis-literal", 0.4, 1),
        ("recover-expert", 0.4, 0),
        ("recover-expert", 0.4, 1),
    ):
        p = scalar_lqg_irl_problem(goal, rng=np.random.default_rng(seed), preset=preset)  # type: ignore[arg-type]
        for name in ("solve_irl (default start)", "solve_irl_grid_refine"):
            solver = solve_irl if name.startswith("solve_irl ") else solve_irl_grid_refine
            best = (math.inf, math.inf)
            r: Any = None
            for _ in range(repeats):
                r, wall, cpu = _timed(functools.partial(solver, p))
                best = min(best, (wall, cpu))
            print(
                f"{preset:14s} x̄={goal:.1f} seed {seed} {name:26s} {best[0]:6.3f} s wall "
                f"{best[1]:6.3f} s CPU (best of {repeats})  {_describe(r)}",
                flush=True,
            )


def bench_goal04_seeds(seeds: int = 10) -> None:
    """``solve_irl_grid_refine`` at x̄ = 0.4 for data seeds 0..seeds-1, both presets (issue 9
    target: literal solve ≤ 1 s). A flagged literal result also runs the validation restarts,
    the slow case; wall and CPU time of one solve each."""
    for preset in ("thesis-literal", "recover-expert"):
        walls, cpus, flagged = [], [], 0
        for seed in range(seeds):
            p = scalar_lqg_irl_problem(0.4, rng=np.random.default_rng(seed), preset=preset)  # type: ignore[arg-type]
            r, wall, cpu = _timed(functools.partial(solve_irl_grid_refine, p))
            walls.append(wall)
            cpus.append(cpu)
            flagged += int(r.validation is not None and r.validation.flagged)
            print(f"  {preset:14s} seed {seed}: {wall:6.3f} s wall {cpu:6.3f} s CPU", _describe(r))
        print(
            f"{preset:14s} x̄=0.4 seeds 0-{seeds - 1}: wall median {np.median(walls):.3f} s, max "
            f"{max(walls):.3f} s; CPU median {np.median(cpus):.3f} s, max {max(cpus):.3f} s; "
            f"flagged {flagged}/{seeds}",
            flush=True,
        )


def _pitch_solve(system: Any, goal: Any, *, M: float, offset: bool) -> IRLResult:
    from frugalrl.irl import lqg_irl_problem

    prob = lqg_irl_problem(system, goal, rng=np.random.default_rng(0), M=M, policy_offset=offset)
    return solve_irl(prob)


def bench_pitch(repeats: int = 2) -> None:
    """Pitch-control solve (§3.4.3.2) with the default W₂ (target ≤ 5 s, converged).

    The inner maximum of W₂ over the ellipsoid is exact by cell enumeration for the linear
    learner (d_η = 3) and found by the sign-fixing ascent for the affine default (d_η = 4).
    """
    from frugalrl.envs import PITCH_SHIFTED_GOAL, cost_equivalent_goal, pitch_control_system

    system = pitch_control_system()
    goal = cost_equivalent_goal(system.A, system.B, system.Q, PITCH_SHIFTED_GOAL)
    for offset in (True, False):
        for M in (math.inf, 2000.0):
            best = (math.inf, math.inf)
            res: Any = None
            for _ in range(repeats):
                res, wall, cpu = _timed(
                    functools.partial(_pitch_solve, system, goal, M=M, offset=offset)
                )
                best = min(best, (wall, cpu))
            solver = "exact cells" if res.settings["problem"]["w2_cell_enumeration"] else "ascent"
            print(
                f"pitch W₂ recover-expert, learner {'η[s;1]' if offset else 'ηs   '} (d_η = "
                f"{4 if offset else 3}, {solver}), M={M:g}: build + solve_irl {best[0]:.3f} s wall "
                f"{best[1]:.3f} s CPU  {_describe(res)}",
                flush=True,
            )


def recovery(seeds: int) -> None:
    """Validated recovery at x̄ = 0.4 over data seeds: literal vs the recover-expert default."""
    for preset in ("thesis-literal", "recover-expert"):
        ok, errs, flagged_zero, t0 = 0, [], 0, time.perf_counter()
        for seed in range(seeds):
            p = scalar_lqg_irl_problem(0.4, rng=np.random.default_rng(seed), preset=preset)  # type: ignore[arg-type]
            r = solve_irl_grid_refine(p)
            v = r.validation
            assert v is not None and v.gain_error is not None
            errs.append(v.gain_error)
            ok += int(not v.flagged)
            flagged_zero += int(v.flagged and r.value < 1e-3)
        print(
            f"{preset:14s} x̄ = 0.4, {seeds} seeds: recovered (gain within 5 %) {ok}/{seeds}; "
            f"flagged with F* < 1e-3: {flagged_zero}; gain error median "
            f"{100 * np.median(errs):.1f} %, max {100 * np.max(errs):.1f} % "
            f"[{time.perf_counter() - t0:.1f} s]",
            flush=True,
        )


def bench_grid(repeats: int = 3) -> None:
    """Fig 3.1: 100 γ × 101 θ₀ × 5 goals with the closed-form inner solver (target < 2 s)."""
    problems = [
        scalar_lqg_irl_problem(g, rng=np.random.default_rng(0), preset="thesis-literal")
        for g in GOALS
    ]
    times = []
    grids = []
    for _ in range(repeats):
        t = time.perf_counter()
        grids = [potential_grid(p, GAMMAS, THETA0) for p in problems]
        times.append(time.perf_counter() - t)
    t = time.perf_counter()
    for g in GOALS:
        scalar_lqg_irl_problem(g, rng=np.random.default_rng(0), preset="thesis-literal")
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


def main() -> None:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interpretations", action="store_true", help="run the interpretation study")
    ap.add_argument("--seeds", type=int, default=20, help="data seeds of the study")
    ap.add_argument("--markdown", action="store_true", help="print the study as a markdown table")
    ap.add_argument("--recovery", action="store_true", help="validated recovery over the seeds")
    ap.add_argument(
        "--goal04-seeds", action="store_true", help="x̄ = 0.4 solve times over seeds 0-9"
    )
    args = ap.parse_args()
    if args.goal04_seeds:
        bench_goal04_seeds()
        return
    if args.recovery:
        recovery(args.seeds)
        return
    if args.interpretations:
        interpretations(args.seeds, args.markdown)
        return
    bench_solve()
    bench_goal04_seeds()
    bench_pitch()
    bench_grid()


if __name__ == "__main__":
    main()
