"""Tampered, garbage and oversized IRL results (issue 19, "tampered artefacts accepted").

:meth:`IRLResult.load` checks values, not only types and shapes: ``θ*`` and every iterate in the
set Θ the result records, ``γ* ≤ γ_max``, ``F* ≥ 0``, ``η*`` of the policy's length, ``θ*, γ*,
F*`` the last iterate of the history, the reward features present when they were quadratic
forms. Anything in either file loads or raises a one-line :class:`~frugalrl.errors.FrugalError`.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import io
import json
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import frugalrl.irl.result as result_mod
from frugalrl.errors import DataFormatError, FrugalError, ParameterError, ShapeError
from frugalrl.irl import IRLProblem, IRLResult, solve_irl

from .conftest import make_random_problem

EXAMPLES = int(os.environ.get("FRUGALRL_FUZZ_EXAMPLES", "40"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@pytest.fixture(scope="module")
def result(scalar0: IRLProblem) -> IRLResult:
    return solve_irl(scalar0, starts=[([0.6, 0.4], 0.5)])


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert text.strip() and "\n" not in text, f"{type(exc).__name__}: {text!r}"
    return text


def _edit(js: Path, change: Callable[[dict[str, Any]], None]) -> None:
    meta = json.loads(js.read_text())
    change(meta)
    js.write_text(json.dumps(meta))


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def change(meta: dict[str, Any]) -> None:
        node = meta
        *parents, last = path.split(".")
        for key in parents:
            node = node[key]
        node[last] = value

    return change


def _drop(path: str) -> Callable[[dict[str, Any]], None]:
    def change(meta: dict[str, Any]) -> None:
        node = meta
        *parents, last = path.split(".")
        for key in parents:
            node = node[key]
        del node[last]

    return change


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (_set("theta", [5.0, -3.0]), "outside the simplex"),
        (_set("theta", [1.0, 0.0]), "theta is not the last iterate"),
        (_set("value", -1.0), "value F must be >= 0"),
        (_set("value", 0.5), "value is not the last iterate"),
        (_set("gamma", 0.3), "gamma is not the last iterate"),
        (_set("eta", [0.1, 0.2]), "n_params=1"),
        (_set("reward_features", None), "reward_features is null"),
        (_set("settings.problem.theta_set", "cube"), "simplex or ball"),
        (_set("settings.problem.reward_dim", 3), "reward_dim=3"),
        (_set("settings.problem.n_params", True), "n_params must be an integer"),
        (_set("settings.problem.gamma_max", -0.5), r"gamma_max must lie in \(0, 1\)"),
        (_set("settings.problem", "simplex"), "settings\\['problem'\\] must record"),
        (_drop("settings.problem.theta_set"), "theta_set"),
        (_drop("settings.problem"), "settings\\['problem'\\] must record"),
    ],
)
def test_values_outside_their_range_are_refused(
    result: IRLResult, tmp_path: Path, change: Callable[[dict[str, Any]], None], match: str
) -> None:
    """Before issue 19, theta=[5, -3], value=-1, a wrong-length eta and reward_features=null
    all loaded."""
    js, _ = result.save(tmp_path / "r")
    assert IRLResult.load(tmp_path / "r").value == result.value
    _edit(js, change)
    with pytest.raises(DataFormatError, match=match) as info:
        IRLResult.load(tmp_path / "r")
    _one_line(info.value)


def _resave_npz(js: Path, npz: Path, arrays: dict[str, np.ndarray]) -> None:
    """Rewrite the npz and the JSON's digest together (a consistent but altered pair)."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    npz.write_bytes(buf.getvalue())
    _edit(js, _set("npz_sha256", hashlib.sha256(buf.getvalue()).hexdigest()))


def _arrays(npz: Path) -> dict[str, np.ndarray]:
    with np.load(npz) as d:
        return {k: d[k] for k in d.files}


def test_history_iterates_outside_theta_or_gamma_range_are_refused(
    result: IRLResult, tmp_path: Path
) -> None:
    js, npz = result.save(tmp_path / "r")
    arrays = _arrays(npz)
    arrays["history_theta"] = arrays["history_theta"].copy()
    arrays["history_theta"][0] = [2.0, -1.0]
    _resave_npz(js, npz, arrays)
    with pytest.raises(DataFormatError, match="iterate of the history lies outside the simplex"):
        IRLResult.load(tmp_path / "r")
    js, npz = result.save(tmp_path / "r")
    arrays = _arrays(npz)
    arrays["history_gamma"] = np.full_like(arrays["history_gamma"], 0.995)
    _resave_npz(js, npz, arrays)
    with pytest.raises(DataFormatError, match=r"outside \[0, 0.99\]"):
        IRLResult.load(tmp_path / "r")
    js, npz = result.save(tmp_path / "r")
    arrays = _arrays(npz)
    arrays["start_values"] = -np.abs(arrays["start_values"]) - 1.0
    _resave_npz(js, npz, arrays)
    with pytest.raises(DataFormatError, match="values of F must be >= 0"):
        IRLResult.load(tmp_path / "r")


