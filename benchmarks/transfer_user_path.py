"""``frugalrl transfer`` at its defaults as a user runs it, on a target whose budget bites
(issue 17): Pendulum-v1 with changed gravity as the target, the standard Pendulum as the source.

    OMP_NUM_THREADS=1 python benchmarks/transfer_user_path.py [--g 14] [--L 200] [--seed 0]
        [--source-rows 10000] [--work /tmp/frugalrl-user-path]

Writes ``source.npz`` (``--source-rows`` rows of Pendulum-v1 from states uniform over
θ ∈ [−π, π], θ̇ ∈ [−8, 8] and uniform torques) and ``target.npz`` (``--L`` rows: random-exploration
episodes of 20 uniform torques, at least 3 episodes, from the env's own reset of
``Pendulum-v1(g=G)``, with
``env_id`` and ``env_kwargs`` in the metadata), runs ``frugalrl transfer --source source.npz
--target target.npz --out OUT`` with every default (one thread), and prints one JSON line with
its wall and CPU time and the recommended model, then one line per saved candidate bundle with
its held-out median error (normalized, from results.json) and its median Euclidean one-step
error on 20 000 states uniform over the same box × uniform torques, from the target simulator
(observation units), so the recommendation is judged on data the run never saw.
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
from typing import Any

import gymnasium as gym
import numpy as np

from frugalrl.data import Triplets, save_npz
from frugalrl.data.collect import collect
from frugalrl.experiments.transfer_physics_shift import uniform_box_rows
from frugalrl.models import load_predictor


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--g", type=float, default=14.0)
    add_common_arguments(p, L=200, work="/tmp/frugalrl-user-path")
    a = p.parse_args()
    work = Path(a.work) / f"g{a.g:g}-L{a.L}-seed{a.seed}"
    work.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(a.seed)
    source = uniform_box_rows(gym.make("Pendulum-v1"), a.source_rows, rng)
    save_npz(work / "source.npz", source, metadata={"env_id": "Pendulum-v1"})
    target_env = gym.make("Pendulum-v1", g=a.g)
    episodes = max(3, a.L // 20)
    target = collect(
        target_env,
        None,
        n_episodes=episodes,
        rng=np.random.default_rng(a.seed + 1),
        max_episode_steps=20,
    )
    save_npz(
        work / "target.npz",
        target,
        metadata={"env_id": "Pendulum-v1", "env_kwargs": {"g": a.g}},
    )
    report, wall, cpu = run_transfer_cli(work, a.seed, a.method)
    head = run_summary(f"Pendulum-v1 g={a.g:g}", a, report, wall, cpu)
    print(json.dumps(head), flush=True)
    test_env = gym.make("Pendulum-v1", g=a.g)
    test = uniform_box_rows(test_env, 20_000, np.random.default_rng(10_000 + a.seed))
    for row in candidate_rows(work / "out", report, test):
        print(json.dumps({"target": head["target"], "L": a.L, "seed": a.seed, **row}), flush=True)


def add_common_arguments(p: argparse.ArgumentParser, *, L: int, work: str) -> None:
    """The arguments every user-path benchmark takes: --L, --seed, --source-rows, --work,
    --method."""
    p.add_argument("--L", type=int, default=L)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--source-rows", type=int, default=10_000)
    p.add_argument("--work", default=work)
    p.add_argument("--method", action="append", default=None)


def run_summary(
    target: str, a: argparse.Namespace, report: dict[str, Any], wall: float, cpu: float
) -> dict[str, Any]:
    """The run's JSON line: the target, sizes, methods, wall/CPU seconds, the recommendation."""
    return {
        "target": target,
        "L": a.L,
        "target_rows": report["target"]["rows"],
        "seed": a.seed,
        "source_rows": a.source_rows,
        "methods": report["methods"],
        "wall_seconds": round(wall, 1),
        "cpu_seconds": round(cpu, 1),
        "recommended": report["recommended_model"],
        "best_target_only": report["best_target_only"],
        "best_transfer": report["best_transfer"],
        "warnings": report["warnings"],
    }


def run_transfer_cli(
    work: Path, seed: int, methods: list[str] | None
) -> tuple[dict[str, Any], float, float]:
    """``frugalrl transfer --source work/source.npz --target work/target.npz --out work/out`` at
    its defaults (one thread; ``--method`` for each of ``methods``); returns its results.json,
    wall seconds and CPU seconds."""
    out = work / "out"
    cmd = [
        str(Path(sys.executable).with_name("frugalrl")),
        "transfer",
        "--source",
        str(work / "source.npz"),
        "--target",
        str(work / "target.npz"),
        "--out",
        str(out),
        "--force",
        "--no-progress",
        "--seed-list",
        str(seed),
    ]
    for m in methods or []:
        cmd += ["--method", m]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"frugalrl transfer failed ({done.returncode}): {done.stderr.strip()}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return json.loads((out / "results.json").read_text()), wall, cpu


def candidate_rows(out: Path, report: dict[str, Any], test: Triplets) -> list[dict[str, Any]]:
    """One row per saved candidate bundle: its validation and held-out medians (normalized, from
    results.json) and its median Euclidean one-step error on ``test`` (observation units)."""
    rows = []
    for label, folder in report["outputs"]["candidates"].items():
        model = load_predictor(out / folder)
        pred = model.predict(test.obs, test.acts)
        box = float(np.median(np.linalg.norm(pred - test.next_obs, axis=1)))
        rows.append(
            {
                "model": label,
                "method": report["candidate_methods"][label],
                "recommended": label == report["recommended_model"],
                "validation_median": round(report["validation_errors"][label]["median"], 5),
                "held_out_median": round(report["errors"][label]["median"], 5),
                "box_median_error": round(box, 4),
            }
        )
    return rows


if __name__ == "__main__":
    main()
