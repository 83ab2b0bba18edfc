"""Benchmark of :mod:`frugalrl.transfer` (thesis §4.3, Table 4.2).

Times, on random normalized triplets of the thesis's sizes (Pendulum-like source 3+1+3 dims,
5 000 rows → Mountain-Car-like target 2+1+2 dims, 200 rows), one torch thread:

1. ``fit_gaan`` with the full Table 4.2 defaults, split by phase (wall and process-CPU seconds),
   beside a FLOP-bound estimate: the matmul FLOPs of every autoencoder and discriminator step
   (forward and the backward passes Algorithm 3 needs) divided by this core's measured matmul
   throughput at the same shapes. ``--baseline`` also runs the previous implementation
   (:func:`frugalrl.transfer._reference.fit_gaan_reference`) in the same run, for the ratio;
2. mapping throughput ``Mapping.encode`` / ``Mapping.to_target`` (triplets/s) on 10⁶ source
   triplets;
3. ``ModelEnv`` steps/s (one env) and ``ModelVecEnv`` steps/s (many envs, one forward pass).

Run: ``python benchmarks/bench_transfer.py [--baseline]`` (``--quick`` for a seconds-long smoke
run, ``--json PATH`` to also write the figures). On a shared machine read the CPU seconds: the
wall clock also counts the time other processes held the core.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from frugalrl._io import atomic_write_json
from frugalrl.data.types import Triplets
from frugalrl.models import (
    BranchedMLP,
    ModelEnv,
    ModelVecEnv,
    TrainSettings,
    TransitionModel,
    TripletDims,
    fit_transition_model,
    mountain_car_task,
    pool,
    prediction_errors,
)
from frugalrl.transfer import Discriminator, GAANConfig, GAANResult, TripletAutoencoder, fit_gaan

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the test oracle lives in tests/
from tests.transfer.reference_gaan import fit_gaan_reference

MC_TASK = mountain_car_task()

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


def _linears(net: BranchedMLP) -> list[tuple[int, int, bool]]:
    """(in, out, is_first_layer_of_a_branch) of every linear layer of ``net``."""
    out = []
    for branch in net.branches:
        lins = [m for m in branch.modules() if isinstance(m, torch.nn.Linear)]
        out += [(m.in_features, m.out_features, i == 0) for i, m in enumerate(lins)]
    out += [
        (m.in_features, m.out_features, False)
        for m in net.trunk.modules()
        if isinstance(m, torch.nn.Linear)
    ]
    return out


def _pass_flops(net: BranchedMLP, rows: int, *, weights: bool, inputs: bool) -> float:
    """Matmul FLOPs (2 m k n each) of a forward pass and the backward pass that computes weight
    gradients (``weights``) and/or gradients with respect to the network's input (``inputs``;
    the first layers' input gradients are needed only then)."""
    total = 0.0
    for w_in, w_out, first in _linears(net):
        mm = 2.0 * rows * w_in * w_out
        total += mm  # forward
        total += mm if weights else 0.0  # ∂L/∂W = xᵀ g
        total += mm if (inputs or not first) else 0.0  # ∂L/∂x = g Wᵀ
    return total


def step_flops(config: GAANConfig, src: TripletDims, tgt: TripletDims) -> dict[str, float]:
    """FLOPs of one autoencoder step (4.34) and one adversarial discriminator step −(4.32) at
    the configured batch sizes, unpadded (the algorithm's count, not an implementation's)."""
    ae = TripletAutoencoder(src, tgt, network=config.network)
    model = TransitionModel(tgt.obs_dim, tgt.act_dim, network=config.network)
    disc = Discriminator(tgt, network=config.network)
    b = config.autoencoder.batch_size
    ae_step = (
        _pass_flops(ae.encoder, b, weights=True, inputs=False)
        + _pass_flops(ae.decoder, b, weights=True, inputs=True)
        + _pass_flops(model.net, b, weights=False, inputs=True)
        + _pass_flops(disc.net, b, weights=False, inputs=True)
    )
    d_step = _pass_flops(
        disc.net, config.discriminator_adversarial.batch_size, weights=True, inputs=False
    )
    return {"autoencoder_step": ae_step, "discriminator_step": d_step}


