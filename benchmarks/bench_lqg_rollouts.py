"""Throughput of the LQG simulators (thesis Appendix A.1; §3.4.3.1 scalar, §3.4.3.2 pitch control).

Times :class:`frugalrl.envs.BatchedLQG` on many rollouts at once under the discounted optimal
linear policy ``u = -K x`` (γ = 0.9) plus Gaussian exploration noise, for the scalar LQG and for
pitch control, and the single-environment :class:`frugalrl.envs.LQGEnv` step loop. A "sample" is
one transition ``(x, u, r, x')``: rollouts × steps. Includes the policy evaluation and the
exploration noise; reports the best of a few repeats, on one core.

Run:  python benchmarks/bench_lqg_rollouts.py [--repeats 3]
Target: >= 1e6 samples/s for the scalar LQG with BatchedLQG.
"""

from __future__ import annotations

import os

# One core: must be set before numpy (and its BLAS) is imported.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from frugalrl.envs import (  # noqa: E402
    BatchedLQG,
    LQGEnv,
    LQGSystem,
    optimal_gain,
    pitch_control_system,
    scalar_lqg_system,
)

TARGET_SCALAR = 1e6


def bench_batched(
    system: LQGSystem, n_rollouts: int, steps: int, repeats: int, seed: int = 0
) -> float:
    """Best samples/s of ``n_rollouts`` × ``steps`` transitions with a linear policy."""
    K = optimal_gain(system, 0.9)
    sim = BatchedLQG(system)
    best = float("inf")
    for r in range(repeats):
        rng = np.random.default_rng(seed + r)
        t0 = time.perf_counter()
        x = sim.reset(n_rollouts, rng)
        ret = np.zeros(n_rollouts)
        for _ in range(steps):
            u = -x @ K.T + 0.1 * rng.standard_normal((n_rollouts, system.action_dim))
            x, rew = sim.step(x, u, rng)
            ret += rew
        best = min(best, time.perf_counter() - t0)
    return n_rollouts * steps / best


def bench_env(system: LQGSystem, steps: int, repeats: int, seed: int = 0) -> float:
    """Best steps/s of one :class:`LQGEnv` under the same policy (resets included)."""
    K = optimal_gain(system, 0.9)
    env = LQGEnv(system=system, horizon=100)
    best = float("inf")
    for r in range(repeats):
        rng = np.random.default_rng(seed + r)
        t0 = time.perf_counter()
        obs, _ = env.reset(seed=seed + r)
        for _ in range(steps):
            u = -K @ obs + 0.1 * rng.standard_normal(system.action_dim)
            obs, _, terminated, truncated, _ = env.step(u)
            if terminated or truncated:
                obs, _ = env.reset()
        best = min(best, time.perf_counter() - t0)
    return steps / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per case (best kept)")
    parser.add_argument("--rollouts", type=int, default=10_000, help="parallel rollouts")
    parser.add_argument("--steps", type=int, default=100, help="steps per rollout")
    parser.add_argument("--env-steps", type=int, default=20_000, help="LQGEnv steps")
    args = parser.parse_args()
    print(f"numpy {np.__version__}")
    scalar = scalar_lqg_system(noise=0.01)
    pitch = pitch_control_system(noise=0.01)
    print(f"{'case':<34} {'samples/s':>12}")
    for name, system in (("scalar LQG", scalar), ("pitch control", pitch)):
        rate = bench_batched(system, args.rollouts, args.steps, args.repeats)
        flag = ""
        if system is scalar:
            flag = "  (target 1e6: " + ("met)" if rate >= TARGET_SCALAR else "MISSED)")
        label = f"BatchedLQG {name} {args.rollouts}x{args.steps}"
        print(f"{label:<34} {rate:>12.3e}{flag}")
    for name, system in (("scalar LQG", scalar), ("pitch control", pitch)):
        rate = bench_env(system, args.env_steps, args.repeats)
        print(f"{'LQGEnv ' + name + ' (1 env)':<34} {rate:>12.3e}")


if __name__ == "__main__":
    main()
