"""Transfer where the target budget bites (issue 17; indicative): Pendulum-v1 with changed
physics as the target, the standard Pendulum as the source.

    python benchmarks/transfer_physics_shift.py [--g 14] [--m 1.0] [--sizes 50,200] [--seed 0]

Source: 10 000 rows of the standard Pendulum-v1 (g = 10, m = 1) from states uniform over
θ ∈ [−π, π], θ̇ ∈ [−8, 8] and uniform torques. Target: ``gymnasium.make("Pendulum-v1", g=G)`` with
its mass set to M, L rows of random exploration from the env's own reset (episodes of 20 uniform
torques). Test: 20 000 states uniform over the same box × uniform torques, the true next state
from the target simulator. Printed: median Euclidean one-step error in observation units of
each model (one line per model and L). The registered experiment ``frugalrl run
tl-physics-shift`` (:mod:`frugalrl.experiments.transfer_physics_shift`) runs this comparison
with more models, shifts, test sets, seeds and MPC.
"""

from __future__ import annotations

import argparse
import json

import gymnasium as gym
import numpy as np
import torch

from frugalrl.data.collect import random_exploration_triplets
from frugalrl.experiments.transfer_physics_shift import median_error, uniform_box_rows
from frugalrl.models import (
    PersistencePredictor,
    PredictorSpec,
    fit_linear_model,
    fit_predictor,
)
from frugalrl.transfer import fit_pooled, fit_source_correction


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--g", type=float, default=14.0)
    p.add_argument("--m", type=float, default=1.0)
    p.add_argument("--sizes", default="50,200")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(a.seed)
    source = uniform_box_rows(gym.make("Pendulum-v1"), 10_000, rng)
    target_env = gym.make("Pendulum-v1", g=a.g)
    target_env.unwrapped.m = a.m  # type: ignore[attr-defined]  # Pendulum-v1 takes only g
    test = uniform_box_rows(target_env, 20_000, rng)
    delta = PredictorSpec("mlp_delta")
    f_source = fit_predictor(delta, source, seed=a.seed)
    for size in (int(x) for x in a.sizes.split(",")):
        rows = random_exploration_triplets(
            target_env, size, rng=np.random.default_rng(a.seed + size), episode_length=20
        )
        models = {
            "persistence": PersistencePredictor(),
            "linear LS (target)": fit_linear_model(rows),
            "Δs MLP (target)": fit_predictor(delta, rows, seed=a.seed),
            "source Δs MLP alone": f_source,
            "pooling Δs MLP (target + source)": fit_pooled(delta, source, rows, seed=a.seed),
            "source Δs MLP + linear correction": fit_source_correction(f_source, rows),
        }
        for name, model in models.items():
            print(
                json.dumps(
                    {
                        "target": f"Pendulum-v1 g={a.g:g} m={a.m:g}",
                        "L": size,
                        "seed": a.seed,
                        "model": name,
                        "median_error": round(median_error(model, test), 4),
                    }
                ),
                flush=True,
            )


if __name__ == "__main__":
    main()