def matmul_throughput(config: GAANConfig, src: TripletDims, tgt: TripletDims) -> float:
    """This core's float32 matmul FLOP/s on the forward shapes of one autoencoder step (best of
    several repetitions of all of them)."""
    ae = TripletAutoencoder(src, tgt, network=config.network)
    model = TransitionModel(tgt.obs_dim, tgt.act_dim, network=config.network)
    disc = Discriminator(tgt, network=config.network)
    b = config.autoencoder.batch_size
    shapes = [s for n in (ae.encoder, ae.decoder, model.net, disc.net) for s in _linears(n)]
    mats = [(torch.randn(b, i), torch.randn(i, o)) for i, o, _ in shapes]
    flops = sum(2.0 * b * i * o for i, o, _ in shapes)
    best = float("inf")
    for _ in range(30):
        t0 = time.process_time()
        for _ in range(20):
            for x, w in mats:
                torch.mm(x, w)
        best = min(best, (time.process_time() - t0) / 20)
    return flops / best


def timed_fit(
    fit: Any, source: Triplets, target: Triplets, config: GAANConfig
) -> tuple[GAANResult, float, float]:
    """(result, wall seconds, process CPU seconds) of one fit."""
    t0, c0 = time.perf_counter(), time.process_time()
    result = fit(source, target, config, seed=0)
    return result, time.perf_counter() - t0, time.process_time() - c0


def report_fit(
    name: str, result: GAANResult, wall: float, cpu: float, steps: dict[str, int]
) -> dict[str, Any]:
    h = result.history
    print(f"{name}: {wall:.1f} s wall, {cpu:.1f} s CPU")
    for phase, sec in sorted(h.seconds.items(), key=lambda kv: -kv[1]):
        c = h.cpu_seconds.get(phase, float("nan"))
        print(f"  {phase:<14} {sec:7.1f} s wall  {c:7.1f} s CPU  ({100 * c / cpu:4.1f} % of CPU)")
    per_ae = h.cpu_seconds["autoencoder"] / max(steps["autoencoder"], 1)
    print(f"  autoencoder: {steps['autoencoder']} Adam steps, {1e3 * per_ae:.2f} ms CPU each")
    return {
        "seconds": wall,
        "cpu_seconds": cpu,
        "phases": dict(h.seconds),
        "cpu_phases": dict(h.cpu_seconds),
        "ms_per_autoencoder_step": 1e3 * per_ae,
    }


def linear_domains(n_source: int, n_target: int, n_test: int, rng: np.random.Generator) -> Any:
    """Target ``s' = A s + B a`` on U[-1, 1]², source a linear change of variables of it (the
    test suite's domains, tests/transfer/conftest.py): (source, target, test) triplets."""
    a_mat = np.array([[0.9, 0.2], [-0.1, 0.8]])
    b_mat = np.array([[0.1], [0.3]])
    p_mat = np.array([[0.6, -0.5], [0.4, 0.7]])

    def target(n: int) -> Triplets:
        s, a = rng.uniform(-1, 1, (n, 2)), rng.uniform(-1, 1, (n, 1))
        return Triplets(s, a, s @ a_mat.T + a @ b_mat.T)

    src = target(n_source)
    source = Triplets(src.obs @ p_mat.T, -0.8 * src.acts, src.next_obs @ p_mat.T)
    return source, target(n_target), target(n_test)


