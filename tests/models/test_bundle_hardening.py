"""Tampered, garbage and oversized model bundles (issue 19, "tampered artefacts accepted").

``meta.json`` is covered by its own checksum (``meta_sha256``), so an edit that changes the
predictions (a normalizer removed or scaled, ``predict_delta`` flipped) is refused; an edit whose
checksum was recomputed ("resealed") must still hold valid values: finite normalizers with
positive scales and the right lengths, real booleans, positive dims, a network no larger than
the weights, a core of the spec's class. Every loader, fed anything, either loads or raises a
one-line :class:`~frugalrl.errors.FrugalError`.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import io
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import frugalrl.models.bundles as tio
from frugalrl.data.types import Triplets
from frugalrl.errors import DataFormatError, FrugalError
from frugalrl.models import (
    ModelEnv,
    NetworkConfig,
    PredictorSpec,
    TargetModel,
    TrainSettings,
    TransitionModel,
    TransitionModelConfig,
    TripletDims,
    fit_predictor,
    load_predictor,
    mountain_car_task,
    save_predictor,
)
from frugalrl.models.bundles import _meta_digest
from frugalrl.transfer import (
    load_mapping,
    load_transition_model,
    save_mapping,
    save_transition_model,
)
from frugalrl.transfer.mapping import Mapping
from frugalrl.transfer.models import TripletAutoencoder

from .._domains import LinearDomains

MC_TASK = mountain_car_task()

EXAMPLES = int(os.environ.get("FRUGALRL_FUZZ_EXAMPLES", "40"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

SMALL = TransitionModelConfig(
    train=TrainSettings(lr=0.003, batch_size=50, epochs=2),
    network=NetworkConfig(branch_hidden=(8,), trunk_hidden=(8,)),
)
#: The model classes whose predictions a normalizer changes (persistence maps s to s in any
#: units).
KINDS = ("linear", "mlp", "mlp_delta", "linear_residual")


def raw() -> Triplets:
    """Linear dynamics in env units, scaled and shifted so that normalization matters."""
    tr = LinearDomains().target(150, np.random.default_rng(0))
    scale, shift = np.array([10.0, 0.1]), np.array([3.0, -1.0])
    return Triplets(tr.obs * scale + shift, tr.acts * 2.0, tr.next_obs * scale + shift)


@functools.cache
def fitted(kind: str, k: int = 1) -> TargetModel:
    spec = PredictorSpec(kind=kind, transition=SMALL, ensemble_size=k)  # type: ignore[arg-type]
    return fit_predictor(spec, raw(), seed=0)


def bundle(root: Path, kind: str, k: int = 1) -> Path:
    return save_predictor(root / f"{kind}-{k}", fitted(kind, k))


def edit(d: Path, change: Callable[[dict[str, Any]], None], *, seal: bool) -> None:
    """Apply ``change`` to ``d``'s meta.json; with ``seal``, recompute its checksum (an edit by
    someone who knows the format)."""
    meta = json.loads((d / "meta.json").read_text())
    change(meta)
    if seal:
        meta["meta_sha256"] = _meta_digest(meta)
    (d / "meta.json").write_text(json.dumps(meta))


def rewrite_weights(d: Path, state: dict[str, torch.Tensor]) -> None:
    """Replace weights.pt and reseal meta.json to match it."""
    buf = io.BytesIO()
    torch.save(state, buf)
    (d / "weights.pt").write_bytes(buf.getvalue())
    sha = hashlib.sha256(buf.getvalue()).hexdigest()
    edit(d, lambda m: m.update(weights_sha256=sha), seal=True)


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert text.strip() and "\n" not in text, f"{type(exc).__name__}: {text!r}"
    return text


# -- edits of meta.json are caught by its checksum -------------------------------------------------


def _drop_normalizer(meta: dict[str, Any]) -> None:
    meta["normalizer"] = None


def _scale_normalizer(meta: dict[str, Any]) -> None:
    obs = meta["normalizer"]["obs"]
    obs["std"] = [10.0 * v for v in obs["std"]]


@pytest.mark.parametrize("change", [_drop_normalizer, _scale_normalizer])
@pytest.mark.parametrize("kind", KINDS)
def test_an_edited_normalizer_is_refused(
    tmp_path: Path, kind: str, change: Callable[[dict[str, Any]], None]
) -> None:
    """Before issue 19 these edits loaded and silently changed every prediction."""
    d = bundle(tmp_path, kind)
    tr = raw()
    np.testing.assert_array_equal(
        load_predictor(d).predict(tr.obs, tr.acts), fitted(kind).predict(tr.obs, tr.acts)
    )
    edit(d, change, seal=False)
    with pytest.raises(DataFormatError, match="altered or damaged") as info:
        load_predictor(d)
    _one_line(info.value)
    with pytest.raises(DataFormatError, match="altered or damaged"):
        ModelEnv.load(d, task=MC_TASK)


def _flip(path: tuple[str, ...]) -> Callable[[dict[str, Any]], None]:
    def change(meta: dict[str, Any]) -> None:
        node = meta
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = not node[path[-1]]

    return change


@pytest.mark.parametrize(
    ("kind", "path"),
    [("mlp", ("core", "predict_delta")), ("linear_residual", ("core", "net", "predict_delta"))],
)
def test_a_flipped_predict_delta_is_refused_even_when_resealed(
    tmp_path: Path, kind: str, path: tuple[str, ...]
) -> None:
    d = bundle(tmp_path, kind)
    edit(d, _flip(path), seal=False)
    with pytest.raises(DataFormatError, match="altered or damaged"):
        load_predictor(d)
    d = bundle(tmp_path, kind)
    edit(d, _flip(path), seal=True)
    with pytest.raises(DataFormatError, match="is predict_delta altered"):
        load_predictor(d)


def test_edits_of_transition_model_and_mapping_metadata_are_refused(tmp_path: Path) -> None:
    save_transition_model(tmp_path / "t", TransitionModel(2, 1, predict_delta=False))
    edit(tmp_path / "t", _flip(("predict_delta",)), seal=False)
    with pytest.raises(DataFormatError, match="altered or damaged"):
        load_transition_model(tmp_path / "t")
    auto = TripletAutoencoder(TripletDims(3, 1), TripletDims(2, 1), generator=torch.Generator())
    save_mapping(tmp_path / "m", Mapping(auto))
    assert load_mapping(tmp_path / "m").source_dims == TripletDims(3, 1)

    def change(meta: dict[str, Any]) -> None:
        meta["config"]["network"]["activation"] = "tanh"

    edit(tmp_path / "m", change, seal=False)
    with pytest.raises(DataFormatError, match="altered or damaged"):
        load_mapping(tmp_path / "m")
    for name in ("t", "m"):
        edit(tmp_path / name, lambda m: m.pop("meta_sha256"), seal=False)
        with pytest.raises(DataFormatError, match="checksum"):
            (load_transition_model if name == "t" else load_mapping)(tmp_path / name)


def test_saved_metadata_carries_its_checksum(tmp_path: Path) -> None:
    d = bundle(tmp_path, "linear")
    meta = json.loads((d / "meta.json").read_text())
    assert meta["version"] == tio.FORMAT_VERSION == 2
    assert meta["meta_sha256"] == _meta_digest(meta)
    # The checksum is over the content, not the layout: re-indenting the file keeps it valid.
    (d / "meta.json").write_text(json.dumps(meta, indent=7, sort_keys=True))
    assert isinstance(load_predictor(d), TargetModel)


def test_version_1_bundles_are_refused_with_the_fix(tmp_path: Path) -> None:
    d = bundle(tmp_path, "linear")

    def old(meta: dict[str, Any]) -> None:
        meta["version"] = 1
        del meta["meta_sha256"]

    edit(d, old, seal=False)
    with pytest.raises(DataFormatError, match=r"older frugalrl .* fit the model again") as info:
        load_predictor(d)
    _one_line(info.value)


# -- resealed edits must still hold valid values ---------------------------------------------------


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(meta: dict[str, Any]) -> None:
        node = meta
        *parents, last = path.split(".")
        for key in parents:
            node = node[key]
        node[last] = value

    return change


def _many(*changes: Callable[[dict[str, Any]], None]) -> Callable[[dict[str, Any]], None]:
    def change(meta: dict[str, Any]) -> None:
        for c in changes:
            c(meta)

    return change


_HUGE_BOUNDS = {"kind": "minmax", "low": [-1e308, -1e308], "high": [1e308, 1e308]}
_TWO_COLUMNS = {"kind": "zscore", "mean": [0.0, 0.0], "std": [1.0, 1.0]}


_HARD_WIDTH = r"{}_hidden\[0\]: must be <= 65_536 \(a hard bound"
"""A width beyond the hard bound of :data:`frugalrl.config.Width` is refused when the saved
network config is read, before any size estimate or allocation."""


@pytest.mark.parametrize(
    ("kind", "change", "match"),
    [
        ("mlp", _set("normalizer.obs.std", [-1.0, 1.0]), "std must be >= 0"),
        ("mlp", _set("normalizer.obs.mean", [1.0]), "shape"),
        ("mlp", _set("normalizer.obs.mean", ["1", 2]), "holds text"),
        ("mlp", _set("normalizer.acts", _TWO_COLUMNS), "acts normalizer is for 2 column"),
        ("mlp", _set("normalizer.obs", _HUGE_BOUNDS), "non-finite or non-positive scale"),
        ("linear", _set("dims.obs_dim", True), "positive integer, got True"),
        ("linear", _set("dims.act_dim", 0), "positive integer, got 0"),
        ("linear", _set("dims.obs_dim", 3), "3 state and|normalizer is for"),
        ("mlp", _set("core.predict_delta", "false"), "boolean 'predict_delta'"),
        ("mlp", _set("core.dims.obs_dim", 10**6), "describes a network of"),
        ("mlp", _set("core.network.branch_hidden", [10**10]), _HARD_WIDTH.format("branch")),
        ("mlp", _set("core.network.trunk_hidden", [4]), "do not fit the network"),
        ("mlp", _set("spec.transition.network.trunk_hidden", [4]), "differs from the spec"),
        ("mlp", _set("label", "linear"), "label is 'linear'"),
        ("mlp", _set("prediction_target", "delta"), "prediction_target"),
        (
            "mlp",
            _many(_set("spec.ensemble_size", 3), _set("label", "ensemble 3×mlp")),
            "has 1 member",
        ),
        (
            "mlp",
            _many(
                _set("spec.kind", "linear"),
                _set("label", "linear"),
                _set("prediction_target", "s'"),
            ),
            "saved core is a 'mlp' model",
        ),
        ("linear", _set("core.act_dim", 2), "invalid linear weights"),
        (
            "linear",
            _set("action_encoding", {"scheme": "onehot", "n_actions": 10**6}),
            "discrete action encoding",
        ),
        ("linear", _set("action_encoding", {"scheme": "signed", "n_actions": 5}), "2 actions"),
        ("linear", _set("core.type", "oracle"), "unknown model core type"),
        ("linear", _set("info", [1, 2]), "info must be a dict"),
        ("linear", _set("weights_file", "../other.pt"), "names weights file"),
        ("linear", _set("spec", "mlp"), "invalid"),
    ],
)
def test_resealed_edits_with_invalid_values_are_refused(
    tmp_path: Path, kind: str, change: Callable[[dict[str, Any]], None], match: str
) -> None:
    d = bundle(tmp_path, kind)
    edit(d, change, seal=True)
    start = time.monotonic()
    with pytest.raises(DataFormatError, match=match) as info:
        load_predictor(d)
    assert time.monotonic() - start < 10  # a huge network is refused before it is allocated
    _one_line(info.value)


@pytest.mark.parametrize(
    ("loader", "change", "match"),
    [
        ("transition", _set("dims.obs_dim", 10**9), "describes a transition model of"),
        ("transition", _set("network.branch_hidden", [10**10]), _HARD_WIDTH.format("branch")),
        ("transition", _set("predict_delta", 1), "boolean 'predict_delta'"),
        ("mapping", _set("source_dims.obs_dim", 10**9), "describes a mapping of"),
        ("mapping", _set("config.network.trunk_hidden", [10**10]), _HARD_WIDTH.format("trunk")),
    ],
)
def test_resealed_huge_networks_fail_fast(
    tmp_path: Path, loader: str, change: Callable[[dict[str, Any]], None], match: str
) -> None:
    """Before issue 19 such a meta.json made the loader allocate the network it describes."""
    if loader == "transition":
        d = save_transition_model(tmp_path / "t", TransitionModel(2, 1))
        load: Callable[[Path], Any] = load_transition_model
    else:
        auto = TripletAutoencoder(TripletDims(3, 1), TripletDims(2, 1))
        d = save_mapping(tmp_path / "m", Mapping(auto))
        load = load_mapping
    edit(d, change, seal=True)
    start = time.monotonic()
    with pytest.raises(DataFormatError, match=match) as info:
        load(d)
    assert time.monotonic() - start < 10
    _one_line(info.value)


def test_non_json_numbers_in_metadata_are_refused(tmp_path: Path) -> None:
    d = bundle(tmp_path, "mlp")
    text = (d / "meta.json").read_text()
    meta = json.loads(text)
    meta["normalizer"]["obs"]["mean"][0] = float("nan")
    (d / "meta.json").write_text(json.dumps(meta))  # writes the non-JSON literal NaN
    with pytest.raises(DataFormatError, match="not valid JSON: NaN"):
        load_predictor(d)
    meta["normalizer"]["obs"]["mean"][0] = 1.0
    (d / "meta.json").write_text(json.dumps(meta).replace(": 1.0", ": 1e999", 1))  # parses as inf
    with pytest.raises(DataFormatError, match="altered or damaged"):
        load_predictor(d)


def test_a_negative_residual_scale_is_refused(tmp_path: Path) -> None:
    d = bundle(tmp_path, "linear_residual")
    state = torch.load(d / "weights.pt", weights_only=True)
    state["core.scale"] = -state["core.scale"].abs() - 1.0
    rewrite_weights(d, state)
    with pytest.raises(DataFormatError, match="residual scale must be >= 0"):
        load_predictor(d)


def test_expanded_tensor_views_are_refused(tmp_path: Path) -> None:
    """A stride-0 view claims 10⁸ values from one stored number: refused before any use."""
    d = bundle(tmp_path, "linear")
    state = torch.load(d / "weights.pt", weights_only=True)
    state["core.weights"] = torch.zeros(1, dtype=torch.float64).expand(10**8)
    rewrite_weights(d, state)
    assert (d / "weights.pt").stat().st_size < 10**5
    with pytest.raises(DataFormatError, match=r"more values than its .* bytes can store"):
        load_predictor(d)


def test_oversized_and_non_regular_files_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    d = bundle(tmp_path, "linear")
    size = (d / "weights.pt").stat().st_size
    monkeypatch.setattr(tio, "WEIGHTS_MAX_BYTES", size - 1)
    with pytest.raises(DataFormatError, match=r"more than the .* limit") as info:
        load_predictor(d)
    assert str(info.value).startswith(f"weights file {d / 'weights.pt'} cannot be read")
    monkeypatch.setattr(tio, "WEIGHTS_MAX_BYTES", size)
    assert isinstance(load_predictor(d), TargetModel)
    monkeypatch.setattr(tio, "META_MAX_BYTES", 100)
    with pytest.raises(DataFormatError, match=r"bundle metadata .* more than the 100 bytes"):
        load_predictor(d)
    monkeypatch.undo()
    (d / "weights.pt").unlink()
    (d / "weights.pt").mkdir()
    with pytest.raises(DataFormatError, match="it is a folder, not a regular file"):
        load_predictor(d)
    (d / "weights.pt").rmdir()
    (d / "weights.pt").symlink_to("/dev/zero")
    with pytest.raises(DataFormatError, match="character device"):
        load_predictor(d)
    (d / "meta.json").unlink()
    (d / "meta.json").symlink_to("/dev/zero")
    with pytest.raises(DataFormatError, match="character device"):
        ModelEnv.load(d, task=MC_TASK)


# -- fuzzing: anything in either file loads or is a one-line FrugalError ---------------------------


_BUNDLES = ("mlp", "linear_residual-2", "transition", "mapping")


@functools.cache
def _saved(which: str) -> dict[str, bytes]:
    """The two files of a saved bundle of kind ``which``."""
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "b"
        if which == "transition":
            save_transition_model(d, TransitionModel(2, 1))
        elif which == "mapping":
            save_mapping(d, Mapping(TripletAutoencoder(TripletDims(3, 1), TripletDims(2, 1))))
        else:
            kind, _, k = which.partition("-")
            save_predictor(d, fitted(kind, int(k or 1)))
        return {p.name: p.read_bytes() for p in d.iterdir()}


_LOADERS: dict[str, Callable[[Path], Any]] = {
    "transition": load_transition_model,
    "mapping": load_mapping,
}


@contextmanager
def _written(files: dict[str, bytes]) -> Iterator[Path]:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "b"
        d.mkdir()
        for name, data in files.items():
            (d / name).write_bytes(data)
        yield d


def _load_outcome(which: str, files: dict[str, bytes]) -> Any:
    """Load the bundle ``files``: the model, or the FrugalError raised (checked to be one line);
    a loaded predictor must also predict or refuse with a FrugalError. Loading never writes."""
    with _written(files) as d:
        try:
            model = _LOADERS.get(which, load_predictor)(d)
        except FrugalError as exc:
            _one_line(exc)
            return exc
        finally:
            assert {p.name: p.read_bytes() for p in d.iterdir()} == files
    if isinstance(model, TargetModel):
        tr = raw()
        try:
            assert model.predict(tr.obs[:5], tr.acts[:5]).shape == (5, 2)
        except FrugalError as exc:
            _one_line(exc)
    return model


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path to a node of a JSON value (the root excluded)."""
    out: list[tuple[Any, ...]] = []
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for key, child in items:
        out.append((*prefix, key))
        out.extend(_paths(child, (*prefix, key)))
    return out


_JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**12), 10**12)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=8,
)


@FUZZ
@pytest.mark.parametrize("which", _BUNDLES)
@given(data=st.data(), seal=st.booleans())
def test_fuzz_metadata_edits(which: str, data: st.DataObject, seal: bool) -> None:
    files = _saved(which)
    meta = json.loads(files["meta.json"])
    paths = [p for p in _paths(meta) if p[0] != "meta_sha256"]
    path = data.draw(st.sampled_from(paths), label="path")
    value = data.draw(_JSON | st.just("__delete__"), label="value")
    edited = copy.deepcopy(meta)
    node = edited
    for key in path[:-1]:
        node = node[key]
    if value == "__delete__":
        del node[path[-1]]
    else:
        node[path[-1]] = value
    if seal:
        edited["meta_sha256"] = _meta_digest(edited)
    out = _load_outcome(which, {**files, "meta.json": json.dumps(edited).encode()})
    if not seal and edited != meta:
        assert isinstance(out, DataFormatError)  # no unsealed edit gets through


@FUZZ
@pytest.mark.parametrize("which", _BUNDLES)
@given(part=st.sampled_from(["meta.json", "weights.pt"]), blob=st.binary(max_size=300))
def test_fuzz_garbage_files(which: str, part: str, blob: bytes) -> None:
    assert isinstance(_load_outcome(which, {**_saved(which), part: blob}), DataFormatError)


