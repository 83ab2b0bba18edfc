"""Speed of model-predictive control (issue 16): model steps per second and milliseconds per
control step of :class:`frugalrl.control.MPCPolicy` with its default settings (CEM, 300
sequences × 60 steps × 4 iterations = 72 000 model steps per control step), one thread, on
MountainCarContinuous-v0 with a linear model, a small Δs MLP (branches 32, trunk 64), the
thesis-size Δs MLP and a 5-member ensemble of the small Δs MLP (trajectory sampling, no
disagreement penalty: each candidate costs one member's step).

    python benchmarks/control_step.py [--steps 50] [--horizon 60] [--only ensemble]

Prints measured figures; the aim (issue 16) is ≤ 20 ms per control step for a linear or
small-MLP model.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from frugalrl.control import MPCPolicy, PlannerConfig
from frugalrl.data.cache import exploration_triplets
from frugalrl.models import NetworkConfig, PredictorSpec, TransitionModelConfig, fit_predictor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=50, help="control steps timed per model")
    parser.add_argument("--horizon", type=int, default=None, help="planning horizon (default 60)")
    parser.add_argument("--only", default="", help="time only the models whose name contains this")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = exploration_triplets("MountainCarContinuous-v0", 300, 0, use_cache=False)
    small = TransitionModelConfig(network=NetworkConfig(branch_hidden=(32,), trunk_hidden=(64,)))
    models = {
        "linear": PredictorSpec("linear"),
        "Δs MLP small (32 | 64)": PredictorSpec("mlp_delta", transition=small),
        "Δs MLP (Table 4.2 size)": PredictorSpec("mlp_delta"),
        "ensemble 5 x small (TS)": PredictorSpec("mlp_delta", transition=small, ensemble_size=5),
    }
    cfg = PlannerConfig() if args.horizon is None else PlannerConfig(horizon=args.horizon)
    per_step = cfg.samples * cfg.horizon * cfg.iterations
    print(
        f"MPC default: {cfg.planner}, {cfg.samples} x {cfg.horizon} x {cfg.iterations} "
        f"= {per_step:,} model steps per control step; torch threads 1"
    )
    for name, spec in models.items():
        if args.only not in name:
            continue
        model = fit_predictor(spec, rows, seed=0, task="MountainCarContinuous-v0")
        mpc = MPCPolicy(model, config=cfg, seed=0)
        obs = np.array([-0.5, 0.0])
        mpc.plan(obs)  # warm-up
        t0 = time.perf_counter()
        for _ in range(args.steps):
            mpc.plan(obs)
        ms = (time.perf_counter() - t0) / args.steps * 1e3
        print(
            f"{name:<26} {ms:8.1f} ms per control step   {per_step / ms * 1e3:12,.0f} model steps/s"
        )


if __name__ == "__main__":
    main()
