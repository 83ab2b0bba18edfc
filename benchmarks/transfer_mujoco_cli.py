"""``frugalrl transfer`` at its defaults on the MuJoCo pair (issue 17): InvertedPendulum-v5 with
a pole three times as heavy as the target, the standard one as the source.

    OMP_NUM_THREADS=1 python benchmarks/transfer_mujoco_cli.py [--density 3000] [--L 50]
        [--seed 0] [--source-rows 10000] [--work /tmp/frugalrl-mujoco-cli] [--method M ...]

The env id takes no mass argument, but InvertedPendulum-v5 takes ``xml_file``: the script writes
the env's own model file with ``density="3000"`` on the pole (the default density is 1000, so the
pole's mass and inertia are ×3) and names it in the target's metadata
(``env_kwargs = {"xml_file": ...}``), so ``frugalrl transfer`` verifies the target rows against
that simulator and builds its uniform-box test from it (over the target rows' range: the
observation space is unbounded). ``source.npz``: ``--source-rows`` rows of the standard env from
states uniform over ``benchmarks/transfer_mujoco.py``'s box × uniform forces. ``target.npz``:
about L rows of random-exploration episodes of the heavy env (an episode ends when the pole
falls). Prints one JSON line for the run (wall/CPU, recommendation, the box test it used), then one
line per saved candidate with its median Euclidean one-step error on 20 000 rows uniform over
that box from the heavy simulator (observation units), data the run never saw.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
from transfer_mujoco import BOX, ENV_ID, box_rows
from transfer_user_path import add_common_arguments, candidate_rows, run_summary, run_transfer_cli

from frugalrl.data import save_npz
from frugalrl.data.collect import random_exploration_triplets


def heavy_model_file(folder: Path, density: float) -> Path:
    """InvertedPendulum-v5's model file with ``density`` on the pole's geom, written to
    ``folder``."""
    source = Path(gym.make(ENV_ID).unwrapped.fullpath).read_text()  # type: ignore[attr-defined]
    pole = re.compile(r'(<geom [^>]*name="cpole"[^>]*?)\s*/>')
    if not pole.search(source):
        raise SystemExit(f"{ENV_ID}'s model file has no pole geom named 'cpole'")
    path = folder / f"inverted_pendulum_density{density:g}.xml"
    path.write_text(pole.sub(rf'\1 density="{density:g}"/>', source))
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--density", type=float, default=3000.0)
    add_common_arguments(p, L=50, work="/tmp/frugalrl-mujoco-cli")
    a = p.parse_args()
    work = Path(a.work) / f"density{a.density:g}-L{a.L}-seed{a.seed}"
    work.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(a.seed)
    xml = heavy_model_file(work, a.density)
    save_npz(
        work / "source.npz",
        box_rows(gym.make(ENV_ID), a.source_rows, rng),
        metadata={"env_id": ENV_ID},
    )
    target_env = gym.make(ENV_ID, xml_file=str(xml))
    target = random_exploration_triplets(
        target_env, a.L, rng=np.random.default_rng(a.seed * 1000 + a.L)
    )
    save_npz(
        work / "target.npz",
        target,
        metadata={"env_id": ENV_ID, "env_kwargs": {"xml_file": str(xml)}},
    )
    report, wall, cpu = run_transfer_cli(work, a.seed, a.method)
    box = report["uniform_box"]
    head = run_summary(
        f"{ENV_ID} pole density {a.density:g} (x{a.density / 1000:g})", a, report, wall, cpu
    )
    head["uniform_box"] = {k: box.get(k) for k in ("used", "box_from", "simulator_mismatch")}
    print(json.dumps(head), flush=True)
    states = np.concatenate([target.obs, target.next_obs])
    test_rng = np.random.default_rng(10_000 + a.seed)
    tests = {
        "rows_range": box_rows(target_env, 20_000, test_rng, states.min(0), states.max(0)),
        "box": box_rows(target_env, 20_000, test_rng, BOX[:, 0], BOX[:, 1]),
    }
    scored = {k: candidate_rows(work / "out", report, t) for k, t in tests.items()}
    for wide, narrow in zip(scored["box"], scored["rows_range"], strict=True):
        row = {**wide, "rows_range_median_error": narrow["box_median_error"]}
        print(json.dumps({"target": head["target"], "L": a.L, "seed": a.seed, **row}), flush=True)


if __name__ == "__main__":
    main()
