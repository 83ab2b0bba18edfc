"""Inputs the data layer used to accept silently or crash on (issue 10, "Files and processes")."""

from __future__ import annotations

import hashlib
import io
import json
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from frugalrl.data import (
    MinMaxNormalizer,
    Trajectories,
    Transitions,
    TripletNormalizer,
    Triplets,
    ZScoreNormalizer,
    from_minari,
    load_npz,
    save_npz,
)
from frugalrl.errors import DataFormatError, FrugalError, ParameterError, ShapeError


def _one_line(exc: pytest.ExceptionInfo[FrugalError]) -> str:
    text = str(exc.value)
    assert text and "\n" not in text
    return text


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def triplets(rng: np.random.Generator) -> Triplets:
    return Triplets(rng.normal(size=(10, 3)), rng.normal(size=(10, 1)), rng.normal(size=(10, 3)))


@pytest.fixture
def episode(rng: np.random.Generator) -> Transitions:
    return Transitions(
        rng.normal(size=(5, 2)),
        rng.normal(size=(5, 1)),
        rng.normal(size=5),
        rng.normal(size=(5, 2)),
        np.zeros(5, bool),
        np.r_[np.zeros(4, bool), True],
    )


def _rewrite(src: Path, dst: Path, **changes: object) -> None:
    with np.load(src) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays.update({k: np.asarray(v) for k, v in changes.items()})
    np.savez(dst, **arrays)  # type: ignore[arg-type]


# -- silent acceptance turned into errors ---------------------------------------------------------


def test_empty_episode_lengths_with_steps_is_refused(tmp_path: Path, episode: Transitions) -> None:
    good = tmp_path / "t.npz"
    save_npz(good, Trajectories((episode, episode)))
    bad = tmp_path / "dropped.npz"
    _rewrite(good, bad, episode_lengths=np.zeros(0, dtype=np.int64))
    with pytest.raises(DataFormatError, match="empty but the file holds 10 steps") as info:
        load_npz(bad)
    _one_line(info)
    empty = tmp_path / "empty.npz"
    save_npz(empty, Trajectories(()))
    assert len(load_npz(empty).data) == 0  # zero episodes and zero steps is fine


@pytest.mark.parametrize(
    ("values", "word"),
    [
        (np.array([["1.5", "2"]] * 3), "text"),
        (np.array([[b"1", b"2"]] * 3), "text"),
        (np.ones((3, 2)) + 1j, "complex"),
        (np.zeros(3, dtype=[("a", "f8"), ("b", "f8")]), "structured"),
        ([[1.0, None]] * 3, "non-numeric"),
        ([[1.0, 2.0], [1.0]], "rectangular"),
        (np.array(["2026-01-01"] * 3, dtype="datetime64[D]"), "not numeric"),
    ],
)
def test_non_numeric_dtypes_are_refused_not_coerced(values: object, word: str) -> None:
    with pytest.raises(ShapeError, match=word) as info:
        Triplets(values, np.zeros((3, 1)), np.zeros((3, 2)))
    _one_line(info)
    with pytest.raises(ShapeError, match=word):
        Transitions(np.zeros((3, 2)), values, np.zeros(3), np.zeros((3, 2)), [0, 0, 0], [0, 0, 0])
    with pytest.raises(ShapeError, match=word):
        MinMaxNormalizer.from_data(values)  # type: ignore[arg-type]


def test_non_numeric_rewards_and_flags_are_refused() -> None:
    z, a = np.zeros((2, 1)), np.zeros((2, 1))
    with pytest.raises(ShapeError, match="rews holds text"):
        Transitions(z, a, np.array(["0", "1"]), z, [0, 0], [0, 0])
    with pytest.raises(ShapeError, match="terminated holds text"):
        Transitions(z, a, np.zeros(2), z, np.array(["False", "True"]), [0, 0])
    with pytest.raises(ShapeError, match="complex"):
        Transitions(z, a, np.zeros(2) + 0j, z, [0, 0], [0, 0])
    # booleans and integers stay accepted
    t = Transitions(
        np.array([[1], [2]], dtype=np.int32), [[True], [False]], [1, 2], z, [0, 1], [1, 0]
    )
    assert t.obs.dtype == np.float64 and t.terminated.tolist() == [False, True]


