"""The two data files of the command-line sim-to-real path in ``docs/control.md`` (issue 16/17):

    python benchmarks/control_sim_to_real_files.py OUT_DIR
    frugalrl transfer --source OUT_DIR/sim.npz --target OUT_DIR/real.npz --out OUT_DIR/t \\
        --method pooling,residual,residual-mlp,finetune
    frugalrl control --env MountainCarContinuous-v0 --model OUT_DIR/t/model --shaping height \\
        --episodes 10 --set horizon=10 --out OUT_DIR/c

``sim.npz``: 10 000 rows of a Mountain Car simulator with the wrong engine power (0.0025;
:class:`frugalrl.envs.MountainCarSim`), states uniform over the box, uniform actions.
``real.npz``: 5 episodes of 10 uniform actions from the real env's reset (50 rows, time-limited
episodes), with ``env_id`` in the metadata. The measured run is in
``results/control/sim_to_real_cli.txt``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

from frugalrl.data import Triplets, save_npz
from frugalrl.data.collect import collect
from frugalrl.envs import MountainCarSim


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "sim-to-real")
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    obs = rng.uniform([-1.2, -0.07], [0.6, 0.07], (10_000, 2))
    acts = rng.uniform(-1.0, 1.0, (10_000, 1))
    save_npz(
        out / "sim.npz",
        Triplets(obs, acts, MountainCarSim(0.0025).predict(obs, acts)),
        metadata={"description": "Mountain Car simulator with power 0.0025 (wrong)"},
    )
    env = gym.make("MountainCarContinuous-v0")
    real = collect(env, None, n_episodes=5, rng=np.random.default_rng(1), max_episode_steps=10)
    save_npz(out / "real.npz", real, metadata={"env_id": "MountainCarContinuous-v0"})
    print(f"wrote {out / 'sim.npz'} and {out / 'real.npz'}")


if __name__ == "__main__":
    main()
