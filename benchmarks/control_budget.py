"""Real-system results of model-predictive control per real transition (issue 16; indicative).

    python benchmarks/control_budget.py mc-static  [--seeds 2] [--episodes 5] [--out FILE]
    python benchmarks/control_budget.py mc-refit   [--seeds 2] [--episodes 6] [--out FILE]
    python benchmarks/control_budget.py pendulum   [--seeds 2] [--episodes 10] [--out FILE]
    python benchmarks/control_budget.py pendulum-refit [--sizes 1000] [--refits 5] [--seeds 2]
        [--episodes 10] [--out FILE]
    python benchmarks/control_budget.py pendulum-sac [--steps 20000] [--tuned] [--out FILE]
    python benchmarks/control_budget.py mc-sac [--seeds 2] [--steps 50000] [--out FILE]

``mc-static``: MountainCarContinuous-v0; a model fitted once on L random-exploration rows
(episodes of 10 uniform actions from the env's reset, :func:`frugalrl.data.cache.
exploration_triplets`), CEM on it with the default :class:`~frugalrl.control.PlannerConfig`,
for each L, model class and shaping; ``episodes`` real episodes per seed.
``mc-refit``: the same from L = 50 rows, refitting after every real episode
(:func:`frugalrl.control.online.control_with_refits`).
``pendulum``: Pendulum-v1 from L random rows (episodes of 200 uniform torques), horizon 30.
``pendulum-refit``: Pendulum-v1 from L random rows (``--sizes``, one value, default 1 000),
then ``--refits`` MPC episodes of 200 steps in the real env, the model refitted on every real
row before each (:func:`frugalrl.control.online.control_with_refits`), then the model refitted
on all of them (L + 200 × refits real rows; 2 000 by default) planned with over ``episodes``
fresh real episodes, the same seeded starts as ``pendulum``'s (the data-collection loop of
model-based RL, PETS-style, with the real-transition count fixed in advance).
``pendulum-sac``: SB3 SAC on the real Pendulum-v1 (the model-free yardstick), final return;
``--tuned`` uses RL Zoo's tuned setting for Pendulum-v1 (learning rate 1e-3) instead of SB3's
defaults.
``mc-sac``: SB3 SAC on the real MountainCarContinuous-v0 with RL Zoo's tuned setting for it
(:data:`SAC_MC`: gSDE exploration, which plain SAC needs to find the hill), evaluated every
``--eval-every`` real transitions on 20 deterministic real episodes; reports the first number of
real transitions after which an evaluation reached >= 90 % success (the model-free yardstick
of issue 16).
Every line printed is one measured result; ``--out`` appends them as JSON lines.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from frugalrl.config import apply_overrides, validate
from frugalrl.control import MPCPolicy, PlannerConfig, run_episodes, summarize_episodes
from frugalrl.control.online import control_with_refits
from frugalrl.data.cache import exploration_triplets
from frugalrl.models import NetworkConfig, PredictorSpec, TransitionModelConfig, fit_predictor
from frugalrl.models.tasks import task_for

SMALL = TransitionModelConfig(network=NetworkConfig(branch_hidden=(32,), trunk_hidden=(64,)))
KINDS = {
    "linear": PredictorSpec("linear"),
    "mlp_delta_small": PredictorSpec("mlp_delta", transition=SMALL),
    "mlp_delta": PredictorSpec("mlp_delta"),
    "ensemble_small": PredictorSpec("mlp_delta", transition=SMALL, ensemble_size=5),
}


SAC_MC: dict[str, Any] = {
    "learning_rate": 3e-4,
    "buffer_size": 50_000,
    "batch_size": 512,
    "ent_coef": 0.1,
    "train_freq": 32,
    "gradient_steps": 32,
    "gamma": 0.9999,
    "tau": 0.01,
    "learning_starts": 0,
    "use_sde": True,
    "policy_kwargs": {"log_std_init": -3.67, "net_arch": [64, 64]},
}
"""RL Baselines3 Zoo's tuned SAC hyperparameters for MountainCarContinuous-v0 (hyperparams/sac.yml,
50 000 timesteps)."""


def _mc_sac(seed: int, steps: int, eval_every: int, episodes: int) -> dict[str, Any]:
    """SAC on the real Mountain Car; success rate of deterministic evaluations along the way."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from frugalrl.evaluation.goal import evaluate_time_to_goal

    mc = "MountainCarContinuous-v0"
    curve: list[list[float]] = []

    class _Eval(BaseCallback):  # type: ignore[misc]
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                ev = evaluate_time_to_goal(self.model, mc, episodes, max_steps=999, seed=10_000)
                ret = round(float(np.mean(ev.returns)), 2)
                curve.append([self.num_timesteps, float(ev.success_rate), ret])
            return True

    t0 = time.perf_counter()
    agent = SAC("MlpPolicy", gym.make(mc), seed=seed, verbose=0, device="cpu", **SAC_MC)
    agent.learn(total_timesteps=steps, callback=_Eval())
    first = next((int(c[0]) for c in curve if c[1] >= 0.9), None)
    return {
        "env": mc,
        "agent": "SB3 SAC (RL Zoo tuned: gSDE, 64x64)",
        "seed": seed,
        "real_transitions": steps,
        "eval_episodes": episodes,
        "curve": curve,
        "first_transitions_to_90pct": first,
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def _emit(out: str | None, record: dict[str, Any]) -> None:
    print(json.dumps(record), flush=True)
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(record) + "\n")


