"""Cross-domain transfer as a user runs it (issue 17): Pendulum-v1 as the source, continuous
Mountain Car with its engine power changed to 0.0025 as the target.

    OMP_NUM_THREADS=1 python benchmarks/transfer_cross_domain.py [--work DIR] [--seed 0]

Writes ``pendulum.npz`` (10 000 rows from states uniform over θ ∈ [−π, π], θ̇ ∈ [−8, 8], uniform
torques) and ``mc_power.npz`` (10 episodes of 20 uniform actions from the reset of a Mountain Car
whose ``power`` is 0.0025, 200 rows, ``env_id`` in the metadata: the physics check refuses the
default simulator's box test), runs ``frugalrl transfer --method gaan,mapping-residual`` (the
thesis's GAAN mixes and the GAAN mapping as a prior corrected by the target rows, beside every
target-only class), and prints one JSON line with the time, the recommendation, the box-test
note and the GAAN's coverage diagnostic, then one per saved candidate with its median one-step
error on 20 000 states uniform over the box × uniform actions from the changed-power equations
(:class:`frugalrl.envs.MountainCarSim`), in units of the next state's standard deviation per
column. Measured lines: ``results/transfer/cross_domain.jsonl``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from frugalrl.data import save_npz
from frugalrl.data.collect import collect
from frugalrl.envs import MountainCarSim
from frugalrl.experiments.transfer_physics_shift import uniform_box_rows
from frugalrl.models import load_predictor

POWER = 0.0025


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--work", default="/tmp/frugalrl-xd")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    work = Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    src = uniform_box_rows(gym.make("Pendulum-v1"), 10_000, np.random.default_rng(a.seed))
    save_npz(work / "pendulum.npz", src, metadata={"env_id": "Pendulum-v1"})
    env = gym.make("MountainCarContinuous-v0")
    env.unwrapped.power = POWER  # type: ignore[attr-defined]
    tgt = collect(
        env, None, n_episodes=10, rng=np.random.default_rng(a.seed + 1), max_episode_steps=20
    )
    save_npz(work / "mc_power.npz", tgt, metadata={"env_id": "MountainCarContinuous-v0"})
    cmd = [
        str(Path(sys.executable).with_name("frugalrl")),
        "transfer",
        "--source",
        str(work / "pendulum.npz"),
        "--target",
        str(work / "mc_power.npz"),
        "--out",
        str(work / "out"),
        "--force",
        "--no-progress",
        "--method",
        "gaan,mapping-residual",
        "--seed-list",
        str(a.seed),
    ]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(
        cmd, env={**os.environ, "OMP_NUM_THREADS": "1"}, capture_output=True, text=True, check=False
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"frugalrl transfer failed ({done.returncode}): {done.stderr.strip()}")
    r = json.loads((work / "out" / "results.json").read_text())
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    head = {
        "wall_seconds": round(wall, 1),
        "cpu_seconds": round(cpu, 1),
        "recommended": r["recommended_model"],
        "uniform_box": r["uniform_box"].get("reason", "used")[:200],
        "gaan_diagnostics": r["gaan_diagnostics"],
        "warnings": r["warnings"],
    }
    print(json.dumps(head), flush=True)
    rng = np.random.default_rng(10_000)
    obs = rng.uniform([-1.2, -0.07], [0.6, 0.07], (20_000, 2))
    acts = rng.uniform(-1.0, 1.0, (20_000, 1))
    nxt = MountainCarSim(POWER).predict(obs, acts)
    scale = nxt.std(axis=0)
    for label, folder in r["outputs"]["candidates"].items():
        model = load_predictor(work / "out" / folder)
        err = np.linalg.norm((model.predict(obs, acts) - nxt) / scale, axis=1)
        row = {
            "model": label,
            "method": r["candidate_methods"][label],
            "recommended": label == r["recommended_model"],
            "validation_median": round(r["validation_errors"][label]["median"], 6),
            "box_median_error_in_std_units": round(float(np.median(err)), 5),
        }
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
