"""The ``frugalrl transfer`` entry point end to end on tiny files, its --set parsing, and every
kind of bad input (each a FrugalError raised before anything is written)."""

from __future__ import annotations

import argparse
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frugalrl.data import TripletNormalizer, Triplets, load_npz, save_npz
from frugalrl.errors import (
    ConfigError,
    DataFormatError,
    EmptyDataError,
    FrugalError,
    ParameterError,
)
from frugalrl.models import load_predictor
from frugalrl.transfer import load_mapping
from frugalrl.transfer.entry import (
    add_arguments,
    gaan_config_from_overrides,
    load_domain,
    main,
    run_transfer,
)

TINY = {
    "autoencoder.epochs": "1",
    "adversarial_iterations": "1",
    "transition.train.epochs": "2",
    "discriminator_pretrain.epochs": "1",
    "discriminator_adversarial.epochs": "1",
}


def _linear(n: int, obs_dim: int, rng: np.random.Generator, scale: float = 1.0) -> Triplets:
    s = rng.uniform(-scale, scale, (n, obs_dim))
    a = rng.uniform(-1, 1, (n, 1))
    return Triplets(s, a, 0.9 * s + 0.1 * a)


@pytest.fixture
def files(tmp_path: Path, rng: np.random.Generator) -> dict[str, Path]:
    paths = {
        "src_a": tmp_path / "pend.npz",
        "src_b": tmp_path / "cart.npz",
        "target": tmp_path / "car.npz",
    }
    save_npz(paths["src_a"], _linear(90, 3, rng, scale=5.0))
    # a source saved normalized, with its normalizer (the save_npz convention)
    raw_b = _linear(70, 4, rng, scale=3.0)
    norm_b = TripletNormalizer.from_data(raw_b)
    save_npz(paths["src_b"], norm_b.transform(raw_b), normalizer=norm_b)
    save_npz(paths["target"], _linear(40, 2, rng, scale=2.0))
    return paths


