"""Tests of ``frugalrl irl --config FILE.toml``: the shipped example end to end, TOML parsing and
validation (each bad input raises a FrugalError naming the key, and nothing is written), the
expert options and the demonstration writer."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frugalrl.data.io import load_npz
from frugalrl.errors import ConfigError, DataFormatError, FrugalError, ShapeError
from frugalrl.irl import IRLResult
from frugalrl.irl.entry import (
    add_arguments,
    check_out_dir,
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
    summary = (out / "summary.md").read_text()
    assert "θ*" in summary
    # the step count is not called "iterations" beside the iteration cap (issue 18)
    assert f"| outer loop | {loaded.n_iterations} accepted steps" in summary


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
        load_config(
            _write(workdir, MINIMAL + '\n[expert]\npolicy = "numpy:negative"\n'), allow_import=True
        )
    )
    assert out.info["expert"] == "callable numpy:negative"
    np.testing.assert_allclose(out.info["expert_eta"], [-1.0, 0.0], atol=1e-12)
    bad = MINIMAL + '\n[expert]\npolicy = "numpy:negative"\nkwargs = {bogus = 1}\n'
    with pytest.raises(ConfigError, match="kwargs do not fit"):
        run_config(load_config(_write(workdir, bad), allow_import=True))
    with pytest.raises(ConfigError, match="has no attribute"):
        cfg = _write(workdir, MINIMAL + '\n[expert]\npolicy = "numpy:nope"\n')
        run_config(load_config(cfg, allow_import=True))
    with pytest.raises(FrugalError, match="expert"):
        cfg = _write(workdir, MINIMAL + '\n[expert]\npolicy = "numpy:sum"\n')
        run_config(load_config(cfg, allow_import=True))


@pytest.mark.parametrize(
    ("extra", "error", "match"),
    [
        ("\n[bogus]\nx = 1\n", ConfigError, "unknown section or key 'bogus'"),
        ("\n[irl]\nc3 = 0.1\n", ConfigError, r"unknown key 'c3' in \[irl\]"),
        ('\n[irl]\nc1 = "small"\n', ConfigError, r"\[irl\] c1: must be a number"),
        ("\n[irl]\nc1 = -1.0\n", ConfigError, r"\[irl\] c1: must be > 0"),
        ('\n[irl]\nM = "lots"\n', ConfigError, r"\[irl\] M: must be a number"),
        ("\n[irl]\nM = 0\n", ConfigError, r"\[irl\] M: must be > 0"),
        ("\n[irl]\nN = true\n", ConfigError, r"\[irl\] N: must be a number, not true"),
        ("\n[irl]\nN = -1\n", ConfigError, r"\[irl\] N: must be >= 0"),
        ("\n[irl]\ngamma_max = 1.0\n", ConfigError, "gamma_max: must be < 1"),
        ("\n[irl]\nc1 = nan\n", ConfigError, "c1: must be a number, got NaN"),
        ("\n[irl]\nc1 = inf\n", ConfigError, "c1: must be a finite number"),
        ('\n[irl]\naggregate = "median"\n', ConfigError, "aggregate: must be one of"),
        ("\n[solver]\nn_starts = 0\n", ConfigError, r"\[solver\] n_starts: must be >= 1"),
        ("\n[solver]\nmax_iter = 1e12\n", ConfigError, "max_iter: must be <= 100_000"),
        ("\n[solver]\nn_restarts = 10_000_000\n", ConfigError, "--allow-large"),
        ("\n[solver]\nstart_gamma = 1.5\n", ConfigError, "start_gamma: must be < 1"),
        ("\n[solver]\nseed = -1\n", ConfigError, r"\[solver\] seed: must be >= 0"),
        ("\n[data]\nirl_states = 3\n", ConfigError, r"\[data\] irl_states: must be a string"),
        ("\n[data]\nmax_irl_states = 1e9\n", ConfigError, "max_irl_states: must be <="),
        ('\n[expert]\neta = [1, "a"]\n', ConfigError, r"\[expert\] eta\[1\]: must be a number"),
        ("\n[expert]\neta = []\n", ConfigError, r"\[expert\] eta: .*at least 1"),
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


def test_library_homes_are_re_exported() -> None:
    """Issue 20: the feature factory and the demonstration writer live in library modules
    (``irl.lqg_features``, ``irl.demos``); ``irl.entry`` re-exports them, ``frugalrl.irl`` the
    feature factory (the demo writer only with a warning: it is not in its curated API)."""
    import frugalrl.irl as irl
    import frugalrl.irl.entry as entry
    from frugalrl.irl import demos, lqg_features

    assert entry.lqg_reward_features is lqg_features.lqg_reward_features is irl.lqg_reward_features
    assert entry.LQGRewardFeatures is lqg_features.LQGRewardFeatures is irl.LQGRewardFeatures
    assert entry.write_scalar_lqg_demo is demos.write_scalar_lqg_demo
    with pytest.warns(DeprecationWarning, match="frugalrl.irl.demos"):
        assert irl.write_scalar_lqg_demo is demos.write_scalar_lqg_demo


def test_lqg_reward_features_is_a_feature_map() -> None:
    phi = lqg_reward_features(A=1.0, B=1.0, Q=1.0, R=1.0, goal=0.0)
    assert phi.out_dim(1, 1) == 2 and phi.names == ("r0", "Q_goal")
    s, a = np.array([[1.0], [0.0]]), np.array([[0.0], [1.0]])
    np.testing.assert_allclose(phi(s, a)[:, 0], [-1.0, -1.0])


# -- safe loading, --out refusal, seeds, --show-config, fuzz ------------------------------------


FAST = MINIMAL.replace("n_gammas = 20\nn_thetas = 11", "n_gammas = 5\nn_thetas = 5\nmax_iter = 3")


def _cli(*argv: str) -> int:
    from frugalrl.cli import main as cli_main

    return cli_main(["irl", *argv])


def test_import_paths_need_allow_import_and_nothing_is_imported_or_written(
    workdir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    marker = workdir / "pwned.txt"
    (workdir / "evil_irl_mod.py").write_text(
        f"open({str(marker)!r}, 'w').close()\ndef policy(s):\n    return -s\n"
    )
    monkeypatch.syspath_prepend(str(workdir))
    out = workdir / "out"
    os_system = MINIMAL + f'\n[q_features]\nname = "os:system"\ncommand = "touch {marker}"\n'
    cases = {
        "q_features": os_system,
        "expert": FAST + '\n[expert]\npolicy = "evil_irl_mod:policy"\n',
        "nested": MINIMAL
        + '\n[q_features]\nname = "concat"\nparts = [{name = "evil_irl_mod:policy", dim = 1}]\n',
    }
    for text in cases.values():
        assert _cli("--config", str(_write(workdir, text)), "--out", str(out)) == 2
        err = capsys.readouterr().err
        assert "is an import path" in err and "--allow-import" in err and err.count("\n") == 1
    assert not marker.exists() and not out.exists()
    assert "evil_irl_mod" not in sys.modules
    # With --allow-import the user's expert module is imported (and runs its code).
    cfg = _write(workdir, cases["expert"])
    assert _cli("--config", str(cfg), "--out", str(out), "--allow-import") == 0
    assert marker.exists() and (out / "results.json").is_file()
    assert json.loads((out / "results.json").read_text())["command"] == "frugalrl irl"
    check_out_dir(out, force=False)  # a previous output: a rerun into it is allowed


@pytest.fixture
def solved(monkeypatch: pytest.MonkeyPatch) -> list[tuple[Any, Path]]:
    """Stub the solve and the writer of ``frugalrl irl``: records (config, out folder)."""
    import frugalrl.irl.entry as entry

    calls: list[tuple[Any, Path]] = []
    monkeypatch.setattr(entry, "run_config", lambda cfg, **_: cfg)

    def fake_write(cfg: Any, out: Any, out_dir: Path) -> list[Path]:
        calls.append((cfg, out_dir))
        return []

    monkeypatch.setattr(entry, "write_outputs", fake_write)
    monkeypatch.setattr(entry, "_print_result", lambda out, out_dir: None)
    return calls


def test_out_refuses_a_foreign_folder_without_force(
    workdir: Path, solved: list[tuple[Any, Path]], capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = str(_write(workdir, FAST))
    foreign = workdir / "mine"
    foreign.mkdir()
    (foreign / "results.json").write_text('{"precious": true}')
    assert _cli("--config", cfg, "--out", str(foreign)) == 2
    assert "not a frugalrl irl output" in capsys.readouterr().err
    assert json.loads((foreign / "results.json").read_text()) == {"precious": True}
    a_file = workdir / "afile"
    a_file.write_text("x")
    assert _cli("--config", cfg, "--out", str(a_file)) == 2
    assert "is not a folder" in capsys.readouterr().err
    assert _cli("--config", cfg, "--out", "") == 2
    assert "--out must not be empty" in capsys.readouterr().err
    assert solved == []  # refused before solving
    # An empty folder, a previous frugalrl irl output and --force are accepted.
    previous = workdir / "previous"
    previous.mkdir()
    (previous / "results.json").write_text('{"command": "frugalrl irl"}')
    (workdir / "empty").mkdir()
    for argv in (["--out", str(workdir / "empty")], ["--out", str(previous)]):
        assert _cli("--config", cfg, *argv) == 0
    assert _cli("--config", cfg, "--out", str(foreign), "--force") == 0
    assert [d for _, d in solved] == [workdir / "empty", previous, foreign]


def test_seed_vocabulary_and_show_config(
    workdir: Path, solved: list[tuple[Any, Path]], capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = str(_write(workdir, FAST + "\n[irl]\nc1 = 0.02\n"))
    assert _cli("--config", cfg, "--show-config", "--seeds", "2") == 0
    text = capsys.readouterr().out
    assert "c1: float, > 0, finite = 0.02  [default 0.01]" in text
    assert "      Constant c of ε₁ (3.52)." in text
    assert "n_gammas: int, >= 2, <= 10_000 (size bound) = 5  [default 100]" in text
    assert "[q_features] name = 'quadratic'" in text and "seeds" in text
    assert solved == []
    out = workdir / "multi"
    assert _cli("--config", cfg, "--out", str(out), "--seed-list", "3,5") == 0
    assert [d for _, d in solved] == [out / "seed=3", out / "seed=5"]
    assert [(c.data["seed"], c.solver["seed"]) for c, _ in solved] == [(3, 3), (5, 5)]
    assert _cli("--config", cfg, "--out", str(workdir / "one"), "--seeds", "1") == 0
    assert solved[-1][1] == workdir / "one" and solved[-1][0].solver["seed"] == 0
    for bad, match in [("--seed-list=-1", "seeds must lie in"), ("--seeds=0", "--seeds must")]:
        assert _cli("--config", cfg, "--out", str(workdir / "bad"), bad) == 2
        assert match in capsys.readouterr().err
    assert not (workdir / "bad").exists()


def test_size_bounds_and_allow_large(workdir: Path) -> None:
    text = MINIMAL.replace("n_gammas = 20", "n_gammas = 20_000")
    with pytest.raises(ConfigError, match=r"\[solver\] n_gammas: must be <= 10_000"):
        load_config(_write(workdir, text))
    assert load_config(_write(workdir, text), allow_large=True).solver["n_gammas"] == 20_000


class AcceptedError(Exception):
    """Raised by the stubbed solver: the config passed validation."""


_SECTION_KEYS = {
    "data": ["irl_states", "max_irl_states", "seed", "bogus"],
    "expert": ["policy", "eta", "kwargs"],
    "irl": ["N", "M", "c1", "c2", "gamma_max", "aggregate", "theta_set", "lstd_ridge"],
    "solver": ["method", "n_thetas", "n_starts", "max_iter", "start_gamma", "start_theta"],
    "q_features": ["name", "linear"],
}


def _toml(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if value != value else repr(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, str):
        return json.dumps(value)
    return str(value)


_TOML_VALUES = st.one_of(
    st.booleans(),
    st.integers(-(10**13), 10**13),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=10),
    st.sampled_from(["fit", "inf", "sum", "mean", "ball", "gradient", "numpy:negative", "data"]),
    st.lists(st.floats(-2, 2), max_size=3),
)


_FIXTURES_OK = [HealthCheck.function_scoped_fixture]


@settings(max_examples=40, deadline=None, suppress_health_check=_FIXTURES_OK)
@given(
    edits=st.lists(
        st.tuples(
            st.sampled_from(sorted(_SECTION_KEYS)).flatmap(
                lambda sec: st.tuples(st.just(sec), st.sampled_from(_SECTION_KEYS[sec]))
            ),
            _TOML_VALUES,
        ),
        min_size=1,
        max_size=3,
        unique_by=lambda e: e[0],
    ),
    junk=st.sampled_from(["", "\n[[data]]\n", "\n= 1\n", "\nstray = 1\n"]),
)
def test_fuzz_irl_config_gives_success_or_a_one_line_error(
    edits: list[tuple[tuple[str, str], Any]],
    junk: str,
    workdir: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import frugalrl.irl.entry as entry

    sections: dict[str, list[str]] = {}
    for (sec, key), value in edits:
        sections.setdefault(sec, []).append(f"{key} = {_toml(value)}")
    text = MINIMAL
    for sec, lines in sections.items():
        head = f"[{sec}]\n"
        body = "\n".join(lines) + "\n"
        if head in text:  # drop MINIMAL's own values of the fuzzed keys (TOML keys are unique)
            for line in lines:
                key = line.split(" = ")[0]
                text = "\n".join(t for t in text.split("\n") if not t.startswith(f"{key} = "))
            text = text.replace(head, head + body, 1)
        else:
            text += f"\n{head}{body}"
    text += junk
    out = workdir / "fuzz-out"

    def fake_run_config(cfg: Any, **_: Any) -> Any:
        raise AcceptedError

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(entry, "run_config", fake_run_config)
        capsys.readouterr()
        try:
            code = _cli("--config", str(_write(workdir, text)), "--out", str(out))
        except AcceptedError:
            return
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("frugalrl: error: ") and err.count("\n") == 1, err
    assert not out.exists()


def test_grid_refine_on_a_ball_is_refused_and_auto_picks_the_set_and_method(
    workdir: Path,
) -> None:
    text = MINIMAL.replace("[solver]\n", '[solver]\nmethod = "grid_refine"\n', 1)
    with pytest.raises(ConfigError, match="no default grid on a ball"):
        load_config(_write(workdir, text + '\n[irl]\ntheta_set = "ball"\n'))
    thesis = load_config(_write(workdir, MINIMAL))  # lqg_reward features: the thesis's setting
    assert (thesis.irl["theta_set"], thesis.solver["method"]) == ("simplex", "grid_refine")
    generic = MINIMAL.split("[reward_features]")[0] + '[reward_features]\nname = "quadratic"\n'
    auto = load_config(_write(workdir, generic))
    assert (auto.irl["theta_set"], auto.solver["method"]) == ("ball", "gradient")
