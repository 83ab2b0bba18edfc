"""Fuzzing the data loaders with hypothesis (issue 10, "Tests").

Every loader and constructor of :mod:`frugalrl.data`, fed arbitrary input, must either succeed or
raise a :class:`~frugalrl.errors.FrugalError` with a one-line message, never another exception;
a refused save writes no file and leaves a pre-existing file untouched; loading never writes.
The default run is short (:data:`EXAMPLES` per test); ``FRUGALRL_FUZZ_EXAMPLES=2000`` searches
longer.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from frugalrl.data import (
    MinMaxNormalizer,
    Trajectories,
    Transitions,
    TripletNormalizer,
    Triplets,
    ZScoreNormalizer,
    from_minari,
    load_npz,
    normalizer_from_dict,
    save_npz,
)
from frugalrl.errors import FrugalError

#: Examples per fuzz test; raise it for a longer search (FRUGALRL_FUZZ_EXAMPLES=2000 pytest ...).
EXAMPLES = int(os.environ.get("FRUGALRL_FUZZ_EXAMPLES", "40"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

_KEYS = (
    "format",
    "format_version",
    "kind",
    "obs",
    "acts",
    "next_obs",
    "rews",
    "terminated",
    "truncated",
    "episode_lengths",
    "normalizer_json",
    "metadata_json",
    "frugalrl_version",
)


def _outcome(fn: Callable[[], Any]) -> Any:
    """Run ``fn``: its result, or the FrugalError it raised (checked to be one line). Any other
    exception propagates and fails the test."""
    try:
        return fn()
    except FrugalError as exc:
        text = str(exc)
        assert text.strip(), f"{type(exc).__name__} with an empty message"
        assert "\n" not in text, f"{type(exc).__name__} message spans lines: {text!r}"
        return exc


@contextmanager
def _folder() -> Iterator[Path]:
    with tempfile.TemporaryDirectory() as d:
        yield Path(d)


def _snapshot(folder: Path) -> dict[str, str]:
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.iterdir())
        if p.is_file()
    }


def _good_bytes(kind: str) -> bytes:
    rng = np.random.default_rng(0)
    obs, acts = rng.normal(size=(6, 2)), rng.normal(size=(6, 1))
    data: Any
    if kind == "triplets":
        data = Triplets(obs, acts, obs + 0.1)
        norm: Any = TripletNormalizer.from_data(data)
    else:
        ep = Transitions(obs, acts, rng.normal(size=6), obs + 0.1, np.zeros(6), np.ones(6))
        data = Trajectories((ep[:2], ep[2:])) if kind == "trajectories" else ep
        norm = MinMaxNormalizer.from_data(obs)
    buf = io.BytesIO()
    with _folder() as d:
        save_npz(d / "x.npz", data, normalizer=norm, metadata={"seed": 1, "tags": ["a"]})
        buf.write((d / "x.npz").read_bytes())
    return buf.getvalue()


_GOOD = {k: _good_bytes(k) for k in ("triplets", "transitions", "trajectories")}


def _load_bytes(blob: bytes) -> None:
    with _folder() as d:
        path = d / "f.npz"
        path.write_bytes(blob)
        before = _snapshot(d)
        _outcome(lambda: load_npz(path))
        assert _snapshot(d) == before  # loading never writes, renames or deletes


# -- load_npz -------------------------------------------------------------------------------------


@FUZZ
@given(blob=st.one_of(st.binary(max_size=400), st.binary(max_size=400).map(lambda b: b"PK" + b)))
def test_load_random_bytes(blob: bytes) -> None:
    _load_bytes(blob)


@FUZZ
@given(
    kind=st.sampled_from(sorted(_GOOD)),
    edits=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), min_size=1, max_size=8),
    cut=st.one_of(st.none(), st.floats(0, 1)),
    tail=st.binary(max_size=20),
)
def test_load_mutated_files(
    kind: str, edits: list[tuple[float, int]], cut: float | None, tail: bytes
) -> None:
    blob = bytearray(_GOOD[kind])
    for where, value in edits:
        blob[int(where * (len(blob) - 1))] = value
    if cut is not None:
        blob = blob[: int(cut * len(blob))]
    _load_bytes(bytes(blob) + tail)


_dtypes = st.one_of(
    hnp.floating_dtypes(),
    hnp.integer_dtypes(),
    hnp.unsigned_integer_dtypes(),
    hnp.boolean_dtypes(),
    hnp.complex_number_dtypes(),
    hnp.unicode_string_dtypes(max_len=4),
    hnp.byte_string_dtypes(max_len=4),
    hnp.datetime64_dtypes(),
    st.just(np.dtype([("a", "<f8"), ("b", "<i4")])),
)
_arrays = _dtypes.flatmap(
    lambda dt: hnp.arrays(dt, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4))
)


def _text_array(strategy: st.SearchStrategy[str]) -> st.SearchStrategy[np.ndarray[Any, Any]]:
    return strategy.map(np.array)


_json_text = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5),
    lambda kids: (
        st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=5), kids, max_size=3)
    ),
    max_leaves=10,
).map(json.dumps)
_normalizer_json = st.sampled_from(
    [
        json.dumps(ZScoreNormalizer([0.0, 0.0], [1.0, 0.0]).to_dict()),
        json.dumps(MinMaxNormalizer([0.0], [1.0]).to_dict()),
        json.dumps(
            TripletNormalizer(
                MinMaxNormalizer([0, 0], [1, 1]), MinMaxNormalizer([0], [1])
            ).to_dict()
        ),
        "",
        "{",
        "[" * 5000 + "]" * 5000,
    ]
)
_special = {
    "format": _text_array(st.sampled_from(["frugalrl.dataset", "other"])),
    "format_version": st.sampled_from([np.array(1), np.array(2), np.array("1"), np.array([1])]),
    "kind": _text_array(st.sampled_from(["triplets", "transitions", "trajectories", "?"])),
    "normalizer_json": st.one_of(_normalizer_json, _json_text).map(np.array),
    "metadata_json": _json_text.map(np.array),
}


@FUZZ
@given(
    kind=st.sampled_from(sorted(_GOOD)),
    replaced=st.dictionaries(
        st.sampled_from(_KEYS),
        st.one_of(_arrays, st.none()),
        max_size=4,
    ),
    data=st.data(),
)
def test_load_files_with_arbitrary_members(
    kind: str, replaced: dict[str, np.ndarray[Any, Any] | None], data: st.DataObject
) -> None:
    with np.load(io.BytesIO(_GOOD[kind])) as npz:
        arrays = {k: npz[k] for k in npz.files}
    for key, value in replaced.items():
        if value is None:
            arrays.pop(key, None)
        elif key in _special and data.draw(st.booleans()):
            arrays[key] = data.draw(_special[key])
        else:
            arrays[key] = value
    buf = io.BytesIO()
    np.savez(buf, **arrays)  # type: ignore[arg-type]
    _load_bytes(buf.getvalue())


@FUZZ
@given(
    shape=st.lists(st.integers(0, 2**62), min_size=1, max_size=3),
    descr=st.sampled_from(["<f8", "<f4", "<i8", "|b1", "<U4", "<c16"]),
    payload=st.binary(max_size=64),
    stored=st.booleans(),
)
def test_load_arbitrary_npy_headers(
    shape: list[int], descr: str, payload: bytes, stored: bool
) -> None:
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": descr, "fortran_order": False, "shape": tuple(shape)}
    )
    out = io.BytesIO()
    compress = zipfile.ZIP_STORED if stored else zipfile.ZIP_DEFLATED
    with (
        zipfile.ZipFile(io.BytesIO(_GOOD["triplets"])) as zin,
        zipfile.ZipFile(out, "w", compression=compress) as zout,
    ):
        for item in zin.infolist():
            member = header.getvalue() + payload if item.filename == "obs.npy" else None
            zout.writestr(item.filename, member or zin.read(item.filename))
    _load_bytes(out.getvalue())


# -- constructors and normalizers -----------------------------------------------------------------

_values = st.one_of(
    _arrays,
    st.lists(st.one_of(st.floats(), st.integers(), st.text(max_size=2), st.none()), max_size=4),
    st.lists(st.lists(st.floats(allow_nan=False), max_size=3), max_size=4),
    st.none(),
)


@FUZZ
@given(obs=_values, acts=_values, next_obs=_values)
def test_triplets_from_arbitrary_arrays(obs: Any, acts: Any, next_obs: Any) -> None:
    result = _outcome(lambda: Triplets(obs, acts, next_obs))
    if isinstance(result, Triplets):
        assert result.obs.dtype == np.float64 and result.obs_dim >= 1 and result.act_dim >= 1
        assert np.all(np.isfinite(result.stacked()))


@FUZZ
@given(cols=st.lists(_values, min_size=6, max_size=6))
def test_transitions_from_arbitrary_arrays(cols: list[Any]) -> None:
    result = _outcome(lambda: Transitions(*cols))
    if isinstance(result, Transitions):
        assert result.terminated.dtype == np.bool_ and np.all(np.isfinite(result.rews))


_json_like = st.recursive(
    st.none()
    | st.booleans()
    | st.integers()
    | st.floats()
    | st.text(max_size=6)
    | st.sampled_from(["minmax", "zscore", "triplet"]),
    lambda kids: (
        st.lists(kids, max_size=3)
        | st.dictionaries(
            st.sampled_from(["kind", "low", "high", "mean", "std", "obs", "acts"]), kids
        )
    ),
    max_leaves=12,
)


@FUZZ
@given(d=_json_like)
def test_normalizer_from_arbitrary_dicts(d: Any) -> None:
    result = _outcome(lambda: normalizer_from_dict(d))
    if not isinstance(result, FrugalError):
        assert normalizer_from_dict(result.to_dict()).to_dict() == result.to_dict()


@FUZZ
@given(x=_values, low=_values, high=_values)
def test_normalizer_fit_and_transform_arbitrary_arrays(x: Any, low: Any, high: Any) -> None:
    fitted = _outcome(lambda: MinMaxNormalizer.from_data(x))
    _outcome(lambda: ZScoreNormalizer.from_data(x))
    bounded = _outcome(lambda: MinMaxNormalizer.from_bounds(low, high))
    for norm in (fitted, bounded):
        if not isinstance(norm, FrugalError):
            y = _outcome(lambda n=norm: n.transform(x))
            if not isinstance(y, FrugalError):
                assert np.all(np.isfinite(y))


# -- save_npz -------------------------------------------------------------------------------------

_metadata = st.one_of(
    _json_like,
    st.dictionaries(
        st.one_of(st.text(max_size=4), st.integers()),
        st.one_of(
            _json_like,
            st.binary(max_size=3),
            st.tuples(st.integers()),
            st.frozensets(st.integers(), max_size=2),
            st.builds(object),
            st.complex_numbers(),
        ),
        max_size=3,
    ),
)


@FUZZ
@given(
    kind=st.sampled_from(sorted(_GOOD)),
    metadata=_metadata,
    normalizer=st.sampled_from(
        [
            None,
            "minmax",
            ZScoreNormalizer([0.0, 0.0], [1.0, 1.0]),
            ZScoreNormalizer([0.0], [1.0]),
            TripletNormalizer(MinMaxNormalizer([0, 0], [1, 1]), MinMaxNormalizer([0], [1])),
            TripletNormalizer(MinMaxNormalizer([0], [1]), MinMaxNormalizer([0], [1])),
        ]
    ),
    target=st.sampled_from(["new.npz", "existing.npz", "sub/new.npz", "", "blocker/x.npz"]),
)
def test_save_refusals_write_nothing(
    kind: str, metadata: Any, normalizer: Any, target: str
) -> None:
    data = load_npz_bytes(_GOOD[kind])
    with _folder() as d:
        (d / "existing.npz").write_bytes(b"pre-existing content")
        (d / "blocker").write_text("a file where a folder is expected")
        before = _snapshot(d)
        path = d / target if target else d
        result = _outcome(lambda: save_npz(path, data, normalizer=normalizer, metadata=metadata))
        if isinstance(result, FrugalError):
            assert _snapshot(d) == before  # nothing written, nothing pre-existing overwritten
            assert not (d / "sub").exists()
        else:
            back = load_npz(path)
            expected = {} if metadata is None else json.loads(json.dumps(metadata, sort_keys=True))
            assert back.metadata == expected
            assert sorted(os.listdir(path.parent)) == sorted(  # no temporary file left
                {*before, path.name} if path.parent == d else {path.name}
            )


def load_npz_bytes(blob: bytes) -> Any:
    with _folder() as d:
        (d / "x.npz").write_bytes(blob)
        return load_npz(d / "x.npz").data


# -- Minari ---------------------------------------------------------------------------------------


@FUZZ
@given(dataset_id=st.text(max_size=30))
def test_from_minari_arbitrary_ids(dataset_id: str) -> None:
    pytest.importorskip("minari")
    with _folder() as d:
        old = os.environ.get("MINARI_DATASETS_PATH")
        os.environ["MINARI_DATASETS_PATH"] = str(d / "root")
        try:
            result = _outcome(lambda: from_minari(dataset_id))
        finally:
            if old is None:
                os.environ.pop("MINARI_DATASETS_PATH")
            else:
                os.environ["MINARI_DATASETS_PATH"] = old
        assert isinstance(result, FrugalError)  # the root is empty: nothing can be found
        assert not (d / "root").exists()