def test_end_to_end_writes_mappings_synthetic_data_and_report(
    files: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    report = run_transfer(
        [files["src_a"], files["src_b"]], files["target"], out, overrides=TINY, seed=3
    )
    t = report["target"]
    assert (t["train_rows"], t["validation_rows"], t["held_out_rows"]) == (24, 8, 8)
    assert t["split"] == "trailing blocks of one trajectory"
    assert [s["name"] for s in report["sources"]] == ["pend", "cart"]
    assert report["sources"][1]["normalizer_source"] == "saved with the data"
    labels = set(report["errors"])
    only = {
        "persistence",
        "linear LS",
        "target only [mlp]",
        "target only [mlp_delta]",
        "target only [linear_residual]",
        "target only [ensemble]",
    }
    mixes = {
        f"target + {s} [{k}]" for s in ("pend", "cart", "all sources") for k in ("mlp", "mlp_delta")
    }
    priors = {f"gaan({s}) model + linear correction" for s in ("pend", "cart")}
    assert labels == only | mixes | priors  # other spaces: no same-space methods
    assert report["methods"] == ["gaan", "mapping-residual"]
    assert set(report["outputs"]["candidates"]) == labels
    cov = report["gaan_diagnostics"]["pend"]["mapped_coverage_first_last"]
    assert cov is not None and all(c >= 0 for c in cov)
    assert "coverage of the target's state range" in (out / "summary.md").read_text()
    assert report["errors"]["linear LS"]["median"] < 1e-12  # the data are exactly affine
    # The choice is made on validation data: the affine model wins there.
    assert report["validation_errors"]["linear LS"]["median"] < 1e-12
    exact = {"linear LS", "target only [linear_residual]"}  # both fit affine data exactly
    assert report["recommended_model"] in exact and report["best_target_only"] in exact
    assert report["best_transfer"] in mixes | priors
    v = report["transfer_verdict"]["held_out"]
    assert v["helped"] is False and report["transfer_helped"] is False
    assert report["uniform_box"]["used"] is False
    assert set(report["beats_persistence"]) == labels - {"persistence", "linear LS"}
    s_ci = report["errors"]["target only [mlp]"]
    assert s_ci["median_ci_lo"] <= s_ci["median"] <= s_ci["median_ci_hi"]
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["errors"] == report["errors"]
    summary = (out / "summary.md").read_text()
    assert "persistence" in summary and "linear LS" in summary
    assert "transfer did NOT help" in summary and "Recommended model" in summary
    assert (out / "errors.png").stat().st_size > 1000

    syn = load_npz(out / "synthetic.npz")
    assert isinstance(syn.data, Triplets) and len(syn.data) == 90 + 70
    assert (syn.data.obs_dim, syn.data.act_dim) == (2, 1)
    assert isinstance(syn.normalizer, TripletNormalizer)
    assert syn.metadata["rows_per_source"] == [90, 70] and syn.metadata["normalized"] is True
    mapping = load_mapping(out / "mappings" / "pend")
    mapped = mapping.to_target(load_npz(files["src_a"]).data)  # type: ignore[arg-type]
    assert (mapped.obs_dim, mapped.act_dim) == (2, 1)
    model = load_predictor(out / "model", obs_dim=2, act_dim=1)
    assert model.spec.kind in ("linear", "linear_residual") and model.normalizer is not None
    raw = load_npz(files["target"]).data
    assert isinstance(raw, Triplets)
    # The bundle predicts in the data's own units, with its normalizer.
    np.testing.assert_allclose(model.predict(raw.obs, raw.acts), raw.next_obs, atol=1e-6)
    assert not list(out.rglob("*.tmp"))

    again = run_transfer(
        [files["src_a"], files["src_b"]],
        files["target"],
        tmp_path / "again",
        overrides=TINY,
        seed=3,
    )
    assert again["errors"] == report["errors"]  # same seed, same result


def test_cli_arguments_and_main(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = argparse.ArgumentParser(prog="frugalrl transfer")
    add_arguments(parser)
    argv = ["--source", str(files["src_a"]), "--target", str(files["target"])]
    argv += ["--out", str(tmp_path / "cli"), "--seed-list", "1", "--held-out", "0.25"]
    argv += ["--no-progress"]
    for k, v in TINY.items():
        argv += ["--set", f"{k}={v}"]
    args = parser.parse_args(argv)
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "held-out median error" in printed and "target + pend [mlp]" in printed
    assert "recommended (chosen on validation)" in printed
    report = json.loads((tmp_path / "cli" / "results.json").read_text())
    assert report["held_out_fraction"] == 0.25 and report["target"]["held_out_rows"] == 10
    assert not any("all sources" in k for k in report["errors"])  # one source: no pool


def test_set_overrides_reach_nested_fields() -> None:
    cfg = gaan_config_from_overrides(
        {
            "autoencoder.epochs": "5",
            "lambda_d": "2.5",
            "network.branch_hidden": "16,32",
            "transition.predict_delta": "true",
            "pretrain_negatives": "box",
        }
    )
    assert cfg.autoencoder.epochs == 5 and cfg.lambda_d == 2.5
    assert cfg.network.branch_hidden == (16, 32)
    assert cfg.transition.predict_delta is True and cfg.pretrain_negatives == "box"
    assert cfg.autoencoder.lr == 0.00256  # untouched fields keep Table 4.2's values


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"epochs": "3"}, "unknown config field 'epochs' of GAANConfig"),
        ({"autoencoder": "3"}, "is a group; set one of its fields: autoencoder.batch_size"),
        ({"autoencoder.epochs": "2.5"}, "autoencoder.epochs: must be an integer"),
        ({"lambda_d": "nan"}, "lambda_d: must be a number, got NaN"),
        ({"lambda_d": "inf"}, "lambda_d: must be a finite number"),
        ({"lambda_d": "-inf"}, "lambda_d: must be >= 0"),
        ({"device": "bogus"}, "'bogus' is not a torch device"),
        ({"transition.device": "cuda:x"}, "not a torch device"),
        ({"network.branch_hidden": "1000000000"}, r"network.branch_hidden\[0\]: must be <= 4_096"),
        ({"network.branch_hidden": ""}, "branch_hidden"),
        ({"adversarial_iterations": "1e12"}, "adversarial_iterations: must be <= 100_000"),
        ({"autoencoder.batch_size": "0"}, "autoencoder.batch_size: must be >= 1"),
        ({"transition.predict_delta": "maybe"}, "true or false"),
        ({"network.branch_hidden": "a,b"}, "must be an integer"),
        ({"autoencoder.epochs": "-1"}, "epochs"),
        ({"pretrain_negatives": "nope"}, "pretrain_negatives"),
    ],
)
def test_bad_set_overrides(overrides: dict[str, str], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        gaan_config_from_overrides(overrides)


def _rewrite(path: Path, **changes: np.ndarray) -> None:
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays.update(changes)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _bad_inputs(files: dict[str, Path], tmp_path: Path) -> dict[str, tuple[type, str, Path]]:
    rng = np.random.default_rng(0)
    nan = tmp_path / "nan.npz"
    save_npz(nan, _linear(20, 2, rng))
    obs = load_npz(nan).data.obs.copy()  # type: ignore[union-attr]
    obs[3, 1] = np.nan
    _rewrite(nan, obs=obs)
    empty = tmp_path / "empty.npz"
    save_npz(empty, Triplets(np.zeros((0, 2)), np.zeros((0, 1)), np.zeros((0, 2))))
    mismatched = tmp_path / "mismatched.npz"
    other = TripletNormalizer.from_data(_linear(20, 2, rng))
    save_npz(mismatched, _linear(20, 3, rng))  # save_npz refuses a mismatched normalizer
    _rewrite(mismatched, normalizer_json=np.array(json.dumps(other.to_dict())))
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"definitely not a dataset")
    truncated = tmp_path / "truncated.npz"
    data = files["src_a"].read_bytes()
    truncated.write_bytes(data[: len(data) // 2])
    return {
        "nan": (DataFormatError, "NaN|finite", nan),
        "empty": (EmptyDataError, "no rows", empty),
        "mismatched": (DataFormatError, "normalizer is for 2 state", mismatched),
        "corrupt": (DataFormatError, "not an .npz", corrupt),
        "truncated": (DataFormatError, "corrupt or truncated|not a readable", truncated),
        "missing": (DataFormatError, "no such file", tmp_path / "missing.npz"),
    }


@pytest.mark.parametrize("case", ["nan", "empty", "mismatched", "corrupt", "truncated", "missing"])
@pytest.mark.parametrize("role", ["source", "target"])
def test_bad_files_raise_before_anything_is_written(
    files: dict[str, Path], tmp_path: Path, case: str, role: str
) -> None:
    error, match, bad = _bad_inputs(files, tmp_path)[case]
    out = tmp_path / "out"
    sources = [files["src_a"], bad] if role == "source" else [files["src_a"]]
    target = bad if role == "target" else files["target"]
    with pytest.raises(error, match=match) as info:
        run_transfer(sources, target, out, overrides=TINY)
    assert isinstance(info.value, FrugalError)
    assert "\n" not in str(info.value)  # the CLI prints it as one line
    assert not out.exists()


def test_bad_arguments(files: dict[str, Path], tmp_path: Path, rng: np.random.Generator) -> None:
    out = tmp_path / "out"
    with pytest.raises(EmptyDataError, match="at least one --source"):
        run_transfer([], files["target"], out)
    with pytest.raises(ParameterError, match="list"):
        run_transfer(str(files["src_a"]), files["target"], out)  # type: ignore[arg-type]
    for frac in (0.0, 1.0, float("nan")):
        with pytest.raises(ParameterError, match="held_out_fraction"):
            run_transfer([files["src_a"]], files["target"], out, held_out_fraction=frac)
    with pytest.raises(ParameterError, match="seed"):
        run_transfer([files["src_a"]], files["target"], out, seed=-1)
    one = tmp_path / "one.npz"
    save_npz(one, _linear(1, 2, rng))
    with pytest.raises(EmptyDataError, match="too few"):
        run_transfer([files["src_a"]], one, out)
    a_file = tmp_path / "file.txt"
    a_file.write_text("x")
    with pytest.raises(ParameterError, match="not a folder"):
        run_transfer([files["src_a"]], files["target"], a_file)
    with pytest.raises(ConfigError, match="unknown config field 'bogus' of GAANConfig"):
        run_transfer([files["src_a"]], files["target"], out, overrides={"bogus": "1"})
    with pytest.raises(ParameterError, match="Minari dataset id"):
        load_domain("minari:", role="source 1")
    assert not out.exists()


def test_unpickled_object_arrays_are_refused(files: dict[str, Path], tmp_path: Path) -> None:
    bad = tmp_path / "pickled.npz"
    with zipfile.ZipFile(files["target"]) as zf, zipfile.ZipFile(bad, "w") as out:
        for item in zf.infolist():
            out.writestr(item, zf.read(item.filename))
    _rewrite(bad, obs=np.array([object()], dtype=object))
    with pytest.raises(DataFormatError, match="pickle"):
        load_domain(bad, role="target")


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_minari_source(
    files: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("minari")
    pytest.importorskip("h5py")
    import gymnasium as gym

    from frugalrl.data import collect, to_minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    env = gym.make("Pendulum-v1")
    trajs = collect(env, n_steps=60, rng=np.random.default_rng(0), max_episode_steps=30)
    to_minari(trajs, "frugaltest/pendulum-v0", env=env, algorithm_name="random", author="t")
    report = run_transfer(
        ["minari:frugaltest/pendulum-v0"], files["target"], tmp_path / "out", overrides=TINY
    )
    src = report["sources"][0]
    assert src["name"] == "frugaltest-pendulum-v0" and src["rows"] == 60 and src["obs_dim"] == 3


# -- the config layer through the CLI: --config, --show-config, seeds, fuzz ---------------------


def _cli(*argv: str) -> int:
    from frugalrl.cli import main as cli_main

    return cli_main(["transfer", *argv])


@pytest.fixture
def recorded(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """Stub run_transfer (the fit): records its arguments, writes nothing."""
    import frugalrl.transfer.entry as entry

    calls: list[dict[str, Any]] = []

    def fake(sources: Any, target: Any, out: Any, **kwargs: Any) -> dict[str, Any]:
        calls.append({"out": Path(out), **kwargs})
        return {
            "errors": {"persistence": {"median": 1.0}},
            "best_model": "x",
            "recommended_model": "x",
            "transfer_verdict": {},
            "seconds": 0.0,
        }

    monkeypatch.setattr(entry, "run_transfer", fake)
    return calls


def test_transfer_config_file_show_config_and_seeds(
    files: dict[str, Path],
    tmp_path: Path,
    recorded: list[dict[str, Any]],
    capsys: pytest.CaptureFixture[str],
) -> None:
    toml = tmp_path / "gaan.toml"
    toml.write_text(
        "adversarial_iterations = 3\n[autoencoder]\nepochs = 7\n[network]\nbranch_hidden = [8]\n"
    )
    assert _cli("--config", str(toml), "--set", "autoencoder.epochs=9", "--show-config") == 0
    text = capsys.readouterr().out
    assert "autoencoder.epochs: int, >= 0, <= 100_000 (size bound) = 9  [default 68]" in text
    assert "adversarial_iterations: int" in text and "= 3  [default 20]" in text
    assert "    Weight λ_D of the adversarial term" in text
    assert recorded == []
    data = ["--source", str(files["src_a"]), "--target", str(files["target"])]
    out = tmp_path / "o"
    assert _cli(*data, "--out", str(out), "--config", str(toml), "--seed-list", "4,6") == 0
    assert [c["out"] for c in recorded] == [out / "seed=4", out / "seed=6"]
    assert [c["seed"] for c in recorded] == [4, 6]
    cfg = recorded[0]["config"]
    assert cfg.autoencoder.epochs == 7 and cfg.network.branch_hidden == (8,)
    assert _cli(*data, "--out", str(out)) == 0
    assert recorded[-1]["out"] == out and recorded[-1]["seed"] == 0


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--set", "device=bogus"], "device: 'bogus' is not a torch device"),
        (["--set", "network.branch_hidden=1000000000"], "must be <= 4_096 (a size bound"),
        (["--set", "adversarial_iterations=1e12"], "adversarial_iterations: must be <= 100_000"),
        (["--set", "autoencoder.lr=-inf"], "autoencoder.lr: must be > 0"),
        (["--config", "/dev/zero"], "is not a regular file"),
        (["--seed-list=-1"], "seeds must lie in"),
        (["--seeds", "0"], "--seeds must be >= 1"),
    ],
)
def test_transfer_cli_refuses_bad_config_before_writing(
    argv: list[str],
    match: str,
    files: dict[str, Path],
    tmp_path: Path,
    recorded: list[dict[str, Any]],
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "o"
    data = ["--source", str(files["src_a"]), "--target", str(files["target"]), "--out", str(out)]
    assert _cli(*data, *argv) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1
    assert recorded == [] and not out.exists()


def test_transfer_allow_large_lifts_the_bounds(
    files: dict[str, Path], tmp_path: Path, recorded: list[dict[str, Any]]
) -> None:
    data = ["--source", str(files["src_a"]), "--target", str(files["target"])]
    argv = [*data, "--out", str(tmp_path / "o"), "--set", "adversarial_iterations=200000"]
    assert _cli(*argv) == 2
    assert _cli(*argv, "--allow-large") == 0
    assert recorded[0]["config"].adversarial_iterations == 200_000


def test_transfer_needs_its_datasets(capsys: pytest.CaptureFixture[str]) -> None:
    assert _cli("--out", "x") == 2
    assert "needs --source, --target" in capsys.readouterr().err


_GAAN_KEYS = [
    "adversarial_iterations",
    "lambda_d",
    "device",
    "autoencoder.epochs",
    "autoencoder.lr",
    "network.branch_hidden",
    "transition.predict_delta",
    "pretrain_negatives",
    "autoencoder",
    "nope",
]


_FIXTURES_OK = [HealthCheck.function_scoped_fixture]


@settings(max_examples=60, deadline=None, suppress_health_check=_FIXTURES_OK)
@given(
    items=st.lists(
        st.tuples(st.sampled_from(_GAAN_KEYS), st.text(max_size=12)).map("=".join),
        min_size=1,
        max_size=3,
    )
)
def test_fuzz_transfer_set_gives_success_or_a_one_line_error(
    items: list[str],
    files: dict[str, Path],
    tmp_path: Path,
    recorded: list[dict[str, Any]],
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "fuzz"
    argv = ["--source", str(files["src_a"]), "--target", str(files["target"]), "--out", str(out)]
    for item in items:
        argv += ["--set", item]
    capsys.readouterr()
    before = len(recorded)
    code = _cli(*argv)
    err = capsys.readouterr().err
    if code == 0:
        assert len(recorded) == before + 1
    else:
        assert code == 2 and err.startswith("frugalrl: error: ") and err.count("\n") == 1
        assert len(recorded) == before
    assert not out.exists()


def test_episodes_are_held_out_whole_and_a_named_env_adds_the_uniform_box(
    files: dict[str, Path], tmp_path: Path
) -> None:
    import gymnasium as gym

    from frugalrl.data.collect import collect

    env = gym.make("MountainCarContinuous-v0")
    trajs = collect(env, None, n_episodes=5, rng=np.random.default_rng(0), max_episode_steps=30)
    target = tmp_path / "mc.npz"
    save_npz(target, trajs, metadata={"env_id": "MountainCarContinuous-v0"})
    report = run_transfer([files["src_a"]], target, tmp_path / "out", overrides=TINY, seed=0)
    t = report["target"]
    assert t["split"] == "by episode"
    assert t["held_out_rows"] % 30 == 0 and t["train_rows"] % 30 == 0  # whole episodes
    assert report["uniform_box"]["used"] is True
    assert set(report["test_sets"]) == {"held_out", "uniform_box"}
    assert set(report["transfer_verdict"]) == {"held_out", "uniform_box"}
    assert "uniform_box test set" in (tmp_path / "out" / "summary.md").read_text()


def test_episode_lengths_from_transitions_flags() -> None:
    from frugalrl.data.types import Transitions
    from frugalrl.transfer.entry import _episode_lengths

    n = 7
    term = np.zeros(n, dtype=bool)
    trunc = np.zeros(n, dtype=bool)
    term[2], trunc[4] = True, True
    tr = Transitions(np.zeros((n, 1)), np.zeros((n, 1)), np.zeros(n), np.zeros((n, 1)), term, trunc)
    assert _episode_lengths(tr) == (3, 2, 2)
    assert _episode_lengths(Triplets(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)))) is None
