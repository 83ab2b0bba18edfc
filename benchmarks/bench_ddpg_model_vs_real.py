"""Wall time of one THESIS_DDPG run (20 x 600 = 12 000 steps) in a learned model vs the real env.

Run: ``python benchmarks/bench_ddpg_model_vs_real.py`` (about 2.5 minutes). The model is a small
transition model fitted on 300 random-exploration triplets; only the wall time matters here.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

from frugalrl.data import random_exploration_triplets
from frugalrl.models import ModelEnv, fit_transition_model, mountain_car_task
from frugalrl.models.config import (
    TrainSettings,
    TransitionModelConfig,
)
from frugalrl.rl import THESIS_DDPG, train_ddpg

MC_TASK = mountain_car_task()


def main() -> None:
    real = gym.make("MountainCarContinuous-v0")
    trip = random_exploration_triplets(real, 300, rng=np.random.default_rng(0))
    cfg = TransitionModelConfig(train=TrainSettings(lr=1e-3, batch_size=100, epochs=5))
    model, _ = fit_transition_model(trip, cfg, seed=0)
    envs = (
        ("learned model (ModelEnv)", ModelEnv(model, task=MC_TASK)),
        ("real MountainCarContinuous-v0", real),
    )
    for name, env in envs:
        t = time.perf_counter()
        train_ddpg(env, THESIS_DDPG, seed=0)
        print(f"{name}: {time.perf_counter() - t:.1f} s per 12 000-step DDPG run", flush=True)


if __name__ == "__main__":
    main()
