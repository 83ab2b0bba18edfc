"""User-facing messages of ``frugalrl irl`` on a user's own demonstrations (issue 18): a small
2-D linear system with the generic ``quadratic`` reward features on the unit ball.

1. generic quadratic features are quadratic forms: validated in closed form, never "not
   quadratic forms"; when validation cannot run, the message says the true reason;
2. the "Use it" code of ``summary.md`` runs as printed;
3. a FLAGGED result's advice depends on the formulation in use;
4. ``expert_fit_rms`` is the RMS of demonstrated − expert actions on the demonstrations;
5. too few transitions for LSTDQ are refused up front with the count needed; with
   ``lstd_ridge > 0`` the run is recorded as underdetermined and not passed as validated.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from frugalrl.data.io import save_npz
from frugalrl.data.types import Triplets
from frugalrl.envs.lqg_env import LQGEnv
from frugalrl.errors import IllConditionedError
from frugalrl.features import (
    ConcatFeatures,
    LinearFeatures,
    PolynomialFeatures,
    QuadraticFeatures,
    RBFFeatures,
)
from frugalrl.irl import IRLResult, QuadraticFormFeatures, scalar_lqg_irl_problem
from frugalrl.irl.entry import add_arguments, load_config, main, run_config
from frugalrl.irl.features import as_quadratic_form_features
from frugalrl.irl.validation import LinearDynamics, validate_reward

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.0], [0.1]])
K = np.array([[1.0, 1.5]])
NOISE = 0.05

CONFIG = """
[data]
path = "demos.npz"

[reward_features]
name = "quadratic"

[irl]
theta_set = "ball"
{irl}

[solver]
method = "gradient"
max_iter = 50
start_theta = [-0.5, -0.5, -0.5, 0.0, 0.0, 0.0]
start_gamma = 0.5
"""


def _demos(path: Path, n: int, seed: int = 0) -> Path:
    """``n`` transitions of ``s' = A s + B a`` with the expert ``a = -K s + N(0, 0.05²)``."""
    rng = np.random.default_rng(seed)
    s = rng.uniform(-1, 1, (n, 2))
    a = -s @ K.T + NOISE * rng.standard_normal((n, 1))
    save_npz(path, Triplets(s, a, s @ A.T + a @ B.T), metadata={"what": "test demos"})
    return path


def _setup(tmp_path: Path, n: int = 200, irl: str = "", config: str = CONFIG) -> Path:
    _demos(tmp_path / "demos.npz", n)
    cfg = tmp_path / "irl.toml"
    cfg.write_text(config.format(irl=irl), encoding="utf-8")
    return cfg


def _run(cfg: Path, out: Path) -> int:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return main(parser.parse_args(["--config", str(cfg), "--out", str(out)]))


