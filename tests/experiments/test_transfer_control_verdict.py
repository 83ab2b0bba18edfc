"""tl-control: a comparison whose reference (DDPG trained in the real env) failed is no verdict."""

from __future__ import annotations

import numpy as np

from frugalrl.experiments import get_experiment
from frugalrl.experiments.transfer_common import model_label
from frugalrl.experiments.transfer_control import REAL, ControlConfig, control_groups


def _fake_results(config: ControlConfig, success: dict[str, float]) -> dict[str, dict]:
    out: dict[str, dict] = {}
    n = 10
    for group, labels in control_groups(config).items():
        r: dict = {"labels": labels}
        for i, lab in enumerate(labels):
            k = round(success[lab] * n)
            reached = np.arange(n) < k
            r[f"p{i}_curve"] = np.linspace(-1.0, 0.0, config.ddpg_iterations)
            r[f"p{i}_steps"] = np.where(reached, 100, config.eval_max_steps)
            r[f"p{i}_reached"] = reached
        out[f"train={group}/seed=0"] = r
    return out


def _outcome(real_success: float) -> tuple[bool | None, str, dict]:
    config = ControlConfig(ddpg_iterations=3)
    groups = control_groups(config)
    success = {lab: 0.9 for labs in groups.values() for lab in labs}
    success[model_label(config.small_target)] = 0.0  # T_300 fails, as the thesis claims
    success[REAL] = real_success
    outcome = get_experiment("tl-control").aggregate(config, _fake_results(config, success))
    return outcome.reproduced, outcome.measured, outcome.results["claims"]


def test_failed_reference_gives_no_verdict() -> None:
    reproduced, measured, claims = _outcome(real_success=0.0)
    assert reproduced is None
    assert claims["reference_failed"] is True
    assert "No verdict: the reference policy trained in the real env also fails" in measured


def test_working_reference_keeps_the_verdict() -> None:
    reproduced, measured, claims = _outcome(real_success=1.0)
    assert reproduced is True
    assert claims["reference_failed"] is False
    assert "No verdict" not in measured
