"""Mountain Car from a linear model of L real rows with a short planning horizon (issue 16;
indicative): CEM MPC (300 samples x 4 iterations) at the given horizon and shaping on a
least-squares model of L in {20, 50} random-exploration rows, seeds 0-4 x 10 real episodes.

    python benchmarks/control_short_horizon.py HORIZON SHAPING   # e.g. 10 height

One JSON line per (L, seed); results/control/mc_short_horizon.jsonl holds `10 height`.
"""

import json
import sys
import time

import gymnasium as gym

from frugalrl.control import MPCPolicy, PlannerConfig, run_episodes, summarize_episodes
from frugalrl.data.cache import exploration_triplets
from frugalrl.models import PredictorSpec, fit_predictor
from frugalrl.models.tasks import task_for

ENV = "MountainCarContinuous-v0"
horizon = int(sys.argv[1])
shaping = sys.argv[2]
cfg = PlannerConfig(horizon=horizon)
task = task_for(ENV, shaping=shaping)
for L in (20, 50):
    for seed in range(5):
        rows = exploration_triplets(ENV, L, seed=seed, episode_length=10)
        model = fit_predictor(PredictorSpec("linear"), rows, seed=seed, task=ENV)
        t0 = time.perf_counter()
        batch = run_episodes(
            MPCPolicy(model, task, cfg, seed=seed), gym.make(ENV), 10, seed=1000 + seed
        )
        s = summarize_episodes(batch, can_terminate=True)
        print(
            json.dumps(
                {
                    "env": ENV,
                    "L": len(rows),
                    "model": "linear LS",
                    "horizon": horizon,
                    "objective": task.objective,
                    "seed": seed,
                    "episodes": 10,
                    "success_rate": s["success_rate"],
                    "steps": s["steps"],
                    "mean_return": round(s["mean_return"], 2),
                    "plan_ms_median": round(s["plan_ms_median"], 1),
                    "wall_s": round(time.perf_counter() - t0, 1),
                }
            ),
            flush=True,
        )