def test_a_ball_result_is_checked_against_the_ball(tmp_path: Path) -> None:
    problem = make_random_problem(1, theta_set="ball", n_theta=2)
    res = solve_irl(problem)
    assert res.settings["problem"]["theta_set"] == "ball"
    res.save(tmp_path / "b")
    assert np.linalg.norm(IRLResult.load(tmp_path / "b").theta) <= 1 + 1e-9
    js = tmp_path / "b.json"
    _edit(js, _set("theta", [0.9, 0.9]))
    with pytest.raises(DataFormatError, match="outside the ball"):
        IRLResult.load(tmp_path / "b")


def test_null_reward_features_stay_legitimate_for_other_features(
    result: IRLResult, tmp_path: Path
) -> None:
    """A result whose reward features are not quadratic forms saves them as null and loads;
    using its reward then needs the features, with a clear error."""
    problem = dict(result.settings["problem"], reward_features="my_features")
    plain = dataclasses.replace(
        result, reward_features=None, settings={**result.settings, "problem": problem}
    )
    plain.save(tmp_path / "p")
    loaded = IRLResult.load(tmp_path / "p")
    assert loaded.reward_features is None
    with pytest.raises(ParameterError, match="pass reward_features") as info:
        loaded.reward_function()
    _one_line(info.value)


def test_in_memory_results_are_checked_too(result: IRLResult) -> None:
    with pytest.raises(ParameterError, match="value F must be >= 0"):
        dataclasses.replace(result, value=-1e-3)
    with pytest.raises(ParameterError, match="outside the simplex"):
        dataclasses.replace(result, theta=np.array([5.0, -3.0]))
    with pytest.raises(ShapeError, match="n_params=1"):
        dataclasses.replace(result, eta=np.zeros(3))
    bare = dataclasses.replace(result, settings={})  # no recorded problem: not checkable
    with pytest.raises(ParameterError, match="settings\\['problem'\\] must record"):
        bare.save(Path(tempfile.gettempdir()) / "never-written")
    assert not (Path(tempfile.gettempdir()) / "never-written.json").exists()


def test_npz_headers_claiming_huge_arrays_are_refused_before_allocating(
    result: IRLResult, tmp_path: Path
) -> None:
    js, npz = result.save(tmp_path / "r")
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (10**12,)}
    )
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(npz) as zin, zipfile.ZipFile(buf, "w") as zout:
        for item in zin.infolist():
            payload = zin.read(item.filename)
            if item.filename == "history_step.npy":
                payload = header.getvalue() + b"\0" * 64
            zout.writestr(item.filename, payload)
    npz.write_bytes(buf.getvalue())
    _edit(js, _set("npz_sha256", hashlib.sha256(buf.getvalue()).hexdigest()))
    start = time.monotonic()
    with pytest.raises(DataFormatError, match="claims shape") as info:
        IRLResult.load(tmp_path / "r")
    assert time.monotonic() - start < 5
    _one_line(info.value)


