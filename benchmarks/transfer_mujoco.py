"""Transfer where the budget bites, on a MuJoCo system (issue 17's higher-dimensional pair;
indicative): InvertedPendulum-v5 with changed physics as the target, the standard one as source.

    pip install -e ".[mujoco]"
    python benchmarks/transfer_mujoco.py [--pole-mass 3] [--gravity 1] [--sizes 20,50,100,200]
        [--seeds 3] [--out FILE]

The system: Gymnasium's InvertedPendulum-v5 (MuJoCo; observation ``[x, θ, ẋ, θ̇]``, one force in
[−3, 3], an episode ends when ``|θ| > 0.2``). The target multiplies the pole's mass by
``--pole-mass`` and gravity by ``--gravity`` (``env.unwrapped.model``; the env id takes no such
arguments, so the changed simulator is built by :func:`make_env`, the factory).

- Source: 10 000 rows of the standard system from states uniform over :data:`BOX` × uniform
  forces (its simulator set to each state, one step).
- Target: L rows of random exploration in the changed system (episodes from its own reset,
  uniform forces, ended by the env's termination).
- Tests: 20 000 rows uniform over :data:`BOX` × uniform forces, the next state from the target
  simulator (``box``), and 2 000 further random-exploration rows of the target (``explore``).
- Models: persistence, linear least squares and a Δs MLP on the L rows (target only), the
  source Δs MLP alone, pooling (one Δs MLP on source + target rows), the source Δs MLP corrected
  by the L rows (linear and MLP residual, :func:`frugalrl.transfer.fit_source_correction`) and
  fine-tuned on them (:func:`frugalrl.transfer.fit_finetuned`), and a ceiling: a Δs MLP on
  10 000 box rows of the target.

Printed: one JSON line per (seed, L, model) with the median Euclidean one-step error on each
test set, in observation units; ``--out`` appends them to a file.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from frugalrl.data.collect import random_exploration_triplets
from frugalrl.data.types import Triplets
from frugalrl.experiments.transfer_physics_shift import median_error
from frugalrl.models import PersistencePredictor, PredictorSpec, fit_linear_model, fit_predictor
from frugalrl.transfer import fit_finetuned, fit_pooled, fit_source_correction

ENV_ID = "InvertedPendulum-v5"
BOX = np.array([[-1.0, 1.0], [-0.2, 0.2], [-2.0, 2.0], [-4.0, 4.0]])
"""Bounds of ``[x, θ, ẋ, θ̇]`` for the source rows and the box test (θ within the env's own
termination angle)."""


def make_env(pole_mass: float = 1.0, gravity: float = 1.0) -> gym.Env[Any, Any]:
    """InvertedPendulum-v5 with the pole's mass and gravity scaled (1, 1: the standard one)."""
    env = gym.make(ENV_ID)
    model = env.unwrapped.model  # type: ignore[attr-defined]
    pole = model.body("pole").id
    model.body_mass[pole] *= pole_mass
    model.opt.gravity[:] = model.opt.gravity * gravity
    return env


def box_rows(
    env: gym.Env[Any, Any],
    n: int,
    rng: np.random.Generator,
    low: np.ndarray | None = None,
    high: np.ndarray | None = None,
) -> Triplets:
    """``n`` rows from states uniform over :data:`BOX` (or ``[low, high]``) × uniform forces, one
    simulator step each (a loop over rows: the MuJoCo state is set per row)."""
    inner: Any = env.unwrapped
    env.reset(seed=int(rng.integers(2**31 - 1)))
    low = BOX[:, 0] if low is None else low
    high = BOX[:, 1] if high is None else high
    obs = rng.uniform(low, high, size=(n, 4))
    acts = rng.uniform(-3.0, 3.0, size=(n, 1))
    nxt = np.empty_like(obs)
    for i in range(n):
        inner.set_state(obs[i, :2], obs[i, 2:])
        nxt[i] = inner.step(acts[i].astype(np.float32))[0]
    return Triplets(obs, acts, nxt)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pole-mass", type=float, default=3.0)
    p.add_argument("--gravity", type=float, default=1.0)
    p.add_argument("--sizes", default="20,50,100,200")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--out", default=None)
    a = p.parse_args()
    torch.set_num_threads(1)
    target_name = f"{ENV_ID} pole mass x{a.pole_mass:g}, gravity x{a.gravity:g}"
    delta = PredictorSpec("mlp_delta")
    for seed in range(a.seeds):
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        source = box_rows(make_env(), 10_000, rng)
        target_env = make_env(a.pole_mass, a.gravity)
        tests = {
            "box": box_rows(target_env, 20_000, rng),
            "explore": random_exploration_triplets(
                target_env, 2_000, rng=np.random.default_rng(10_000 + seed)
            ),
        }
        f_source = fit_predictor(delta, source, seed=seed)
        ceiling = fit_predictor(delta, box_rows(target_env, 10_000, rng), seed=seed)
        for size in (int(x) for x in a.sizes.split(",")):
            rows = random_exploration_triplets(
                target_env, size, rng=np.random.default_rng(seed * 1000 + size)
            )
            models = {
                "persistence": PersistencePredictor(),
                "linear LS (target)": fit_linear_model(rows),
                "Δs MLP (target)": fit_predictor(delta, rows, seed=seed),
                "source Δs MLP alone": f_source,
                "pooling Δs MLP (target + source)": fit_pooled(delta, source, rows, seed=seed),
                "source + linear correction": fit_source_correction(f_source, rows),
                "source + MLP correction": fit_source_correction(
                    f_source, rows, residual="mlp", seed=seed
                ),
                "source fine-tuned": fit_finetuned(f_source, rows, seed=seed),
                "ceiling: Δs MLP on 10 000 target box rows": ceiling,
            }
            for name, model in models.items():
                record = {
                    "target": target_name,
                    "L": size,
                    "seed": seed,
                    "model": name,
                    **{
                        f"{k}_median_error": round(median_error(model, t), 5)
                        for k, t in tests.items()
                    },
                }
                line = json.dumps(record)
                print(line, flush=True)
                if a.out:
                    with open(a.out, "a", encoding="utf-8") as fh:
                        fh.write(line + "\n")
        print(f"# seed {seed}: {time.perf_counter() - t0:.0f} s", flush=True)


if __name__ == "__main__":
    main()
