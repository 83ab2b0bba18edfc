"""Throughput of LSTDQ (thesis eqs. 2.32-2.34): transitions per second of factorize + solve.

Times :func:`frugalrl.rl.lstdq.lstdq_factorize` followed by ``.solve(rewards)`` on precomputed
features (the feature map itself is not timed), for feature dimensions d = 3 (scalar LQG,
``[s², a², sa]``) and d = 21 (quadratic features of a 5-column ``[s; a]`` with linear and constant
terms, e.g. 3-D state and 2-D action), and n = 1e5 and 1e6 transitions. Reports the best of a
few repeats, on one core.

Run:  python benchmarks/bench_lstdq.py [--repeats 5]
Target: >= 1e7 transitions/s for d = 3.
"""

from __future__ import annotations

import os

# One core: must be set before numpy (and its BLAS) is imported.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from frugalrl.rl.lstdq import lstdq_factorize  # noqa: E402

TARGET_D3 = 1e7


def _blas_info() -> str:
    try:
        import threadpoolctl
    except ImportError:
        return "threadpoolctl not installed; BLAS threads forced to 1 through environment variables"
    pools = threadpoolctl.threadpool_info()
    return "; ".join(
        f"{p.get('internal_api')} {p.get('version')} threads={p.get('num_threads')}" for p in pools
    )


def bench(n: int, d: int, repeats: int, rng: np.random.Generator) -> float:
    """Best wall time (s) of factorize + solve over ``repeats`` runs."""
    psi = rng.standard_normal((n, d))
    psi_next = 0.5 * rng.standard_normal((n, d))
    rewards = rng.standard_normal(n)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fac = lstdq_factorize(psi, psi_next, 0.9)
        fac.solve(rewards)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per case (best kept)")
    args = parser.parse_args()
    print(f"numpy {np.__version__}; {_blas_info()}")
    rng = np.random.default_rng(0)
    print(f"{'d':>3} {'n':>9} {'best s':>9} {'transitions/s':>14}")
    for d in (3, 21):
        for n in (100_000, 1_000_000):
            t = bench(n, d, args.repeats, rng)
            rate = n / t
            flag = ""
            if d == 3:
                flag = "  (target 1e7: " + ("met)" if rate >= TARGET_D3 else "MISSED)")
            print(f"{d:>3} {n:>9} {t:>9.4f} {rate:>14.3e}{flag}")


if __name__ == "__main__":
    main()
