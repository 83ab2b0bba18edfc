"""Mountain Car from a wrong simulator and a few real rows (issues 16 and 17; indicative).

    python benchmarks/control_sim_to_real.py [--sizes 20,50] [--seeds 2] [--episodes 5]
        [--sim-power 0.0025] [--shaping height] [--out FILE]

The real system is MountainCarContinuous-v0 (power 0.0015). The user also has a simulator of it
with the wrong engine power (``--sim-power``), written as plain numpy
(:class:`frugalrl.envs.MountainCarSim`, the env's equations). From L real random-exploration
rows (episodes of 10 uniform actions from the env's reset,
:func:`frugalrl.data.cache.exploration_triplets`), CEM model-predictive control
(:class:`frugalrl.control.MPCPolicy`, default :class:`~frugalrl.control.PlannerConfig`) plans on

- ``linear LS``: the target-only least-squares model of the L rows (the strongest simple
  baseline of the earlier measurements);
- ``simulator``: the wrong simulator alone (0 real rows used);
- ``simulator + linear correction``: :func:`frugalrl.transfer.fit_source_correction` of the
  simulator on the L rows (a :class:`~frugalrl.transfer.SourceCorrection`, env units);

and each runs ``--episodes`` real episodes per seed. One JSON line per (L, model, seed).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import gymnasium as gym

from frugalrl.control import MPCPolicy, PlannerConfig, run_episodes, summarize_episodes
from frugalrl.data.cache import exploration_triplets
from frugalrl.envs import MountainCarSim
from frugalrl.models import PredictorSpec, fit_predictor
from frugalrl.models.tasks import task_for
from frugalrl.transfer import fit_source_correction

ENV_ID = "MountainCarContinuous-v0"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--sizes", default="20,50")
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument("--first-seed", type=int, default=0)
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--sim-power", type=float, default=0.0025)
    p.add_argument("--shaping", default="height")
    p.add_argument("--models", default="linear LS,simulator,simulator + linear correction")
    p.add_argument("--out", default=None)
    a = p.parse_args()
    task = task_for(ENV_ID, shaping=a.shaping)
    cfg = PlannerConfig()
    sim = MountainCarSim(a.sim_power)
    wanted = [m.strip() for m in a.models.split(",")]
    for size in (int(x) for x in a.sizes.split(",")):
        for seed in range(a.first_seed, a.first_seed + a.seeds):
            rows = exploration_triplets(ENV_ID, size, seed=seed, episode_length=10)
            models: dict[str, Any] = {}
            if "linear LS" in wanted:
                models["linear LS"] = fit_predictor(
                    PredictorSpec("linear"), rows, seed=seed, task=ENV_ID
                )
            if "simulator" in wanted:
                models["simulator"] = sim
            if "simulator + linear correction" in wanted:
                models["simulator + linear correction"] = fit_source_correction(sim, rows)
            for name, model in models.items():
                env = gym.make(ENV_ID)
                t0 = time.perf_counter()
                batch = run_episodes(
                    MPCPolicy(model, task, cfg, seed=seed), env, a.episodes, seed=1000 + seed
                )
                s = summarize_episodes(batch, can_terminate=True)
                record = {
                    "env": ENV_ID,
                    "sim_power": a.sim_power,
                    "L": len(rows),
                    "model": name,
                    "real_rows_used": 0 if name == "simulator" else len(rows),
                    "objective": task.objective,
                    "seed": seed,
                    "episodes": a.episodes,
                    "success_rate": s["success_rate"],
                    "steps": s["steps"],
                    "mean_return": round(s["mean_return"], 2),
                    "plan_ms_median": round(s["plan_ms_median"], 1),
                    "wall_s": round(time.perf_counter() - t0, 1),
                }
                print(json.dumps(record), flush=True)
                if a.out:
                    with open(a.out, "a", encoding="utf-8") as fh:
                        fh.write(json.dumps(record) + "\n")


if __name__ == "__main__":
    main()
