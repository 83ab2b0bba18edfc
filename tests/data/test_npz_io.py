"""Tests of frugalrl.data.io: round trips with normalizer and metadata, and every bad file."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from frugalrl.data import (
    FORMAT_VERSION,
    MinMaxNormalizer,
    Trajectories,
    Transitions,
    TripletNormalizer,
    Triplets,
    ZScoreNormalizer,
    load_npz,
    save_npz,
)
from frugalrl.errors import DataFormatError, ParameterError


@pytest.fixture
def triplets(rng: np.random.Generator) -> Triplets:
    return Triplets(rng.normal(size=(20, 3)), rng.normal(size=(20, 1)), rng.normal(size=(20, 3)))


@pytest.fixture
def good_file(tmp_path: Path, triplets: Triplets) -> Path:
    path = tmp_path / "good.npz"
    save_npz(path, triplets, metadata={"env": "Pendulum-v1", "seed": 3})
    return path


def _rewrite(src: Path, dst: Path, **changes: object) -> None:
    """Copy the npz at ``src`` to ``dst`` with keys replaced (value None: key removed)."""
    with np.load(src) as npz:
        arrays = {k: npz[k] for k in npz.files}
    for k, v in changes.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = np.asarray(v)
    np.savez(dst, **arrays)  # type: ignore[arg-type]


def test_round_trip_with_normalizer_and_metadata(tmp_path: Path, triplets: Triplets) -> None:
    tn = TripletNormalizer.from_data(triplets)
    path = tmp_path / "sub" / "z.npz"
    save_npz(path, tn.transform(triplets), normalizer=tn, metadata={"a": [1, 2], "b": None})
    loaded = load_npz(path, kind="triplets")
    assert loaded.kind == "triplets"
    assert loaded.metadata == {"a": [1, 2], "b": None}
    assert isinstance(loaded.normalizer, TripletNormalizer)
    assert isinstance(loaded.data, Triplets)
    restored = loaded.normalizer.inverse_transform(loaded.data)
    np.testing.assert_allclose(restored.stacked(), triplets.stacked())


def test_single_normalizer_and_no_extras(tmp_path: Path, triplets: Triplets) -> None:
    save_npz(tmp_path / "a", triplets, normalizer=ZScoreNormalizer.from_data(triplets.obs))
    loaded = load_npz(tmp_path / "a")  # written at exactly the path given, no suffix added
    assert isinstance(loaded.normalizer, ZScoreNormalizer)
    save_npz(tmp_path / "b.npz", triplets)
    plain = load_npz(tmp_path / "b.npz")
    assert plain.normalizer is None and plain.metadata == {}


def test_file_loads_without_pickle_and_has_version(good_file: Path) -> None:
    with np.load(good_file, allow_pickle=False) as npz:
        assert int(npz["format_version"]) == FORMAT_VERSION
        assert str(npz["kind"]) == "triplets"
        assert all(npz[k].dtype != object for k in npz.files)


def test_no_temp_files_left(tmp_path: Path, triplets: Triplets) -> None:
    save_npz(tmp_path / "z.npz", triplets)
    assert [p.name for p in tmp_path.iterdir()] == ["z.npz"]


def test_wrong_kind_requested(good_file: Path) -> None:
    with pytest.raises(DataFormatError, match="holds triplets, expected transitions"):
        load_npz(good_file, kind="transitions")
    with pytest.raises(ParameterError, match="kind must be one of"):
        load_npz(good_file, kind="episodes")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="no such file"):
        load_npz(tmp_path / "absent.npz")


def test_not_an_npz(tmp_path: Path) -> None:
    path = tmp_path / "text.npz"
    path.write_text("hello, I am not a zip file\n")
    with pytest.raises(DataFormatError, match=r"not an .npz file"):
        load_npz(path)


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.npz"
    path.write_bytes(b"")
    with pytest.raises(DataFormatError):
        load_npz(path)


def test_npy_file(tmp_path: Path) -> None:
    path = tmp_path / "arr.npy"
    np.save(path, np.zeros(3))
    with pytest.raises(DataFormatError, match=r"single .npy array"):
        load_npz(path)


@pytest.mark.parametrize("keep", [0.3, 0.6, 0.9, 0.99])
def test_truncated_file(tmp_path: Path, good_file: Path, keep: float) -> None:
    data = good_file.read_bytes()
    path = tmp_path / "cut.npz"
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(DataFormatError, match=r"corrupt or truncated|not a readable"):
        load_npz(path)


def test_corrupt_member(tmp_path: Path, good_file: Path) -> None:
    data = bytearray(good_file.read_bytes())
    # flip bytes inside the compressed payload of the first member (after its local header)
    for i in range(60, 90):
        data[i] ^= 0xFF
    path = tmp_path / "flipped.npz"
    path.write_bytes(bytes(data))
    with pytest.raises(DataFormatError):
        load_npz(path)


def test_pickled_object_array(tmp_path: Path, good_file: Path) -> None:
    path = tmp_path / "pickled.npz"
    _rewrite(good_file, path, metadata_json=np.array([{"evil": 1}], dtype=object))
    with pytest.raises(DataFormatError, match="pickled"):
        load_npz(path)


def test_other_npz(tmp_path: Path) -> None:
    path = tmp_path / "foreign.npz"
    np.savez(path, x=np.zeros(3))
    with pytest.raises(DataFormatError, match="not a frugalrl dataset"):
        load_npz(path)


def test_wrong_version(tmp_path: Path, good_file: Path) -> None:
    path = tmp_path / "v99.npz"
    _rewrite(good_file, path, format_version=np.int64(99))
    with pytest.raises(DataFormatError, match=f"version 99.*reads version {FORMAT_VERSION}"):
        load_npz(path)


@pytest.mark.parametrize("key", ["format_version", "kind", "obs", "next_obs", "metadata_json"])
def test_missing_key(tmp_path: Path, good_file: Path, key: str) -> None:
    path = tmp_path / "missing.npz"
    _rewrite(good_file, path, **{key: None})
    with pytest.raises(DataFormatError, match=f"lacks the key '{key}'"):
        load_npz(path)


def test_invalid_contents(tmp_path: Path, good_file: Path) -> None:
    path = tmp_path / "bad.npz"
    _rewrite(good_file, path, acts=np.zeros((5, 1)))
    with pytest.raises(DataFormatError, match=r"invalid triplets.*rows"):
        load_npz(path)
    _rewrite(good_file, path, obs=np.full((20, 3), np.nan))
    with pytest.raises(DataFormatError, match=r"invalid triplets.*NaN"):
        load_npz(path)
    _rewrite(good_file, path, kind=np.array("images"))
    with pytest.raises(DataFormatError, match="unknown dataset kind"):
        load_npz(path)
    _rewrite(good_file, path, metadata_json=np.array("{not json"))
    with pytest.raises(DataFormatError, match="not valid JSON"):
        load_npz(path)
    _rewrite(good_file, path, normalizer_json=np.array('{"kind": "minmax"}'))
    with pytest.raises(DataFormatError, match="lacks key"):
        load_npz(path)


def test_trajectory_lengths_inconsistent(tmp_path: Path, rng: np.random.Generator) -> None:
    ep = Transitions(
        rng.normal(size=(4, 2)),
        rng.normal(size=(4, 1)),
        np.zeros(4),
        rng.normal(size=(4, 2)),
        np.zeros(4, bool),
        np.zeros(4, bool),
    )
    good = tmp_path / "t.npz"
    save_npz(good, Trajectories((ep, ep)))
    bad = tmp_path / "tb.npz"
    _rewrite(good, bad, episode_lengths=np.array([4, 5]))
    with pytest.raises(DataFormatError, match="sum to 9 but there are 8"):
        load_npz(bad)
    _rewrite(good, bad, episode_lengths=np.array([[4, 4]]))
    with pytest.raises(DataFormatError, match="episode_lengths"):
        load_npz(bad)


def test_bad_save_arguments(tmp_path: Path, triplets: Triplets) -> None:
    with pytest.raises(ParameterError, match="JSON-serializable"):
        save_npz(tmp_path / "x.npz", triplets, metadata={"f": object()})
    with pytest.raises(ParameterError, match="JSON-serializable"):
        save_npz(tmp_path / "x.npz", triplets, metadata={"nan": float("nan")})
    with pytest.raises(ParameterError, match="saves Triplets"):
        save_npz(tmp_path / "x.npz", np.zeros(3))  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="normalizer must be"):
        save_npz(tmp_path / "x.npz", triplets, normalizer="minmax")  # type: ignore[arg-type]
    assert not (tmp_path / "x.npz").exists()


def test_minmax_normalizer_saved(tmp_path: Path, triplets: Triplets) -> None:
    norm = MinMaxNormalizer.from_bounds([-1, -1, -8], [1, 1, 8])
    save_npz(tmp_path / "m.npz", triplets, normalizer=norm)
    back = load_npz(tmp_path / "m.npz").normalizer
    assert isinstance(back, MinMaxNormalizer)
    np.testing.assert_array_equal(back.high, [1, 1, 8])


def test_zip_with_garbage_member(tmp_path: Path, good_file: Path) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(good_file) as src, zipfile.ZipFile(buf, "w") as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "obs.npy":
                data = b"\x93NUMPY garbage header"
            dst.writestr(info.filename, data)
    path = tmp_path / "garbage.npz"
    path.write_bytes(buf.getvalue())
    with pytest.raises(DataFormatError):
        load_npz(path)
