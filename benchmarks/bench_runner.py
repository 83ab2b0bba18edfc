"""Runner overhead and parallel speed-up (issue: runner and reports).

Prints:
- overhead per unit of an empty unit (serial, local pool with 2 workers, Ray with 2 CPUs),
  from runs of many empty units (including storage of each unit and aggregation);
- wall time of the lqg-basics quick preset, serial vs ``--workers 2``.

Run: ``python benchmarks/bench_runner.py`` (add ``--no-ray`` to skip Ray).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.selftest import SelftestConfig
from frugalrl.runner import Backend, run_experiment


def _overhead(backend: Backend, n_units: int, workers: int) -> float:
    cfg = SelftestConfig(n_settings=n_units, empty=True)
    with tempfile.TemporaryDirectory() as tmp:
        # Warm-up run (imports, worker start-up), then the measured run on fresh output.
        run_experiment(
            "selftest",
            cfg,
            Path(tmp) / "warm",
            seeds=[0],
            backend=backend,
            workers=workers,
            progress=False,
        )
        start = time.perf_counter()
        run_experiment(
            "selftest",
            cfg,
            Path(tmp) / "run",
            seeds=[0],
            backend=backend,
            workers=workers,
            progress=False,
        )
        return (time.perf_counter() - start) / n_units


def _quick_wall(workers: int, backend: Backend, n_seeds: int) -> float:
    exp = get_experiment("lqg-basics")
    cfg = resolve_config(exp.config_cls, preset=exp.quick)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        run_experiment(
            "lqg-basics",
            cfg,
            Path(tmp),
            seeds=list(range(n_seeds)),
            backend=backend,
            workers=workers,
            progress=False,
        )
        return time.perf_counter() - start


def main() -> None:
    n = 400
    print(f"runner overhead per empty unit ({n} units, incl. atomic storage):")
    print(f"  serial            {1e3 * _overhead('serial', n, 1):7.2f} ms")
    print(f"  local, 2 workers  {1e3 * _overhead('local', n, 2):7.2f} ms")
    if "--no-ray" not in sys.argv:
        try:
            import ray
        except ImportError:
            print("  ray               (not installed)")
        else:
            try:
                print(f"  ray, 2 CPUs       {1e3 * _overhead('ray', n, 2):7.2f} ms")
            finally:
                ray.shutdown()
    for n_seeds in (4, 16):
        serial = _quick_wall(1, "serial", n_seeds)
        pool = _quick_wall(2, "local", n_seeds)
        print(f"lqg-basics quick preset, {n_seeds} seeds:")
        print(f"  serial            {serial:7.2f} s")
        print(f"  --workers 2       {pool:7.2f} s   (speed-up {serial / pool:.2f}x)")


if __name__ == "__main__":
    main()
