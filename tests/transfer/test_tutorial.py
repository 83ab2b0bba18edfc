"""The tutorial of docs/transfer.md ("your simulator, your machine, your own files"):
``examples/transfer_own_system.py --quick`` runs end to end, writes its files, recommends a
model on validation data, saves it, and plans with it on the real machine."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

from frugalrl.data.io import load_npz
from frugalrl.data.types import Trajectories, Triplets


def test_tutorial_quick(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], load_example: Callable[[str], ModuleType]
) -> None:
    script = load_example("transfer_own_system")
    out = tmp_path / "tutorial"
    done = script.main(["--quick", "--out", str(out), "--seed", "0"])
    printed = capsys.readouterr().out
    report, returns = done["report"], done["returns"]

    # the files: the simulator's rows without episodes, the machine's log split by episode,
    # its metadata naming the changed physics
    source = load_npz(out / "source.npz")
    assert isinstance(source.data, Triplets) and len(source.data) == 1_000
    target = load_npz(out / "target.npz")
    assert isinstance(target.data, Trajectories) and len(target.data) == 4
    assert target.metadata["env_kwargs"] == script.TARGET_PHYSICS
    assert report["target"]["split"] == "by episode"
    assert report["target"]["env_kwargs"] == script.TARGET_PHYSICS

    # the cheap methods ran, every candidate is saved, the recommended model is in model/
    assert tuple(report["methods"]) == script.CHEAP_METHODS
    assert (out / "run" / "model").is_dir()
    for folder in report["outputs"]["candidates"].values():
        assert (out / "run" / folder).is_dir()
    methods = report["candidate_methods"]
    assert {"pooling", "residual", "finetune"} <= set(methods.values())

    # the source helps on this machine: the best transfer candidate's held-out error is below
    # every target-only model's (measured ~10x lower at these settings)
    held = report["errors"]
    transfer = min(held[c]["median"] for c, m in methods.items() if m != "target only")
    target_only = min(held[c]["median"] for c, m in methods.items() if m == "target only")
    assert transfer < target_only

    # the box scores: one per saved candidate, finite, the recommended model among them
    box = done["box_errors"]
    assert set(box) == set(report["outputs"]["candidates"])
    assert all(math.isfinite(e) and e >= 0 for e in box.values())
    assert "uniform-box one-step error" in printed

    # the printed table, the small-split warnings, the control lines
    assert "<- recommended" in printed and "warning: " in printed
    roles = {"recommended", "best target-only", "exact equations (reference)"}
    for role in roles:
        assert f"MPC on the {role} model: mean real return " in printed
    assert set(returns) == roles
    assert all(math.isfinite(r) and r <= 0 for r in returns.values())  # Pendulum's reward ≤ 0


def test_exact_machine_is_the_machines_step(load_example: Callable[[str], ModuleType]) -> None:
    """The tutorial's reference model is the changed-gravity Pendulum-v1 step itself."""
    import gymnasium as gym
    import numpy as np

    script = load_example("transfer_own_system")
    env = gym.make("Pendulum-v1", **script.TARGET_PHYSICS)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    obs, nxt = np.zeros((50, 3)), np.zeros((50, 3))
    acts = rng.uniform(-2.5, 2.5, (50, 1))  # beyond the bounds too: both clip
    for i in range(50):
        env.unwrapped.state = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-8, 8)])  # type: ignore[attr-defined]
        obs[i] = env.unwrapped._get_obs()  # type: ignore[attr-defined]
        nxt[i] = env.step(acts[i].astype(np.float32))[0]
    np.testing.assert_allclose(script.ExactMachine().predict(obs, acts), nxt, atol=1e-5)