def test_text_arrays_in_a_file_are_refused(tmp_path: Path, triplets: Triplets) -> None:
    good = tmp_path / "g.npz"
    save_npz(good, triplets)
    bad = tmp_path / "text.npz"
    _rewrite(good, bad, obs=triplets.obs.astype(str))
    with pytest.raises(DataFormatError, match="obs holds text") as info:
        load_npz(bad)
    _one_line(info)


def test_zero_column_arrays_are_refused(tmp_path: Path, triplets: Triplets) -> None:
    with pytest.raises(ShapeError, match="0 columns"):
        Triplets(np.zeros((4, 0)), np.zeros((4, 1)), np.zeros((4, 0)))
    with pytest.raises(ShapeError, match="0 columns"):
        Triplets(np.zeros((4, 2)), np.zeros((4, 0)), np.zeros((4, 2)))
    assert len(Triplets(np.zeros((0, 2)), np.zeros((0, 1)), np.zeros((0, 2)))) == 0
    good = tmp_path / "g.npz"
    save_npz(good, triplets)
    bad = tmp_path / "zero.npz"
    _rewrite(good, bad, obs=np.zeros((10, 0)), next_obs=np.zeros((10, 0)))
    with pytest.raises(DataFormatError, match="0 columns"):
        load_npz(bad)


def test_normalizer_width_must_match_the_data(tmp_path: Path, triplets: Triplets) -> None:
    target = tmp_path / "n.npz"
    target.write_bytes(b"keep me")
    wrong = [
        ZScoreNormalizer.from_data(np.zeros((2, 2))),
        TripletNormalizer(MinMaxNormalizer([0, 0, 0], [1, 1, 1]), MinMaxNormalizer([0, 0], [1, 1])),
        TripletNormalizer(MinMaxNormalizer([0, 0], [1, 1]), MinMaxNormalizer([0], [1])),
    ]
    for norm in wrong:
        with pytest.raises(ParameterError, match="normalizer is for") as info:
            save_npz(target, triplets, normalizer=norm)
        _one_line(info)
    assert target.read_bytes() == b"keep me"  # refused: the existing file is untouched
    good = tmp_path / "g.npz"
    save_npz(good, triplets, normalizer=TripletNormalizer.from_data(triplets))
    bad = tmp_path / "b.npz"
    _rewrite(good, bad, normalizer_json=np.array(json.dumps(wrong[1].to_dict())))
    with pytest.raises(DataFormatError, match="normalizer is for 3 state and 2 action"):
        load_npz(bad)


# -- tracebacks turned into errors ----------------------------------------------------------------


def _with_member(src: Path, dst: Path, name: str, payload: bytes, compress: int) -> None:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", compression=compress) as zout:
        for item in zin.infolist():
            data = payload if item.filename == name else zin.read(item.filename)
            zout.writestr(item.filename, data)


@pytest.mark.parametrize("compress", [zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED])
@pytest.mark.parametrize("shape", [(10**12, 3), (2**40, 2**40), (10, 3)])
def test_npz_header_claiming_huge_arrays(
    tmp_path: Path, triplets: Triplets, compress: int, shape: tuple[int, int]
) -> None:
    good = tmp_path / "g.npz"
    save_npz(good, triplets)
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    bad = tmp_path / "huge.npz"
    _with_member(good, bad, "obs.npy", header.getvalue() + b"\0" * 64, compress)
    # Refused from the header, before any array is allocated: the peak of Python-tracked memory
    # (numpy allocations included) stays far below the claimed size.
    tracemalloc.start()
    try:
        with pytest.raises(DataFormatError, match="claims shape") as info:
            load_npz(bad)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 * 2**20
    _one_line(info)