@pytest.fixture(scope="module")
def solved(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """The 200-transition run: its output folder and the printed line."""
    import contextlib
    import io

    tmp = tmp_path_factory.mktemp("own2d")
    cfg = _setup(tmp)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert _run(cfg, tmp / "out") == 0
    return tmp / "out", buf.getvalue()


# -- 1. generic quadratic features are quadratic forms --------------------------------------------


@pytest.mark.parametrize(
    "fn",
    [
        QuadraticFeatures(),
        QuadraticFeatures(linear=True, constant=True),
        LinearFeatures(constant=True),
        PolynomialFeatures(2, constant=True),
        PolynomialFeatures(1),
        ConcatFeatures(QuadraticFeatures(), LinearFeatures(constant=True)),
    ],
)
def test_generic_quadratic_features_become_the_same_quadratic_forms(fn: Any) -> None:
    rng = np.random.default_rng(3)
    s, a = rng.normal(size=(7, 2)), rng.normal(size=(7, 1))
    forms = as_quadratic_form_features(fn, 2, 1)
    assert isinstance(forms, QuadraticFormFeatures)
    np.testing.assert_allclose(forms(s, a), fn(s, a), rtol=1e-12, atol=1e-12)
    assert len(set(forms.names)) == forms.dim or isinstance(fn, ConcatFeatures)


def test_non_quadratic_features_are_not_rewritten() -> None:
    assert as_quadratic_form_features(PolynomialFeatures(3), 2, 1) is None
    rbf = RBFFeatures(centers=np.zeros((1, 3)), widths=np.ones(1))
    assert as_quadratic_form_features(rbf, 2, 1) is None
    assert as_quadratic_form_features(ConcatFeatures(QuadraticFeatures(), rbf), 2, 1) is None
    names = as_quadratic_form_features(QuadraticFeatures(linear=True, constant=True), 2, 1)
    assert names is not None
    assert names.names == (
        "s0^2",
        "s1^2",
        "a^2",
        "s0*s1",
        "s0*a",
        "s1*a",
        "s0",
        "s1",
        "a",
        "1",
    )


def test_generic_quadratic_reward_is_validated_in_closed_form(solved: tuple[Path, str]) -> None:
    out, printed = solved
    res = json.loads((out / "results.json").read_text())
    assert res["validation"]["method"] == "lqg_riccati_fitted"
    assert "not quadratic forms" not in printed
    assert "not validated" not in printed
    assert res["reward_feature_names"] == ["s0^2", "s1^2", "a^2", "s0*s1", "s0*a", "s1*a"]
    assert res["problem"]["validation"] == "lqg_riccati_fitted"


def test_not_validated_messages_state_the_true_reason() -> None:
    rng = np.random.default_rng(0)
    states = rng.normal(size=(20, 2))
    acts = states @ (-K).T
    forms = as_quadratic_form_features(QuadraticFeatures(), 2, 1)
    assert forms is not None
    common: dict[str, Any] = {
        "theta": -np.ones(6) / 6,
        "gamma": 0.5,
        "value": 1.0,
        "irl_states": states,
        "expert_actions": acts,
    }
    no_dyn = validate_reward(
        **common,
        reward_matrices=np.asarray(forms.matrices),
        dynamics=None,
        dynamics_note="they cannot be fitted to the demonstrations: rank 3 < 4",
    )
    assert no_dyn.method == "unavailable" and not no_dyn.flagged
    assert "not quadratic forms" not in no_dyn.message
    assert "needs linear dynamics s' = A s + B a + c" in no_dyn.message
    assert "rank 3 < 4" in no_dyn.message
    no_forms = validate_reward(
        **common, reward_matrices=None, dynamics=LinearDynamics(A, B, np.zeros(2))
    )
    assert "not quadratic forms" in no_forms.message
    assert "known linear dynamics do not help" in no_forms.message


# -- 2. the "Use it" code of summary.md runs --------------------------------------------------


def _use_it_code(summary: str) -> str:
    m = re.search(r"```python\n(.*?)```", summary, flags=re.S)
    assert m is not None, summary
    return m.group(1)


def _exec_use_it(out: Path, monkeypatch: pytest.MonkeyPatch) -> Any:
    code = _use_it_code((out / "summary.md").read_text())
    env = LQGEnv(A=A, B=B, Q=np.eye(2), R=np.eye(1), dtype=np.float64)
    monkeypatch.chdir(out)
    namespace: dict[str, Any] = {"env": env}
    exec(compile(code, "summary.md", "exec"), namespace)  # the hinted code, as printed
    wrapped = namespace["env"]
    obs, _ = wrapped.reset(seed=0)
    action = np.array([0.3])
    _, reward, _, _, info = wrapped.step(action)
    result = IRLResult.load(out / "irl_result")
    return reward, info, obs, action, result, namespace


def test_use_it_hint_runs_with_quadratic_features(
    solved: tuple[Path, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out, _ = solved
    reward, info, obs, action, result, _ = _exec_use_it(out, monkeypatch)
    assert "original_reward" in info
    want = result.reward_function()(obs.reshape(1, 2), action.reshape(1, 1))
    assert float(reward) == pytest.approx(float(np.asarray(want).reshape(-1)[0]))


def test_use_it_hint_runs_when_the_features_are_not_saved(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Degree-3 polynomials are not quadratic forms: the result does not carry them, and the
    # hint rebuilds them from the config.
    start = [0.0] * 19
    start[3], start[6], start[8] = -0.5, -0.5, -0.5  # -s0², -s1², -a² (order of polynomial)
    config = CONFIG.replace('name = "quadratic"', 'name = "polynomial"\ndegree = 3').replace(
        "start_theta = [-0.5, -0.5, -0.5, 0.0, 0.0, 0.0]", f"start_theta = {start}"
    )
    cfg = _setup(tmp_path, config=config)
    out = run_config(load_config(cfg))
    assert out.result.reward_features is None
    assert _run(cfg, tmp_path / "out") == 0
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "make_features('polynomial', degree=3)" in summary
    reward, info, obs, action, result, ns = _exec_use_it(tmp_path / "out", monkeypatch)
    assert "original_reward" in info
    want = result.reward_function(ns["phi"])(obs.reshape(1, 2), action.reshape(1, 1))
    assert float(reward) == pytest.approx(float(np.asarray(want).reshape(-1)[0]))


# -- 3. advice of a flagged result --------------------------------------------------------------


def test_flagged_advice_depends_on_the_formulation_in_use() -> None:
    rng = np.random.default_rng(1)
    recover = scalar_lqg_irl_problem(0.4, rng=rng)
    literal = scalar_lqg_irl_problem(0.4, rng=np.random.default_rng(1), preset="thesis-literal")
    assert recover.uses_recover_expert and not literal.uses_recover_expert
    # θ = (1, 0) at γ = 0: r₀ = -s² - a², whose greedy policy a = 0 is far from the expert.
    v_lit = literal.validate(np.array([1.0, 0.0]), 0.0, 1.0)
    v_rec = recover.validate(np.array([1.0, 0.0]), 0.0, 1.0)
    assert v_lit.flagged and v_rec.flagged
    assert "use the recover-expert formulation" in v_lit.message
    assert "use the recover-expert formulation" not in v_rec.message
    assert "already in use" in v_rec.message and "grid_refine" in v_rec.message


# -- 4. expert_fit_rms ----------------------------------------------------------------------------


def test_expert_fit_rms_is_the_demonstrations_residual(solved: tuple[Path, str]) -> None:
    out, _ = solved
    data = json.loads((out / "results.json").read_text())["data"]
    assert NOISE / 2 < data["expert_fit_rms"] < 2 * NOISE
    # the fitted expert is in the learner's class (that residual is the separate number)
    assert data["expert_class_rms"] == pytest.approx(0.0, abs=1e-9)
    summary = (out / "summary.md").read_text()
    assert f"on the demonstrations: {data['expert_fit_rms']:.4g}" in summary


# -- 5. too few transitions ---------------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 3, 6])
def test_too_few_transitions_are_refused_up_front(tmp_path: Path, n: int) -> None:
    cfg = _setup(tmp_path, n=n)
    out = tmp_path / "out"
    s = "" if n == 1 else "s"
    msg = (
        f"{n} demonstration transition{s}, but LSTDQ with 10 Q-features ([q_features]) needs "
        "at least 10"
    )
    with pytest.raises(IllConditionedError, match=re.escape(msg)) as err:
        _run(cfg, out)
    assert "lstd_ridge > 0" in str(err.value) and "\n" not in str(err.value)
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("n", [1, 3, 6])
def test_few_transitions_with_a_ridge_are_recorded_and_not_passed(
    tmp_path: Path, n: int, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = _setup(tmp_path, n=n, irl="lstd_ridge = 0.001")
    out = tmp_path / "out"
    if n == 1:
        # the expert fit needs as many states as policy features ([s, 1]: 3)
        with pytest.raises(IllConditionedError, match="1 demonstration transition, but fitting"):
            _run(cfg, out)
        return
    assert _run(cfg, out) == 0
    printed = capsys.readouterr().out
    res = json.loads((out / "results.json").read_text())
    assert res["data"]["lstd_ridge"] == 0.001 and res["data"]["lstd_underdetermined"]
    assert res["config"]["irl"]["lstd_ridge"] == 0.001
    note = f"LSTDQ underdetermined: {n} transitions < 10 Q-features"
    assert note in printed and note in (out / "summary.md").read_text()
    v = res["validation"]
    # never passed as recovering the expert: flagged, or not validated with the true reason
    assert v["flagged"] or v["method"] == "unavailable"
    if v["method"] == "unavailable":
        assert "cannot be fitted to the demonstrations" in v["message"]
    else:
        assert "use the recover-expert formulation" not in v["message"]