def convergence(quick: bool, n_source: int | None = None) -> dict[str, Any]:
    """Fixed 20 iterations (Table 4.2) vs the validation-split criterion: CPU seconds,
    iterations, and the median (4.30) error on held-out target triplets of ``T̂`` trained on the
    target rows pooled with the mapped source rows."""
    rng = np.random.default_rng(7)
    n_s, n_t = (500, 50) if quick else (5000, 200)
    n_s = n_s if n_source is None else n_source
    source, target, test = linear_domains(n_s, n_t, 2000, rng)
    base = GAANConfig()
    if quick:
        small = TrainSettings(lr=0.00256, batch_size=237, epochs=2)
        base = replace(base, adversarial_iterations=3, autoencoder=small)
    out: dict[str, Any] = {}
    t_only, _ = fit_transition_model(target, base.transition, seed=1)
    out["target_only_median_error"] = float(np.median(prediction_errors(t_only, test)))
    print(f"convergence ({n_s} source, {n_t} target, linear domains; 2000 test triplets):")
    print(f"  target only: median error {out['target_only_median_error']:.3g}")
    for name, cfg in (
        ("fixed", base),
        ("validation", replace(base, validation_fraction=0.2)),
    ):
        res, wall, cpu = timed_fit(fit_gaan, source, target, cfg)
        mapped = res.mapping.to_target(source)
        model, _ = fit_transition_model(pool(target, mapped), base.transition, seed=1)
        err = float(np.median(prediction_errors(model, test)))
        h = res.history
        out[name] = {
            "iterations": h.iterations,
            "best_iteration": h.best_iteration,
            "converged": h.converged,
            "cpu_seconds": cpu,
            "wall_seconds": wall,
            "median_error": err,
            "validation_objective": h.validation_objective[:, 0].tolist(),
        }
        print(
            f"  {name:<10} {h.iterations:2d} iterations (best {h.best_iteration}), "
            f"{cpu:6.1f} s CPU, {wall:6.1f} s wall, T̂ on target + mapped: median error {err:.3g}"
        )
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny config, seconds-long run")
    parser.add_argument("--json", help="also write the results to this JSON file")
    parser.add_argument(
        "--baseline",
        action="store_true",
        help="also run the reference implementation of fit_gaan, for the speed-up",
    )
    parser.add_argument(
        "--iterations",
        type=int,
        default=None,
        help="adversarial iterations (default: Table 4.2's 20); fewer for a shorter comparison",
    )
    parser.add_argument(
        "--source-rows",
        type=int,
        default=None,
        help="source triplets of the --convergence comparison (default 5 000)",
    )
    parser.add_argument(
        "--convergence",
        action="store_true",
        help="only compare the fixed 20 iterations with the validation-split criterion",
    )
    args = parser.parse_args()

    torch.set_num_threads(1)
    if args.convergence:
        figures = convergence(args.quick, args.source_rows)
        if args.json:
            atomic_write_json(args.json, figures)
        return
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
    if args.iterations is not None:
        config = replace(config, adversarial_iterations=args.iterations)
    results: dict[str, Any] = {
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "torch": torch.__version__,
            "torch_threads": config.torch_threads,
        },
        "sizes": {"source": n_source, "target": n_target},
    }

    src_dims, tgt_dims = TripletDims.of(source), TripletDims.of(target)
    n_iter = config.adversarial_iterations
    steps = {
        "autoencoder": n_iter
        * config.autoencoder.epochs
        * -(-n_source // config.autoencoder.batch_size),
        "discriminator": n_iter
        * config.discriminator_adversarial.epochs
        * -(-(n_source + n_target) // config.discriminator_adversarial.batch_size),
    }
    flops = step_flops(config, src_dims, tgt_dims)
    rate = matmul_throughput(config, src_dims, tgt_dims)
    bound = {k: steps[k] * flops[f"{k}_step"] / rate for k in steps}
    print(
        f"matmul throughput at the autoencoder step's shapes: {rate / 1e9:.1f} GFLOP/s; "
        f"one autoencoder step = {flops['autoencoder_step'] / 1e6:.1f} MFLOP "
        f"(bound {1e3 * flops['autoencoder_step'] / rate:.2f} ms), one discriminator step = "
        f"{flops['discriminator_step'] / 1e6:.1f} MFLOP"
    )
    print(
        f"FLOP bound of the adversarial loop: autoencoder {bound['autoencoder']:.1f} s + "
        f"discriminator {bound['discriminator']:.1f} s = {sum(bound.values()):.1f} s"
    )
    results["flops"] = {
        "per_step": flops,
        "matmul_flop_per_s": rate,
        "bound_seconds": bound,
        "steps": steps,
    }

    # torch.optim imports torch._dynamo on first use (seconds, once per process): not the fit's
    torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))])
    result, wall, cpu = timed_fit(fit_gaan, source, target, config)
    label = f"fit_gaan ({n_source} source, {n_target} target, Table 4.2, {n_iter} iterations)"
    results["fit_gaan"] = report_fit(label, result, wall, cpu, steps)
    per_ae = results["fit_gaan"]["ms_per_autoencoder_step"] / 1e3
    print(f"  autoencoder step / FLOP bound: {per_ae / (flops['autoencoder_step'] / rate):.2f}")
    if args.baseline:
        ref, ref_wall, ref_cpu = timed_fit(fit_gaan_reference, source, target, config)
        results["reference"] = report_fit("reference implementation", ref, ref_wall, ref_cpu, steps)
        results["speedup_cpu"] = ref_cpu / cpu
        print(f"speed-up, reference / fast: {ref_cpu / cpu:.2f}x CPU, {ref_wall / wall:.2f}x wall")
        za = result.mapping.to_target(source).stacked()
        zb = ref.mapping.to_target(source).stacked()
        results["max_abs_mapping_difference"] = float(np.max(np.abs(za - zb)))
        print(f"  largest |fast − reference| of the mapped triplets: {np.max(np.abs(za - zb)):.2e}")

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
    env = ModelEnv(model, obs_normalizer=obs_norm, act_normalizer=act_norm, task=MC_TASK)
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
        venv = ModelVecEnv(
            model, n_envs, obs_normalizer=obs_norm, act_normalizer=act_norm, seed=0, task=MC_TASK
        )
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