def _static(
    env_id: str, rows: Any, kind: str, shaping: str, cfg: PlannerConfig, seed: int, episodes: int
) -> dict[str, Any]:
    env = gym.make(env_id)
    model = fit_predictor(KINDS[kind], rows, seed=seed, task=env_id)
    task = task_for(env_id, shaping=shaping)
    t0 = time.perf_counter()
    batch = run_episodes(MPCPolicy(model, task, cfg, seed=seed), env, episodes, seed=1000 + seed)
    s = summarize_episodes(batch, can_terminate=env_id.startswith("MountainCar"))
    return {
        "env": env_id,
        "L": len(rows),
        "model": kind,
        "objective": task.objective,
        "seed": seed,
        "episodes": episodes,
        "success_rate": s["success_rate"],
        "steps": s["steps"],
        "mean_return": round(s["mean_return"], 2),
        "plan_ms_median": round(s["plan_ms_median"], 1),
        "wall_s": round(time.perf_counter() - t0, 1),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "what",
        choices=["mc-static", "mc-refit", "pendulum", "pendulum-refit", "pendulum-sac", "mc-sac"],
    )
    p.add_argument("--seeds", type=int, default=2)
    p.add_argument(
        "--first-seed", type=int, default=0, help="seeds first-seed .. first-seed+seeds-1"
    )
    p.add_argument("--episodes", type=int, default=None)
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--sizes", default=None, help="comma-separated L values")
    p.add_argument("--kinds", default=None, help="comma-separated model classes")
    p.add_argument("--shapings", default=None, help="comma-separated shapings")
    p.add_argument(
        "--eval-every", type=int, default=2500, help="mc-sac: transitions per evaluation"
    )
    p.add_argument("--refits", type=int, default=5, help="pendulum-refit: MPC episodes")
    p.add_argument("--tuned", action="store_true", help="pendulum-sac: RL Zoo's learning rate 1e-3")
    p.add_argument(
        "--plan",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="pendulum: a PlannerConfig field (repeatable), e.g. --plan samples=600",
    )
    p.add_argument("--out", default=None)
    a = p.parse_args()
    torch.set_num_threads(1)
    mc = "MountainCarContinuous-v0"
    if a.what == "mc-static":
        sizes = [int(x) for x in (a.sizes or "20,50,300").split(",")]
        for kind in (a.kinds or "linear,mlp_delta_small").split(","):
            for shaping in (a.shapings or "height,energy").split(","):
                for L in sizes:
                    for seed in range(a.first_seed, a.first_seed + a.seeds):
                        rows = exploration_triplets(mc, L, seed, episode_length=10, use_cache=False)
                        _emit(
                            a.out,
                            _static(
                                mc, rows, kind, shaping, PlannerConfig(), seed, a.episodes or 5
                            ),
                        )
    elif a.what == "mc-refit":
        for kind in (a.kinds or "mlp_delta_small").split(","):
            for seed in range(a.first_seed, a.first_seed + a.seeds):
                rows = exploration_triplets(mc, 50, seed, episode_length=10, use_cache=False)
                env = gym.make(mc)
                t0 = time.perf_counter()
                shaping = (a.shapings or "height").split(",")[0]
                recs, _, batch = control_with_refits(
                    env,
                    task_for(mc, shaping=shaping),
                    rows,
                    spec=KINDS[kind],
                    episodes=a.episodes or 6,
                    seed=seed,
                )
                _emit(
                    a.out,
                    {
                        "env": mc,
                        "mode": "refit after every episode",
                        "L0": 50,
                        "model": kind,
                        "objective": task_for(mc, shaping=shaping).objective,
                        "seed": seed,
                        "episodes": [[r.model_rows, r.steps, r.success] for r in recs],
                        "plan_ms_median": round(float(np.median(batch.plan_seconds)) * 1e3, 1),
                        "wall_s": round(time.perf_counter() - t0, 1),
                    },
                )
    elif a.what == "pendulum":
        pend = "Pendulum-v1"
        fields = dict(kv.split("=", 1) for kv in a.plan)
        cfg = validate(
            PlannerConfig, apply_overrides(PlannerConfig, {"horizon": 30}, fields), where="--plan "
        )
        for kind in (a.kinds or "mlp_delta_small").split(","):
            for L in [int(x) for x in (a.sizes or "2000").split(",")]:
                for seed in range(a.first_seed, a.first_seed + a.seeds):
                    rows = exploration_triplets(pend, L, seed, use_cache=False)
                    line = _static(pend, rows, kind, "none", cfg, seed, a.episodes or 10)
                    _emit(a.out, {**line, **({"planner": fields} if fields else {})})
    elif a.what == "pendulum-refit":
        pend = "Pendulum-v1"
        fields = dict(kv.split("=", 1) for kv in a.plan)
        cfg = validate(
            PlannerConfig, apply_overrides(PlannerConfig, {"horizon": 30}, fields), where="--plan "
        )
        task = task_for(pend)
        L0 = int(a.sizes or "1000")
        for kind in (a.kinds or "mlp_delta_small").split(","):
            for seed in range(a.first_seed, a.first_seed + a.seeds):
                t0 = time.perf_counter()
                rows = exploration_triplets(pend, L0, seed, use_cache=False)
                # refits + 1 episodes: the model of the last one is fitted on L0 + 200 × refits
                # rows; that episode's own rows are not used.
                recs, model, _ = control_with_refits(
                    gym.make(pend),
                    task,
                    rows,
                    spec=KINDS[kind],
                    episodes=a.refits + 1,
                    config=cfg,
                    seed=seed,
                )
                n = a.episodes or 10
                batch = run_episodes(
                    MPCPolicy(model, task, cfg, seed=seed), gym.make(pend), n, seed=1000 + seed
                )
                summary = summarize_episodes(batch, can_terminate=False)
                line = {
                    "env": pend,
                    "mode": "refit after every episode, then a fixed model",
                    "L0": L0,
                    "real_transitions": recs[-1].model_rows,
                    "model": kind,
                    "objective": task.objective,
                    "seed": seed,
                    "refit_episode_returns": [round(r.episode_return, 2) for r in recs],
                    "episodes": n,
                    "mean_return": round(summary["mean_return"], 2),
                    "plan_ms_median": round(summary["plan_ms_median"], 1),
                    "wall_s": round(time.perf_counter() - t0, 1),
                }
                _emit(a.out, {**line, **({"planner": fields} if fields else {})})
    elif a.what == "mc-sac":
        for seed in range(a.first_seed, a.first_seed + a.seeds):
            _emit(a.out, _mc_sac(seed, a.steps, a.eval_every, a.episodes or 20))
    else:
        from stable_baselines3 import SAC
        from stable_baselines3.common.evaluation import evaluate_policy

        for seed in range(a.first_seed, a.first_seed + a.seeds):
            env = gym.make("Pendulum-v1")
            t0 = time.perf_counter()
            lr = {"learning_rate": 1e-3} if a.tuned else {}
            agent = SAC("MlpPolicy", env, seed=seed, verbose=0, device="cpu", **lr)
            agent.learn(total_timesteps=a.steps)
            mean, std = evaluate_policy(
                agent, gym.make("Pendulum-v1"), n_eval_episodes=a.episodes or 20
            )
            # The same seeded real starts as the MPC lines of this seed (run_episodes, seed
            # 1000 + seed), for a paired comparison.
            paired = run_episodes(
                agent, gym.make("Pendulum-v1"), a.episodes or 20, seed=1000 + seed
            )
            _emit(
                a.out,
                {
                    "env": "Pendulum-v1",
                    "agent": "SB3 SAC (RL Zoo lr 1e-3)" if a.tuned else "SB3 SAC (defaults)",
                    "seed": seed,
                    "real_transitions": a.steps,
                    "mean_return": round(float(mean), 2),
                    "std": round(float(std), 2),
                    "paired_mean_return": round(float(np.mean(paired.returns)), 2),
                    "wall_s": round(time.perf_counter() - t0, 1),
                },
            )


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    main()
