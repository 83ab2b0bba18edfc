"""frugalrl's MPPI/CEM beside pytorch-mppi (UM-ARM-Lab, 0.9.1) on the same model and task
(issue 16: "prefer a well-kept library where it fits ... justify it with a measured comparison").

Both plan on the exact continuous Mountain Car dynamics written as a batched function (so the
planner alone is compared), with the same budget per control step (1 200 sampled sequences of
60 steps: pytorch-mppi draws 1 200 in one update, frugalrl 300 in each of 4 refinements), the
same bounds and the same terminal value (``height`` shaping, 10·sin 3x), one thread.

pytorch-mppi is not a frugalrl dependency; install it beside frugalrl to run this:

    pip install pytorch-mppi       # or: pip install --no-deps -t DIR pytorch-mppi
    python benchmarks/control_vs_pytorch_mppi.py [--episodes 3]

pytorch-mppi has no notion of termination: its running cost is charged on every step of the
horizon, so the goal's +100 and "nothing after the goal" cannot be stated; here its running cost
is the action cost 0.1·a² and its terminal cost −10·sin(3x).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch

from frugalrl.control import MPCPolicy, PlannerConfig, run_episodes, summarize_episodes
from frugalrl.models import task_for


class ExactCar:
    """Continuous Mountain Car's step (A.13, gymnasium's code) on batches, numpy."""

    obs_dim, act_dim = 2, 1

    def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        x, v = obs[:, 0], obs[:, 1]
        force = np.clip(acts[:, 0], -1.0, 1.0)
        v2 = np.clip(v + force * 0.0015 - 0.0025 * np.cos(3 * x), -0.07, 0.07)
        x2 = np.clip(x + v2, -1.2, 0.6)
        v2 = np.where((x2 <= -1.2) & (v2 < 0), 0.0, v2)
        return np.stack([x2, v2], axis=1)


def _torch_car(state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    x, v = state[:, 0], state[:, 1]
    force = action[:, 0].clamp(-1.0, 1.0)
    v2 = (v + force * 0.0015 - 0.0025 * torch.cos(3 * x)).clamp(-0.07, 0.07)
    x2 = (x + v2).clamp(-1.2, 0.6)
    v2 = torch.where((x2 <= -1.2) & (v2 < 0), torch.zeros_like(v2), v2)
    return torch.stack([x2, v2], dim=1)


class PytorchMPPIPolicy:
    """pytorch-mppi's MPPI behind SB3's predict()."""

    def __init__(self, seed: int) -> None:
        from pytorch_mppi import MPPI

        torch.manual_seed(seed)
        self.plan_seconds: list[float] = []
        self._make = lambda: MPPI(
            _torch_car,
            lambda s, a: 0.1 * a[:, 0] ** 2,
            2,
            torch.tensor([[0.5]], dtype=torch.float64),
            num_samples=1200,
            horizon=60,
            lambda_=0.1,
            u_min=torch.tensor([-1.0], dtype=torch.float64),
            u_max=torch.tensor([1.0], dtype=torch.float64),
            terminal_state_cost=lambda s, a: -10 * torch.sin(3 * s[..., -1, 0]).reshape(-1),
        )
        self.ctrl = self._make()

    def reset(self) -> None:
        self.ctrl = self._make()

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        t0 = time.perf_counter()
        a = self.ctrl.command(torch.as_tensor(np.asarray(obs, dtype=np.float64)))
        self.plan_seconds.append(time.perf_counter() - t0)
        return np.asarray(a, dtype=np.float32).reshape(1), None


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=3)
    a = p.parse_args()
    torch.set_num_threads(1)
    env = gym.make("MountainCarContinuous-v0")
    task = task_for("MountainCarContinuous-v0", shaping="height")
    arms = {
        "frugalrl CEM (300 x 4)": MPCPolicy(ExactCar(), task, PlannerConfig(), seed=0),
        "frugalrl MPPI (300 x 4)": MPCPolicy(
            ExactCar(), task, PlannerConfig(planner="mppi"), seed=0
        ),
        "pytorch-mppi 0.9.1 (1200 x 1)": PytorchMPPIPolicy(seed=0),
    }
    for name, policy in arms.items():
        s = summarize_episodes(run_episodes(policy, env, a.episodes, seed=1))
        print(
            f"{name:<30} success {s['successes']}/{s['episodes']}  steps {s['steps']}  "
            f"mean return {s['mean_return']:.1f}  {s['plan_ms_median']:.1f} ms/step"
        )


if __name__ == "__main__":
    main()
