"""``frugalrl transfer --method``: the same-space methods, the mapping as a prior, every candidate
saved, small-split warnings and the uniform-box physics check (issue 17)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

from frugalrl.data import Triplets, save_npz
from frugalrl.errors import ConfigError
from frugalrl.models import CorrectedCore, load_predictor
from frugalrl.transfer.entry import add_arguments, main, run_transfer
from frugalrl.transfer.methods import METHODS, resolve_methods

TINY = {
    "autoencoder.epochs": "1",
    "adversarial_iterations": "1",
    "transition.train.epochs": "3",
    "discriminator_pretrain.epochs": "1",
    "discriminator_adversarial.epochs": "1",
}


def _pendulum_like(n: int, rng: np.random.Generator, gain: float) -> Triplets:
    """A nonlinear 2-D system (a pendulum's Euler step) whose 'gravity' is ``gain``."""
    s = rng.uniform([-3.0, -2.0], [3.0, 2.0], (n, 2))
    a = rng.uniform(-1, 1, (n, 1))
    v = s[:, 1] + 0.1 * (gain * np.sin(s[:, 0]) + a[:, 0])
    return Triplets(s, a, np.stack([s[:, 0] + 0.1 * v, v], axis=1))


@pytest.fixture
def same_space(tmp_path: Path) -> dict[str, Path]:
    rng = np.random.default_rng(0)
    paths = {"source": tmp_path / "src.npz", "target": tmp_path / "tgt.npz"}
    save_npz(paths["source"], _pendulum_like(400, rng, gain=-1.0))
    save_npz(paths["target"], _pendulum_like(60, rng, gain=-1.6))
    return paths


def test_resolve_methods_defaults_and_refusals() -> None:
    assert resolve_methods(None, same_space=False) == ("gaan", "mapping-residual")
    assert resolve_methods(["auto"], same_space=True) == (
        "gaan",
        "mapping-residual",
        "pooling",
        "residual",
        "residual-mlp",
        "finetune",
    )
    assert resolve_methods(["residual,pooling"], same_space=True) == ("pooling", "residual")
    assert set(resolve_methods(["auto", "gw"], same_space=False)) == {
        "gaan",
        "gw",
        "mapping-residual",
    }
    with pytest.raises(ConfigError, match="unknown --method cubic"):
        resolve_methods(["cubic"], same_space=True)
    with pytest.raises(ConfigError, match="add a mapping"):
        resolve_methods(["mapping-residual"], same_space=True)
    with pytest.raises(ConfigError, match="target's state and action dimensions"):
        resolve_methods(["pooling"], same_space=False)
    assert len(METHODS) == 8


def test_same_space_methods_are_candidates_saved_and_chosen_on_validation(
    same_space: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    report = run_transfer(
        [same_space["source"]],
        same_space["target"],
        out,
        overrides=TINY,
        methods=["pooling,residual,finetune"],
    )
    assert report["methods"] == ["pooling", "residual", "finetune"]
    labels = set(report["errors"])
    new = {"pooled src [mlp_delta]", "src model + linear correction", "src model fine-tuned"}
    assert new <= labels
    assert not any("gaan" in k or k.startswith("target + ") for k in labels)  # no mapping ran
    assert report["candidate_methods"]["src model + linear correction"] == "residual"
    # every candidate is a loadable bundle, its predictions those of the reported model
    for label, folder in report["outputs"]["candidates"].items():
        model = load_predictor(out / folder)
        assert model.info["label"] == label
    corrected = load_predictor(
        out / report["outputs"]["candidates"]["src model + linear correction"]
    )
    assert isinstance(corrected.core, CorrectedCore)
    # the correction of the nonlinear source beats target-only linear LS on the held-out rows
    errs = report["errors"]
    assert errs["src model + linear correction"]["median"] < errs["linear LS"]["median"]
    assert report["outputs"]["synthetic"] is None  # no mapping: no synthetic rows
    final = load_predictor(out / "model")
    assert final.info["label"] == report["recommended_model"]
    assert final.info["method"] == report["candidate_methods"][report["recommended_model"]]


def test_small_splits_are_warned_about_in_the_report_and_the_summary(
    same_space: dict[str, Path], tmp_path: Path
) -> None:
    report = run_transfer(
        [same_space["source"]],
        same_space["target"],
        tmp_path / "o",
        overrides=TINY,
        methods=["residual"],
    )
    split = report["target"]["split_episodes"]
    assert split["validation"]["rows"] == report["target"]["validation_rows"]
    assert split["validation"]["episodes"] == 1  # one trajectory
    assert any("model choice rests on" in w for w in report["warnings"])
    assert "**Warning:** the model choice rests on" in (tmp_path / "o" / "summary.md").read_text()


def test_the_cli_takes_method_and_refuses_a_bad_one_before_writing(
    same_space: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    base = ["--source", str(same_space["source"]), "--target", str(same_space["target"])]
    sets = [x for k, v in TINY.items() for x in ("--set", f"{k}={v}")]
    bad = parser.parse_args([*base, "--out", str(tmp_path / "bad"), "--method", "nope"])
    with pytest.raises(ConfigError, match="unknown --method nope"):
        main(bad)
    assert not (tmp_path / "bad").exists()
    args = parser.parse_args(
        [*base, *sets, "--out", str(tmp_path / "ok"), "--method", "residual", "--no-progress"]
    )
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "every candidate in" in printed and "warning: the model choice rests on" in printed


def _mc_rows(power: float, episodes: int = 5) -> object:
    import gymnasium as gym

    from frugalrl.data.collect import collect

    env = gym.make("MountainCarContinuous-v0")
    env.unwrapped.power = power  # type: ignore[attr-defined]
    return collect(
        env, None, n_episodes=episodes, rng=np.random.default_rng(0), max_episode_steps=30
    )


def test_a_box_test_with_other_physics_than_the_env_id_is_refused(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    source = tmp_path / "s.npz"
    save_npz(source, _pendulum_like(100, rng, gain=-1.0))
    changed = tmp_path / "changed.npz"
    save_npz(changed, _mc_rows(0.0025), metadata={"env_id": "MountainCarContinuous-v0"})
    report = run_transfer([source], changed, tmp_path / "o1", overrides=TINY, methods=["gaan"])
    box = report["uniform_box"]
    assert box["used"] is False and box["simulator_mismatch"] > 1e-2
    assert "do not follow" in box["reason"] and "env_kwargs" in box["reason"]
    assert set(report["test_sets"]) == {"held_out"}
    default = tmp_path / "default.npz"
    save_npz(default, _mc_rows(0.0015), metadata={"env_id": "MountainCarContinuous-v0"})
    report = run_transfer([source], default, tmp_path / "o2", overrides=TINY, methods=["gaan"])
    assert report["uniform_box"]["used"] is True
    assert report["uniform_box"]["simulator_mismatch"] < 1e-4


def test_env_kwargs_in_the_metadata_make_the_box_env_and_bad_ones_are_refused(
    tmp_path: Path,
) -> None:
    from frugalrl.errors import DataFormatError

    rng = np.random.default_rng(1)
    source = tmp_path / "s.npz"
    save_npz(source, _pendulum_like(100, rng, gain=-1.0))
    target = tmp_path / "t.npz"
    save_npz(
        target,
        _mc_rows(0.0015),
        metadata={"env_id": "MountainCarContinuous-v0", "env_kwargs": {"goal_velocity": 0.0}},
    )
    report = run_transfer([source], target, tmp_path / "o", overrides=TINY, methods=["gaan"])
    assert report["uniform_box"]["used"] is True
    assert report["uniform_box"]["env_kwargs"] == {"goal_velocity": 0.0}
    bad = tmp_path / "bad.npz"
    save_npz(
        bad,
        _mc_rows(0.0015),
        metadata={"env_id": "MountainCarContinuous-v0", "env_kwargs": {"x": [1, 2]}},
    )
    with pytest.raises(DataFormatError, match="env_kwargs"):
        run_transfer([source], bad, tmp_path / "o3", overrides=TINY, methods=["gaan"])
    assert not (tmp_path / "o3").exists()


def test_the_printed_plan_expects_a_time_that_scales_with_source_rows() -> None:
    from frugalrl.data.types import Triplets
    from frugalrl.transfer.config import GAANConfig
    from frugalrl.transfer.entry import REFERENCE_RUN_CPU_SECONDS, _plan

    def rows(n: int) -> Triplets:
        return Triplets(np.zeros((n, 2)), np.zeros((n, 1)), np.zeros((n, 2)))

    one = _plan(["gaan"], ["a"], [rows(10_000)], [False], GAANConfig(), 100)
    two = _plan(["gaan"], ["a"], [rows(20_000)], [False], GAANConfig(), 100)
    minutes = REFERENCE_RUN_CPU_SECONDS / 60
    assert f"expected ≈ {minutes:.0f} min CPU" in one
    assert f"expected ≈ {2 * minutes:.0f} min CPU" in two
    half = _plan(
        ["gaan"], ["a"], [rows(10_000)], [False], GAANConfig(adversarial_iterations=10), 100
    )
    assert f"expected ≈ {minutes / 2:.0f} min CPU" in half


def test_set_mapping_fields_reach_the_structured_and_gw_mappings(
    same_space: dict[str, Path], tmp_path: Path
) -> None:
    from frugalrl.transfer.entry import mapping_config_from_overrides, split_overrides

    gaan, mapping = split_overrides({"adversarial_iterations": "2", "mapping.gw.restarts": "1"})
    assert gaan == {"adversarial_iterations": "2"} and mapping == {"gw.restarts": "1"}
    assert mapping_config_from_overrides(mapping).gw.restarts == 1
    with pytest.raises(ConfigError, match="no_such_field"):
        mapping_config_from_overrides({"no_such_field": "1"})
    with pytest.raises(ConfigError):
        mapping_config_from_overrides({"gw.restarts": "0"})
    report = run_transfer(
        [same_space["source"]],
        same_space["target"],
        tmp_path / "out",
        overrides={
            **TINY,
            "mapping.gw.restarts": "1",
            "mapping.gw_fit_steps": "5",
            "mapping.mapping.epochs": "1",
        },
        methods=["gw"],
    )
    assert report["mapping_config"]["gw"]["restarts"] == 1
    assert report["mapping_config"]["gw_fit_steps"] == 5
    assert (tmp_path / "out" / "synthetic-gw.npz").is_file()
    # the GW mapping is saved and loads back to the same map
    from frugalrl.transfer.io import load_structured_mapping

    label = next(k for k in report["outputs"]["mappings"] if k.startswith("gw-"))
    mapping = load_structured_mapping(tmp_path / "out" / report["outputs"]["mappings"][label])
    assert mapping.source_dims.obs_dim == 2 and mapping.target_dims.obs_dim == 2
    z = _pendulum_like(5, np.random.default_rng(1), gain=-1.0)  # (normalized units: any rows)
    assert np.all(np.isfinite(mapping.to_target(z).stacked()))


def test_structured_mappings_round_trip_and_bad_bundles_are_refused(tmp_path: Path) -> None:
    import json as _json

    from frugalrl.errors import DataFormatError
    from frugalrl.transfer.io import load_structured_mapping, save_structured_mapping
    from frugalrl.transfer.structured import (
        MappingConfig,
        StructuredMappingConfig,
        fit_mapping,
    )

    rng = np.random.default_rng(0)
    src = _pendulum_like(120, rng, gain=-1.0)
    tgt = _pendulum_like(60, rng, gain=-1.6)
    for state_map in ("affine-diag", "affine", "mlp"):
        cfg = MappingConfig(structured=StructuredMappingConfig(state_map=state_map, gw_fit_steps=5))
        fitted = fit_mapping("gw", src, tgt, cfg, np.random.default_rng(0))
        path = save_structured_mapping(tmp_path / state_map, fitted.mapping)
        loaded = load_structured_mapping(path)
        np.testing.assert_array_equal(
            loaded.to_target(src).stacked(), fitted.mapping.to_target(src).stacked()
        )
    with pytest.raises(DataFormatError, match="obs_dim"):
        load_structured_mapping(tmp_path / "mlp", source_dims=type(loaded.source_dims)(3, 1))
    meta_file = tmp_path / "mlp" / "meta.json"
    meta = _json.loads(meta_file.read_text())
    meta["maps"]["state"]["hidden"] = [10**6]
    meta_file.write_text(_json.dumps(meta))
    with pytest.raises(DataFormatError):
        load_structured_mapping(tmp_path / "mlp")
