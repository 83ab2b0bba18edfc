"""Tests of ``frugalrl irl --config FILE.toml``: the shipped example end to end, TOML parsing and
validation (each bad input raises a FrugalError naming the key, and nothing is written), the
expert options and the demonstration writer."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from frugalrl.data.io import load_npz
from frugalrl.errors import ConfigError, DataFormatError, FrugalError, ShapeError
from frugalrl.irl import IRLResult
from frugalrl.irl.entry import (
    add_arguments,
    load_config,
    lqg_reward_features,
    main,
    run_config,
    write_scalar_lqg_demo,
)

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "irl_scalar_lqg.toml"

MINIMAL = """
[data]
path = "demo.npz"

[reward_features]
name = "frugalrl.irl.entry:lqg_reward_features"
A = 1.0
B = 1.0
Q = 1.0
R = 1.0

[solver]
n_gammas = 20
n_thetas = 11
"""


def _args(config: Path, out: Path | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    argv = ["--config", str(config)] + (["--out", str(out)] if out else [])
    return parser.parse_args(argv)


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    write_scalar_lqg_demo(tmp_path / "demo.npz")
    return tmp_path


def _write(workdir: Path, text: str) -> Path:
    p = workdir / "irl.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_example_config_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / EXAMPLE.name
    shutil.copy(EXAMPLE, cfg)
    demo = write_scalar_lqg_demo(tmp_path / "irl_scalar_lqg_demo.npz")
    assert load_npz(demo).metadata["horizon"] == 5
    out = tmp_path / "out"
    assert main(_args(cfg, out)) == 0
    assert "γ* = 0" in capsys.readouterr().out
    for name in ("irl_result.json", "irl_result.npz", "results.json", "summary.md"):
        assert (out / name).is_file()
    for name in ("history.png", "landscape.png"):
        assert (out / name).stat().st_size > 1000
    res = json.loads((out / "results.json").read_text())
    # The demonstrated expert is fitted (η^E ≈ -0.575 from noisy actions): the learned reward is
    # the Q feature with a small weight on -s² - a², at γ* = 0 (one-step learning suffices).
    assert res["gamma"] == pytest.approx(0.0, abs=1e-9)
    assert res["theta"][1] > 0.9
    assert res["reward_feature_names"] == ["r0", "Q_goal"]
    assert res["data"]["n_lstd"] == 200 and res["data"]["n_irl"] == 200
    assert res["data"]["expert_eta"][0] == pytest.approx(-0.588, abs=0.03)
    loaded = IRLResult.load(out / "irl_result")
    np.testing.assert_allclose(loaded.theta, res["theta"])
    reward = loaded.reward_function()
    s, a = np.array([[0.5]]), np.array([[-0.3]])
    assert reward.gamma == pytest.approx(0.0, abs=1e-9)
    assert np.isfinite(reward(s, a)).all()
    assert "θ*" in (out / "summary.md").read_text()


def test_minimal_config_defaults_and_output_dir(
    workdir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = load_config(_write(workdir, MINIMAL + '\n[output]\ndir = "from_config"\n'))
    # The recover-expert formulation by default: ψ with linear and constant terms, affine learner.
    assert cfg.features["policy_features"] == {"name": "linear", "constant": True}
    assert cfg.features["q_features"] == {"name": "quadratic", "linear": True, "constant": True}
    assert cfg.irl["M"] == float("inf") and cfg.expert["policy"] == "fit"
    json.dumps(cfg.to_dict())  # JSON-able (inf as a string)
    out = run_config(cfg)
    assert out.grid is not None and out.grid.values.shape == (20, 11)
    assert out.info["expert_in_learner_class"]
    # Validated on dynamics fitted to the demonstrations (s' = s + a, noise-free): recovered.
    v = out.result.validation
    assert v is not None and v.method == "lqg_riccati_fitted" and not v.flagged
    assert v.gain_error is not None and v.gain_error < 0.05
    monkeypatch.chdir(workdir)  # [output] dir is relative to the working directory
    assert main(_args(workdir / "irl.toml", None)) == 0
    assert (workdir / "from_config" / "results.json").is_file()


def test_gradient_method_with_start_and_explicit_expert(workdir: Path) -> None:
    text = MINIMAL.replace(
        "[solver]\n",
        '[solver]\nmethod = "gradient"\nstart_theta = [0.5, 0.5]\n'
        "start_gamma = 0.3\nmax_iter = 50\n",
    )
    text += "\n[expert]\neta = [-0.5884, 0.0]\n"
    out = run_config(load_config(_write(workdir, text)))
    assert out.grid is None
    assert out.result.start_points[0].tolist() == [0.5, 0.5, 0.3]
    assert out.info["expert"] == "given parameters"
    assert out.result.value < out.result.history.value[0]  # the outer loop descended


def test_expert_as_a_callable(workdir: Path) -> None:
    # numpy.negative is a batched policy a = -s (inside the learner's class, η = -1).
    out = run_config(
        load_config(_write(workdir, MINIMAL + '\n[expert]\npolicy = "numpy:negative"\n'))
    )
    assert out.info["expert"] == "callable numpy:negative"
    np.testing.assert_allclose(out.info["expert_eta"], [-1.0, 0.0], atol=1e-12)
    bad = MINIMAL + '\n[expert]\npolicy = "numpy:negative"\nkwargs = {bogus = 1}\n'
    with pytest.raises(ConfigError, match="kwargs do not fit"):
        run_config(load_config(_write(workdir, bad)))
    with pytest.raises(ConfigError, match="has no attribute"):
        run_config(load_config(_write(workdir, MINIMAL + '\n[expert]\npolicy = "numpy:nope"\n')))
    with pytest.raises(FrugalError, match="expert"):
        run_config(load_config(_write(workdir, MINIMAL + '\n[expert]\npolicy = "numpy:sum"\n')))


@pytest.mark.parametrize(
    ("extra", "error", "match"),
    [
        ("\n[bogus]\nx = 1\n", ConfigError, "unknown section or key 'bogus'"),
        ("\n[irl]\nc3 = 0.1\n", ConfigError, r"unknown key 'c3' in \[irl\]"),
        ('\n[irl]\nc1 = "small"\n', ConfigError, r"\[irl\] c1 must be a number"),
        ("\n[irl]\nc1 = -1.0\n", ConfigError, r"\[irl\] c1 must be > 0"),
        ('\n[irl]\nM = "infinity"\n', ConfigError, r'\[irl\] M must be a number or "inf"'),
        ("\n[irl]\nN = true\n", ConfigError, r"\[irl\] N must be an integer"),
        ("\n[irl]\ngamma_max = 1.0\n", ConfigError, "gamma_max must be < 1"),
        ('\n[irl]\naggregate = "median"\n', ConfigError, "aggregate must be one of"),
        ('\n[irl]\ntheta_set = "ball"\n', ConfigError, "no default grid on a ball"),
        ('\n[expert]\neta = [1, "a"]\n', ConfigError, r"\[expert\] eta\[1\]"),
        ("\n[expert]\nkwargs = {a = 1}\n", ConfigError, "kwargs only go with"),
    ],
)
def test_bad_config_values(workdir: Path, extra: str, error: type[Exception], match: str) -> None:
    # Sections may not repeat in TOML: merge the extra section into MINIMAL's.
    text = MINIMAL
    head = extra.strip().splitlines()[0]
    if head in text:
        text = text.replace(head + "\n", extra.strip() + "\n", 1)
    else:
        text += extra
    with pytest.raises(error, match=match):
        load_config(_write(workdir, text))


def test_config_file_problems(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[data\npath = 1", encoding="utf-8")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)
    bad.write_text('[q_features]\nname = "quadratic"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"\[data\] section"):
        load_config(bad)
    bad.write_text('[data]\npath = "x.npz"\n[q_features]\nname = "quadratic"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"\[reward_features\] section"):
        load_config(bad)
    bad.write_text('[data]\n[q_features]\nname = "q"\n[reward_features]\nname = "q"\n')
    with pytest.raises(ConfigError, match=r"\[data\] needs the key 'path'"):
        load_config(bad)


def test_bad_inputs_write_nothing(workdir: Path) -> None:
    out = workdir / "out"
    # Missing data file.
    cfg = _write(workdir, MINIMAL.replace("demo.npz", "nowhere.npz"))
    with pytest.raises(DataFormatError, match="no such file"):
        main(_args(cfg, out))
    assert not out.exists()
    # Reward features of a 2-D system on 1-D demonstrations.
    text = MINIMAL.replace(
        "A = 1.0\nB = 1.0\nQ = 1.0\nR = 1.0",
        "A = [[1.0, 0.1], [0.0, 1.0]]\nB = [[0.0], [1.0]]\nQ = [[1.0, 0.0], [0.0, 1.0]]\nR = 1.0\n"
        "goal = [0.0, 0.0]",
    )
    with pytest.raises(ShapeError, match=r"\[reward_features\] does not fit the data"):
        main(_args(_write(workdir, text), out))
    assert not out.exists()
    # An unknown feature name.
    with pytest.raises(ConfigError, match=r"\[q_features\] unknown features 'cubic'"):
        main(_args(_write(workdir, MINIMAL + '\n[q_features]\nname = "cubic"\n'), out))
    # Explicit expert parameters of the wrong size.
    with pytest.raises(ShapeError, match=r"\[expert\] eta has 3 entries"):
        main(_args(_write(workdir, MINIMAL + "\n[expert]\neta = [1.0, 2.0, 3.0]\n"), out))
    # A file that is not a dataset.
    (workdir / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(DataFormatError, match=r"not an \.npz"):
        main(_args(_write(workdir, MINIMAL.replace("demo.npz", "junk.npz")), out))
    # minari: without an id.
    with pytest.raises(ConfigError, match="needs a dataset id"):
        main(_args(_write(workdir, MINIMAL.replace('"demo.npz"', '"minari:"')), out))
    assert not out.exists()


def test_demo_writer_is_deterministic(tmp_path: Path) -> None:
    a = load_npz(write_scalar_lqg_demo(tmp_path / "a.npz", seed=3)).data
    b = load_npz(write_scalar_lqg_demo(tmp_path / "b.npz", seed=3)).data
    c = load_npz(write_scalar_lqg_demo(tmp_path / "c.npz", seed=4)).data
    np.testing.assert_array_equal(a.obs, b.obs)
    np.testing.assert_array_equal(a.acts, b.acts)
    assert not np.array_equal(a.obs, c.obs)
    assert len(a) == 200 and np.all(np.abs(a.obs[:40]) <= 1)
    # Actions are the expert's plus N(0, 0.05²) noise.
    resid = a.acts[:, 0] + 0.58840335 * a.obs[:, 0]
    assert 0.03 < float(np.std(resid)) < 0.07


def test_lqg_reward_features_is_a_feature_map() -> None:
    phi = lqg_reward_features(A=1.0, B=1.0, Q=1.0, R=1.0, goal=0.0)
    assert phi.out_dim(1, 1) == 2 and phi.names == ("r0", "Q_goal")
    s, a = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    np.testing.assert_allclose(phi(s, a)[:, 0], [-1.0, -1.0])