def test_oversized_and_non_regular_files_are_refused(
    result: IRLResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    js, npz = result.save(tmp_path / "r")
    monkeypatch.setattr(result_mod, "JSON_MAX_BYTES", 100)
    with pytest.raises(DataFormatError, match=r"IRL result metadata .* more than the 100 bytes"):
        IRLResult.load(tmp_path / "r")
    monkeypatch.setattr(result_mod, "JSON_MAX_BYTES", 2**20)
    monkeypatch.setattr(result_mod, "NPZ_MAX_BYTES", npz.stat().st_size - 1)
    with pytest.raises(DataFormatError, match=r"IRL result arrays .* more than the"):
        IRLResult.load(tmp_path / "r")
    monkeypatch.undo()
    npz.unlink()
    npz.symlink_to("/dev/zero")
    with pytest.raises(DataFormatError, match="character device"):
        IRLResult.load(tmp_path / "r")
    js.unlink()
    js.mkdir()
    with pytest.raises(DataFormatError, match="folder"):
        IRLResult.load(tmp_path / "r")


def test_non_json_constants_are_refused(result: IRLResult, tmp_path: Path) -> None:
    js, _ = result.save(tmp_path / "r")
    js.write_text(js.read_text().replace('"value": ', '"value": NaN, "x": ', 1))
    with pytest.raises(DataFormatError):
        IRLResult.load(tmp_path / "r")


# -- fuzzing ---------------------------------------------------------------------------------------


@functools.cache
def _saved() -> dict[str, bytes]:
    from frugalrl.irl import scalar_lqg_irl_problem

    problem = scalar_lqg_irl_problem(0.0, rng=np.random.default_rng(0), preset="thesis-literal")
    res = solve_irl(problem, starts=[([0.6, 0.4], 0.5)])
    with tempfile.TemporaryDirectory() as tmp:
        res.save(Path(tmp) / "r")
        return {p.name: p.read_bytes() for p in Path(tmp).iterdir()}


def _load_outcome(files: dict[str, bytes]) -> Any:
    """Load the pair: the result (checked to be valid), or the one-line FrugalError raised."""
    with tempfile.TemporaryDirectory() as tmp:
        for name, data in files.items():
            (Path(tmp) / name).write_bytes(data)
        try:
            loaded = IRLResult.load(Path(tmp) / "r")
        except FrugalError as exc:
            _one_line(exc)
            return exc
        assert {p.name: p.read_bytes() for p in Path(tmp).iterdir()} == files
    problem = loaded.settings["problem"]
    assert loaded.value >= 0 and loaded.eta.size == problem["n_params"]
    if problem["theta_set"] == "simplex":
        assert np.all(loaded.theta >= -1e-9) and abs(loaded.theta.sum() - 1) < 1e-8
    else:
        assert np.linalg.norm(loaded.theta) <= 1 + 1e-9
    assert 0 <= loaded.gamma <= problem["gamma_max"] + 1e-9
    return loaded


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    if isinstance(node, dict):
        items: Any = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        items = ()
    for key, child in items:
        out.append((*prefix, key))
        out.extend(_paths(child, (*prefix, key)))
    return out


_JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**6), 10**6)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.sampled_from(["inf", "simplex", "ball", "optimal", "QuadraticFormFeatures"])
    | st.text(max_size=6),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)


@FUZZ
@given(data=st.data())
def test_fuzz_json_edits(data: st.DataObject) -> None:
    files = _saved()
    meta = json.loads(files["r.json"])
    paths = [p for p in _paths(meta) if p != ("npz_sha256",)]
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
    _load_outcome({**files, "r.json": json.dumps(edited).encode()})


@FUZZ
@given(part=st.sampled_from(["r.json", "r.npz"]), blob=st.binary(max_size=300))
def test_fuzz_garbage_files(part: str, blob: bytes) -> None:
    assert isinstance(_load_outcome({**_saved(), part: blob}), DataFormatError)


@FUZZ
@given(data=st.data())
def test_fuzz_damaged_npz_with_a_matching_digest(data: st.DataObject) -> None:
    files = _saved()
    blob = bytearray(files["r.npz"])
    for _ in range(data.draw(st.integers(1, 8), label="edits")):
        blob[data.draw(st.integers(0, len(blob) - 1))] = data.draw(st.integers(0, 255))
    cut = bytes(blob[: data.draw(st.integers(1, len(blob)), label="length")])
    meta = json.loads(files["r.json"])
    meta["npz_sha256"] = hashlib.sha256(cut).hexdigest()
    _load_outcome({"r.json": json.dumps(meta).encode(), "r.npz": cut})


@FUZZ
@given(
    name=st.sampled_from(["history_theta", "history_gamma", "history_value", "start_values"]),
    values=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), max_size=6),
)
def test_fuzz_array_values_with_a_matching_digest(name: str, values: list[float]) -> None:
    files = _saved()
    with np.load(io.BytesIO(files["r.npz"])) as d:
        arrays = {k: d[k] for k in d.files}
    old = arrays[name]
    new = np.resize(np.array(values or [0.0]), old.size).reshape(old.shape)
    arrays[name] = new
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    meta = json.loads(files["r.json"])
    meta["npz_sha256"] = hashlib.sha256(buf.getvalue()).hexdigest()
    _load_outcome({"r.json": json.dumps(meta).encode(), "r.npz": buf.getvalue()})


def test_the_untouched_pair_loads() -> None:
    assert isinstance(_load_outcome(_saved()), IRLResult)