def _nested(depth: int) -> object:
    obj: object = 1
    for _ in range(depth):
        obj = [obj]
    return obj


@pytest.mark.parametrize("depth", [150, 100_000])
def test_deeply_nested_json_in_a_file(tmp_path: Path, triplets: Triplets, depth: int) -> None:
    good = tmp_path / "g.npz"
    save_npz(good, triplets)
    text = "[" * depth + "]" * depth
    for key in ("metadata_json", "normalizer_json"):
        bad = tmp_path / f"deep-{key}.npz"
        wrapped = '{"a": ' + text + "}" if key == "metadata_json" else text
        _rewrite(good, bad, **{key: np.array(wrapped)})
        with pytest.raises(DataFormatError, match="nested deeper than 100") as info:
            load_npz(bad)
        _one_line(info)


def test_deeply_nested_or_circular_metadata_on_save(tmp_path: Path, triplets: Triplets) -> None:
    target = tmp_path / "m.npz"
    with pytest.raises(ParameterError, match="nested deeper"):
        save_npz(target, triplets, metadata={"deep": _nested(5000)})
    circular: dict[str, object] = {}
    circular["self"] = [circular, circular]
    with pytest.raises(ParameterError, match="refers to itself"):
        save_npz(target, triplets, metadata=circular)
    assert not target.exists()
    save_npz(target, triplets, metadata={"ok": _nested(90)})
    assert load_npz(target).metadata == {"ok": _nested(90)}


def test_folder_given_as_a_data_file(tmp_path: Path, triplets: Triplets) -> None:
    with pytest.raises(DataFormatError, match="is a folder, not a dataset file") as info:
        load_npz(tmp_path)
    _one_line(info)
    save_npz(tmp_path / "inside.npz", triplets)
    with pytest.raises(DataFormatError, match=r"it holds inside\.npz"):
        load_npz(tmp_path)
    with pytest.raises(DataFormatError, match="no such file"):
        load_npz(tmp_path / "absent.npz")
    with pytest.raises(ParameterError, match="is a folder"):
        save_npz(tmp_path, triplets)


def test_unwritable_target_is_a_clear_error(tmp_path: Path, triplets: Triplets) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(DataFormatError, match="cannot write") as info:
        save_npz(blocker / "sub" / "d.npz", triplets)
    _one_line(info)
    assert blocker.read_text() == "x"


def test_non_array_member_is_refused(tmp_path: Path, triplets: Triplets) -> None:
    good = tmp_path / "g.npz"
    save_npz(good, triplets)
    bad = tmp_path / "raw.npz"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            if item.filename == "kind.npy":
                zout.writestr("kind", b"triplets")  # raw bytes, not an array
            else:
                zout.writestr(item.filename, zin.read(item.filename))
    with pytest.raises(DataFormatError, match="'kind' is not a numpy array"):
        load_npz(bad)


def test_loading_never_changes_the_file(tmp_path: Path, triplets: Triplets) -> None:
    path = tmp_path / "g.npz"
    save_npz(path, triplets)
    before = _digest(path)
    load_npz(path)
    assert _digest(path) == before and [p.name for p in tmp_path.iterdir()] == ["g.npz"]


# -- Minari ---------------------------------------------------------------------------------------


def test_missing_minari_dataset_says_what_to_do(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("minari")
    root = tmp_path / "minari-root"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    with pytest.raises(DataFormatError) as info:
        from_minari("frugaltest/absent-v0")
    text = _one_line(info)
    assert "minari download frugaltest/absent-v0" in text and "MINARI_DATASETS_PATH" in text
    assert "download=True" not in text
    assert not root.exists()  # looking for a dataset creates no folder
    for bad_id in ("", "../../etc/passwd-v0", "/abs/x-v0"):
        with pytest.raises(ParameterError, match="not a Minari dataset id"):
            from_minari(bad_id)
    with pytest.raises(ParameterError, match=r"dataset id or a minari\.MinariDataset"):
        from_minari(42)
