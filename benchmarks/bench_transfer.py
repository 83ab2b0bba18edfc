"""Benchmark of :mod:`frugalrl.transfer` (thesis §4.3, Table 4.2).

Times, on random normalized triplets of the thesis's sizes (Pendulum-like source 3+1+3 dims,
5 000 rows → Mountain-Car-like target 2+1+2 dims, 200 rows):

1. ``fit_gaan`` with the full Table 4.2 defaults, split by phase;
2. mapping throughput ``Mapping.to_target`` (triplets/s) on 10⁶ source triplets;
3. ``ModelEnv`` steps/s (one env) and ``ModelVecEnv`` steps/s (many envs, one forward pass).

Run: ``python benchmarks/bench_transfer.py`` (``--quick`` for a seconds-long smoke run,
``--json PATH`` to also write the figures).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from dataclasses import replace
from typing import Any

import numpy as np
import torch

from frugalrl._io import atomic_write_json
from frugalrl.data.types import Triplets
from frugalrl.transfer import GAANConfig, ModelEnv, ModelVecEnv, TrainSettings, fit_gaan

MC_LOW, MC_HIGH = np.array([-1.2, -0.07]), np.array([0.6, 0.07])


class BoundsMinMax:
    """Min-max normalization of Mountain Car states/actions to [-1, 1] from their bounds."""

    def __init__(self, low: np.ndarray, high: np.ndarray) -> None:
        self.low, self.high = low, high

    def transform(self, x: np.ndarray) -> np.ndarray:
        return 2 * (x - self.low) / (self.high - self.low) - 1

    def inverse_transform(self, x: np.ndarray) -> np.ndarray:
        return (x + 1) / 2 * (self.high - self.low) + self.low


def random_triplets(n: int, obs_dim: int, act_dim: int, rng: np.random.Generator) -> Triplets:
    return Triplets(
        rng.uniform(-1, 1, (n, obs_dim)),
        rng.uniform(-1, 1, (n, act_dim)),
        rng.uniform(-1, 1, (n, obs_dim)),
    )


def best_rate(work: int, run: Any, repeats: int = 3) -> float:
    """Items per second of the fastest of ``repeats`` runs (the machine is shared)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t0)
    return work / best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny config, seconds-long run")
    parser.add_argument("--json", help="also write the results to this JSON file")
    args = parser.parse_args()

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    n_source, n_target = (500, 50) if args.quick else (5000, 200)
    source = random_triplets(n_source, 3, 1, rng)
    target = random_triplets(n_target, 2, 1, rng)
    config = GAANConfig()
    if args.quick:
        small = TrainSettings(lr=0.00256, batch_size=237, epochs=2)
        config = replace(
            config,
            adversarial_iterations=2,
            autoencoder=small,
            discriminator_pretrain=small,
            discriminator_adversarial=small,
            transition=replace(config.transition, train=TrainSettings(0.001, 100, 2)),
        )
    results: dict[str, Any] = {
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "torch": torch.__version__,
            "torch_threads": config.torch_threads,
        },
        "sizes": {"source": n_source, "target": n_target},
    }

    t0 = time.perf_counter()
    result = fit_gaan(source, target, config, seed=0)
    total = time.perf_counter() - t0
    ae_steps = (
        config.adversarial_iterations
        * config.autoencoder.epochs
        * -(-n_source // config.autoencoder.batch_size)
    )
    seconds = result.history.seconds
    results["fit_gaan"] = {
        "seconds": total,
        "phases": seconds,
        "autoencoder_steps": ae_steps,
        "ms_per_autoencoder_step": 1e3 * seconds["autoencoder"] / max(ae_steps, 1),
    }
    print(f"fit_gaan ({n_source} source, {n_target} target, Table 4.2): {total:.1f} s")
    for phase, sec in sorted(seconds.items(), key=lambda kv: -kv[1]):
        print(f"  {phase:<14} {sec:7.1f} s  ({100 * sec / total:4.1f} %)")
    print(
        f"  autoencoder: {ae_steps} Adam steps, "
        f"{results['fit_gaan']['ms_per_autoencoder_step']:.2f} ms each"
    )

    mapping = result.mapping
    n_map = 100_000 if args.quick else 1_000_000
    big = random_triplets(n_map, 3, 1, rng)
    stacked = big.stacked()
    results["mapping_triplets_per_s"] = {}
    # Two threads can be 10-100x slower while another process is busy: time them on a slice.
    for threads, rows in ((1, n_map), (2, n_map // 10)):
        part, z = big[:rows], stacked[:rows]
        enc = best_rate(rows, lambda t=threads, z=z: mapping.encode(z, torch_threads=t))
        full = best_rate(rows, lambda t=threads, p=part: mapping.to_target(p, torch_threads=t))
        results["mapping_triplets_per_s"][f"{threads}_threads"] = {"encode": enc, "to_target": full}
        print(
            f"mapping, {threads} thread(s), {rows:,} rows: encode {enc:,.0f} /s, to_target "
            f"(incl. Triplets validation) {full:,.0f} /s"
        )

    obs_norm = BoundsMinMax(MC_LOW, MC_HIGH)
    act_norm = BoundsMinMax(np.array([-1.0]), np.array([1.0]))
    model = result.transition_model
    env = ModelEnv(model, obs_normalizer=obs_norm, act_normalizer=act_norm)
    actions = rng.uniform(-1, 1, (5000, 1)).astype(np.float32)

    def run_single() -> None:
        env.reset(seed=0)
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()

    single = best_rate(len(actions), run_single)
    results["model_env_steps_per_s"] = {"single": single}
    print(f"ModelEnv: {single:,.0f} steps/s")
    for n_envs in (16, 256):
        venv = ModelVecEnv(model, n_envs, obs_normalizer=obs_norm, act_normalizer=act_norm, seed=0)
        venv.reset()
        steps = 200
        acts = rng.uniform(-1, 1, (steps, n_envs, 1)).astype(np.float32)

        def run_vec(venv: ModelVecEnv = venv, acts: np.ndarray = acts) -> None:
            for a in acts:
                venv.step(a)

        rate = best_rate(steps * n_envs, run_vec)
        results["model_env_steps_per_s"][f"vec_{n_envs}"] = rate
        print(f"ModelVecEnv x{n_envs}: {rate:,.0f} env steps/s")

    if args.json:
        atomic_write_json(args.json, results)


if __name__ == "__main__":
    main()
