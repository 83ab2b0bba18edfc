"""Saving and loading mappings and transition models: round trips and every load failure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from frugalrl.data.types import Triplets
from frugalrl.errors import DataFormatError, ParameterError
from frugalrl.models import NetworkConfig, TransitionModel, TripletDims
from frugalrl.models.bundles import _meta_digest
from frugalrl.transfer import (
    GAANConfig,
    fit_gaan,
    load_mapping,
    load_transition_model,
    save_mapping,
    save_transition_model,
)
from frugalrl.transfer.mapping import Mapping


def sealed(meta: dict[str, object]) -> str:
    """``meta`` as JSON with its content checksum recomputed (a consistent but edited file)."""
    return json.dumps({**meta, "meta_sha256": _meta_digest(meta)})


@pytest.fixture
def mapping(source: Triplets, target: Triplets, tiny: GAANConfig) -> Mapping:
    return fit_gaan(source, target, tiny, seed=0).mapping


def test_mapping_round_trip(tmp_path: Path, mapping: Mapping, source: Triplets) -> None:
    out = save_mapping(tmp_path / "m", mapping)
    assert sorted(p.name for p in out.iterdir()) == ["meta.json", "weights.pt"]
    loaded = load_mapping(out, source_dims=TripletDims(3, 1), target_dims=TripletDims(2, 1))
    np.testing.assert_array_equal(
        loaded.to_target(source).stacked(), mapping.to_target(source).stacked()
    )
    mapped = mapping.to_target(source)
    np.testing.assert_array_equal(
        loaded.to_source(mapped).stacked(), mapping.to_source(mapped).stacked()
    )
    assert loaded.config == mapping.config
    meta = json.loads((out / "meta.json").read_text())
    assert meta["version"] == 2 and meta["source_dims"] == {"obs_dim": 3, "act_dim": 1}
    assert meta["meta_sha256"] == _meta_digest(meta)


def test_overwrite_leaves_no_temporary_files(tmp_path: Path, mapping: Mapping) -> None:
    save_mapping(tmp_path / "m", mapping)
    save_mapping(tmp_path / "m", mapping)
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == ["meta.json", "weights.pt"]


@pytest.mark.parametrize("delta", [False, True])
def test_transition_model_round_trip(tmp_path: Path, delta: bool) -> None:
    import torch

    net = NetworkConfig(branch_hidden=(8, 16), trunk_hidden=(8,), activation="tanh")
    model = TransitionModel(
        2, 1, network=net, predict_delta=delta, generator=torch.Generator().manual_seed(0)
    )
    save_transition_model(tmp_path / "t", model)
    loaded = load_transition_model(tmp_path / "t", obs_dim=2, act_dim=1)
    assert loaded.predict_delta is delta and loaded.network == net and not loaded.training
    x, u = np.random.default_rng(0).normal(size=(10, 2)), np.ones((10, 1))
    np.testing.assert_array_equal(loaded.predict(x, u), model.predict(x, u))


def test_wrong_dimensions(tmp_path: Path, mapping: Mapping) -> None:
    save_mapping(tmp_path / "m", mapping)
    with pytest.raises(DataFormatError, match="source obs_dim=3, act_dim=1"):
        load_mapping(tmp_path / "m", source_dims=TripletDims(4, 1))
    with pytest.raises(DataFormatError, match="target"):
        load_mapping(tmp_path / "m", target_dims=TripletDims(2, 2))
    save_transition_model(tmp_path / "t", TransitionModel(2, 1))
    with pytest.raises(DataFormatError, match="expected"):
        load_transition_model(tmp_path / "t", obs_dim=4)


def test_truncated_and_corrupt_weights(tmp_path: Path, mapping: Mapping) -> None:
    d = save_mapping(tmp_path / "m", mapping)
    weights = d / "weights.pt"
    data = weights.read_bytes()
    weights.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFormatError, match="corrupt or truncated"):
        load_mapping(d)
    # Garbage whose checksum matches: torch.load itself must fail cleanly.
    import hashlib

    garbage = b"not a torch archive"
    weights.write_bytes(garbage)
    meta = json.loads((d / "meta.json").read_text())
    meta["weights_sha256"] = hashlib.sha256(garbage).hexdigest()
    (d / "meta.json").write_text(sealed(meta))
    with pytest.raises(DataFormatError, match="not a readable torch checkpoint"):
        load_mapping(d)
    weights.unlink()
    with pytest.raises(DataFormatError, match="cannot be read: No such file"):
        load_mapping(d)


def test_weights_of_another_network(tmp_path: Path, mapping: Mapping) -> None:
    d = save_mapping(tmp_path / "m", mapping)
    meta = json.loads((d / "meta.json").read_text())
    meta["config"]["network"]["trunk_hidden"] = [32]
    (d / "meta.json").write_text(sealed(meta))
    with pytest.raises(DataFormatError, match="do not fit"):
        load_mapping(d)


def test_wrong_version_format_and_meta(tmp_path: Path, mapping: Mapping) -> None:
    d = save_mapping(tmp_path / "m", mapping)
    meta_path = d / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta_path.write_text(json.dumps({**meta, "version": 99}))
    with pytest.raises(DataFormatError, match="version 99"):
        load_mapping(d)
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(DataFormatError, match=r"expected 'frugalrl\.transfer\.transition_model'"):
        load_transition_model(d)
    meta_path.write_text("{not json")
    with pytest.raises(DataFormatError, match="not valid JSON"):
        load_mapping(d)
    meta_path.write_text(sealed({**meta, "source_dims": {"obs_dim": 0}}))
    with pytest.raises(DataFormatError, match="source_dims"):
        load_mapping(d)
    meta_path.write_text(sealed({**meta, "config": {"lambda_q": 1}}))
    with pytest.raises(DataFormatError, match="invalid config"):
        load_mapping(d)
    with pytest.raises(DataFormatError, match=r"no meta\.json"):
        load_mapping(tmp_path / "missing")


def test_save_refuses_bad_targets(tmp_path: Path, mapping: Mapping) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(ParameterError, match="not a directory"):
        save_mapping(tmp_path / "file", mapping)
    with pytest.raises(ParameterError, match="Mapping"):
        save_mapping(tmp_path / "x", TransitionModel(2, 1))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="TransitionModel"):
        save_transition_model(tmp_path / "x", mapping)  # type: ignore[arg-type]