@FUZZ
@pytest.mark.parametrize("which", _BUNDLES)
@given(data=st.data())
def test_fuzz_damaged_weights_with_a_matching_checksum(which: str, data: st.DataObject) -> None:
    """Bytes of weights.pt overwritten or cut, by a writer that also resealed meta.json."""
    files = _saved(which)
    weights = bytearray(files["weights.pt"])
    for _ in range(data.draw(st.integers(1, 8), label="edits")):
        at = data.draw(st.integers(0, len(weights) - 1))
        weights[at] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(1, len(weights)), label="length")
    blob = bytes(weights[:cut])
    meta = json.loads(files["meta.json"])
    meta["weights_sha256"] = hashlib.sha256(blob).hexdigest()
    meta["meta_sha256"] = _meta_digest(meta)
    _load_outcome(which, {"meta.json": json.dumps(meta).encode(), "weights.pt": blob})


def test_untouched_bundles_still_load() -> None:
    for which in _BUNDLES:
        assert not isinstance(_load_outcome(which, _saved(which)), FrugalError), which


def test_a_refused_save_leaves_the_directory_as_it_was(tmp_path: Path) -> None:
    """The metadata is checked before either file is written."""
    target = tmp_path / "x"
    shutil.copytree(bundle(tmp_path, "linear"), target)
    before = {p.name: p.read_bytes() for p in target.iterdir()}
    bad = dataclasses.replace(fitted("linear"), info={"x": object()})  # not JSON-able
    with pytest.raises(TypeError):
        save_predictor(target, bad)
    assert {p.name: p.read_bytes() for p in target.iterdir()} == before
