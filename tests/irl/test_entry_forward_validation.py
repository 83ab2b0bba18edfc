"""``frugalrl irl`` validates a reward without a Riccati solution: ``[validation] forward``
(frugalrl.irl.forward_validation wired into run_config and the held-out comparison; issue 18
part 1)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from frugalrl.data.io import save_npz
from frugalrl.data.types import Trajectories
from frugalrl.errors import ConfigError
from frugalrl.irl.entry import load_config, run_config

from .test_compare_baselines import _episodes, _run

RBF = """
[data]
path = "demos.npz"

[reward_features]
name = "rbf"
centers = [[0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [-0.5, -0.5, -0.5], [0.5, -0.5, 0.0]]
widths = 1.5

[solver]
max_iter = 30
{extra}
"""

QUADRATIC = """
[data]
path = "demos.npz"

[reward_features]
name = "quadratic"

[solver]
max_iter = 30
{extra}
"""


def _config(tmp_path: Path, text: str, extra: str = "") -> Path:
    save_npz(tmp_path / "demos.npz", Trajectories(tuple(_episodes(16, 10))))
    cfg = tmp_path / "irl.toml"
    cfg.write_text(text.format(extra=extra), encoding="utf-8")
    return cfg


def test_non_quadratic_features_are_validated_by_the_forward_learner(tmp_path: Path) -> None:
    cfg = _config(tmp_path, RBF)
    assert _run(cfg, tmp_path / "o") == 0
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    assert res["validation"]["method"] == "forward_learner"
    fv = res["forward_validation"]
    assert fv["environment"].startswith("linear dynamics fitted to 160 demonstration rows")
    assert fv["samples"] <= 1_500_000
    assert fv["gap_to_fit"] is None or math.isfinite(fv["gap_to_fit"])
    assert res["validation"]["flagged"] == fv["flagged"]
    # the held-out comparison's IRL arm has the forward learner's policy (or says why not)
    irl = next(a for a in res["comparison"]["arms"] if a["role"] == "IRL")
    assert irl["mean_action_error"] is not None and math.isfinite(irl["mean_action_error"])
    assert "forward learner" in irl["description"]
    assert len(irl["minus_bc"]) == 3
    assert res["config"]["validation"] == {"forward": "auto", "samples": 1_500_000, "env": None}


def test_auto_keeps_the_closed_form_and_never_turns_the_check_off(tmp_path: Path) -> None:
    out = run_config(load_config(_config(tmp_path, QUADRATIC)))
    assert out.result.validation is not None
    assert out.result.validation.method == "lqg_riccati_fitted"
    assert out.forward_validation is None and out.forward_note is not None
    assert "closed-form" in out.forward_note
    cfg = load_config(_config(tmp_path, RBF, '[validation]\nforward = "never"'))
    out = run_config(cfg)
    assert out.forward_validation is None and "never" in (out.forward_note or "")
    assert out.result.validation is None or out.result.validation.method == "unavailable"


def test_always_runs_the_forward_check_beside_the_closed_form(tmp_path: Path) -> None:
    extra = '[validation]\nforward = "always"\nsamples = 200000\n[compare]\nenabled = false'
    out = run_config(load_config(_config(tmp_path, QUADRATIC, extra)))
    assert out.forward_validation is not None
    assert out.forward_validation.samples <= 200_000
    assert out.result.validation is not None
    assert out.result.validation.method == "forward_learner"


def test_bad_validation_values_are_one_line_config_errors(tmp_path: Path) -> None:
    for extra, match in (
        ('[validation]\nforward = "sometimes"', "forward"),
        ("[validation]\nsamples = 0", "samples"),
        ('[validation]\nenv = "NoSuchEnv-v9"', "NoSuchEnv-v9"),
        ("[validation]\nunknown = 1", "unknown"),
    ):
        with pytest.raises(ConfigError, match=match) as info:
            load_config(_config(tmp_path, RBF, extra))
        assert "\n" not in str(info.value)
