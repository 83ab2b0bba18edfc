"""The tutorial of docs/irl.md ("your own system, your own demonstration file"):
``examples/irl_own_system.py --quick`` runs end to end, writes its files and prints the
recommendation and the three true costs."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

import pytest

from frugalrl.data.io import load_npz
from frugalrl.data.types import Trajectories


def test_tutorial_quick(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], load_example: Callable[[str], ModuleType]
) -> None:
    script = load_example("irl_own_system")
    out = tmp_path / "tutorial"
    costs = script.main(["--quick", "--out", str(out), "--seed", "0"])
    printed = capsys.readouterr().out

    # the demonstration file holds marked episodes, the config only the two required keys
    loaded = load_npz(out / "demos.npz").data
    assert isinstance(loaded, Trajectories) and len(loaded) == script.QUICK.episodes
    config = (out / "irl.toml").read_text(encoding="utf-8")
    assert 'name = "quadratic"' in config and "[solver]" not in config
    for name in ("irl_result.json", "irl_result.npz", "results.json", "summary.md"):
        assert (out / "irl-out" / name).is_file()
    res = json.loads((out / "irl-out" / "results.json").read_text())
    assert res["config"]["irl"]["theta_set"] == "ball"
    assert res["config"]["solver"]["method"] == "gradient"

    # the printed lines: θ*, γ*, validation, the recommendation and the three costs
    assert "theta* = " in printed and "gamma* = " in printed and "validation: " in printed
    assert "[compare] recommendation: use " in printed
    for name in ("expert", "BC", "IRL + REINFORCE"):
        assert f"true cost {name:>15}: " in printed
    assert set(costs) == {"expert", "BC", "IRL + REINFORCE"}
    assert all(math.isfinite(c) and c > 0 for c in costs.values())
    # the expert is LQR-optimal for the true cost: nothing does better
    assert costs["BC"] >= costs["expert"] * (1 - 1e-9)
    assert costs["IRL + REINFORCE"] >= costs["expert"] * (1 - 1e-9)
