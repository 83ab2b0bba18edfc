"""IRLResult persistence, the learned reward and its Gymnasium wrapper."""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.errors import DataFormatError, NonFiniteError, ParameterError
from frugalrl.irl import (
    IRLProblem,
    IRLResult,
    LearnedReward,
    OuterOptions,
    learned_reward_wrapper,
    solve_irl,
)


@pytest.fixture(scope="module")
def result(scalar0: IRLProblem) -> IRLResult:
    return solve_irl(scalar0, starts=[([0.6, 0.4], 0.5)])


def test_save_load_round_trip(result: IRLResult, tmp_path: Path) -> None:
    js, npz = result.save(tmp_path / "sub" / "irl")
    assert js.name == "irl.json" and npz.name == "irl.npz"
    loaded = IRLResult.load(tmp_path / "sub" / "irl")
    np.testing.assert_array_equal(loaded.theta, result.theta)
    np.testing.assert_array_equal(loaded.eta, result.eta)
    assert loaded.gamma == result.gamma and loaded.value == result.value
    assert loaded.multiplier == result.multiplier
    assert (loaded.converged, loaded.stop_reason, loaded.n_iterations) == (
        result.converged,
        result.stop_reason,
        result.n_iterations,
    )
    for name in ("theta", "gamma", "value", "grad_theta", "grad_gamma", "step"):
        np.testing.assert_array_equal(getattr(loaded.history, name), getattr(result.history, name))
    np.testing.assert_array_equal(loaded.start_values, result.start_values)
    assert loaded.settings == result.settings
    assert loaded.reward_features is not None and result.reward_features is not None
    np.testing.assert_array_equal(loaded.reward_features.matrices, result.reward_features.matrices)
    s, a = np.array([[0.3], [-0.5]]), np.array([[0.1], [0.2]])
    np.testing.assert_array_equal(loaded.reward_function()(s, a), result.reward_function()(s, a))
    # No temporary files left behind; the suffix form of the prefix works too.
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["irl.json", "irl.npz"]
    assert IRLResult.load(tmp_path / "sub" / "irl.json").value == result.value


def test_saved_json_is_readable(result: IRLResult, tmp_path: Path) -> None:
    js, _ = result.save(tmp_path / "r")
    meta = json.loads(js.read_text())
    assert meta["format"] == "frugalrl.irl.IRLResult" and meta["version"] == 2
    assert len(meta["npz_sha256"]) == 64
    assert meta["validation"]["method"] == "lqg_riccati"
    assert meta["settings"]["problem"]["M"] == "inf"
    assert meta["settings"]["problem"]["info"]["setting"] == "scalar_lqg"


def test_load_errors(result: IRLResult, tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="no IRL result"):
        IRLResult.load(tmp_path / "missing")
    js, npz = result.save(tmp_path / "r")
    js.write_text("{not json")
    with pytest.raises(DataFormatError, match="JSON"):
        IRLResult.load(tmp_path / "r")
    result.save(tmp_path / "r")
    meta = json.loads(js.read_text())
    meta["version"] = 99
    js.write_text(json.dumps(meta))
    with pytest.raises(DataFormatError, match="version"):
        IRLResult.load(tmp_path / "r")
    result.save(tmp_path / "r")
    npz.write_bytes(b"truncated")
    with pytest.raises(DataFormatError, match="npz"):
        IRLResult.load(tmp_path / "r")
    result.save(tmp_path / "r")
    meta = json.loads(js.read_text())
    meta["gamma"] = 1.5
    js.write_text(json.dumps(meta))
    with pytest.raises(DataFormatError, match="inconsistent"):
        IRLResult.load(tmp_path / "r")


def _resave_npz_with_digest(js: Path, npz: Path, arrays: dict[str, np.ndarray]) -> None:
    """Rewrite the npz and the JSON's digest together (a consistent but altered pair)."""
    import hashlib

    np.savez(npz, **arrays)
    meta = json.loads(js.read_text())
    meta["npz_sha256"] = hashlib.sha256(npz.read_bytes()).hexdigest()
    js.write_text(json.dumps(meta))


def test_load_refuses_a_missing_array(result: IRLResult, tmp_path: Path) -> None:
    js, npz = result.save(tmp_path / "r")
    with np.load(npz) as d:
        arrays = {k: d[k] for k in d.files if k != "history_step"}
    _resave_npz_with_digest(js, npz, arrays)
    with pytest.raises(DataFormatError, match="history_step"):
        IRLResult.load(tmp_path / "r")


@pytest.mark.parametrize("cut", [0.1, 0.5, 0.9, 0.99])
def test_load_corrupt_or_truncated_npz_is_a_data_format_error(
    result: IRLResult, tmp_path: Path, cut: float
) -> None:
    """BadZipFile, zlib.error, EOFError, ... all become DataFormatError, with or without a
    matching digest (a file damaged after a consistent save, or by a writer that also updated
    the JSON)."""
    js, npz = result.save(tmp_path / "r")
    blob = npz.read_bytes()
    npz.write_bytes(blob[: int(cut * len(blob))])
    with pytest.raises(DataFormatError, match="SHA-256"):
        IRLResult.load(tmp_path / "r")
    import hashlib

    for damaged in (
        blob[: int(cut * len(blob))],
        blob[: len(blob) // 2]
        + bytes(b ^ 0xFF for b in blob[len(blob) // 2 : len(blob) // 2 + 64])
        + blob[len(blob) // 2 + 64 :],
    ):
        npz.write_bytes(damaged)
        meta = json.loads(js.read_text())
        meta["npz_sha256"] = hashlib.sha256(damaged).hexdigest()
        js.write_text(json.dumps(meta))
        with pytest.raises(DataFormatError):
            IRLResult.load(tmp_path / "r")


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("converged", "false", "converged"),
        ("converged", 0, "converged"),
        ("n_iterations", 2.7, "n_iterations"),
        ("n_iterations", True, "n_iterations"),
        ("n_iterations", 10_000, "n_iterations"),
        ("gamma", "0.5", "gamma"),
        ("gamma", True, "gamma"),
        ("value", None, "value"),
        ("value", "inf", "value"),
        ("theta", [0.5, "0.5"], "theta"),
        ("theta", [0.5, 0.2, 0.3], "history"),
        ("theta", "[0.5, 0.5]", "theta"),
        ("eta", [], "eta"),
        ("multiplier", -1.0, "multiplier"),
        ("multiplier", "nan", "multiplier"),
        ("inner_status", "unbounded", "inner_status"),
        ("stop_reason", 3, "stop_reason"),
        ("settings", [], "settings"),
        ("reward_features", {"state_dim": "1", "names": ["a", "b"]}, "state_dim"),
        ("reward_features", {"state_dim": 1, "names": [1, 2]}, "names"),
        ("validation", {"flagged": "no"}, "validation"),
        ("validation", "ok", "validation"),
    ],
)
def test_load_refuses_fields_of_the_wrong_type_shape_or_range(
    result: IRLResult, tmp_path: Path, key: str, value: object, match: str
) -> None:
    js, _ = result.save(tmp_path / "r")
    meta = json.loads(js.read_text())
    meta[key] = value
    js.write_text(json.dumps(meta))
    with pytest.raises(DataFormatError, match=match):
        IRLResult.load(tmp_path / "r")


def test_load_refuses_a_flag_of_the_wrong_type(result: IRLResult, tmp_path: Path) -> None:
    js, _ = result.save(tmp_path / "r")
    meta = json.loads(js.read_text())
    meta["validation"]["flagged"] = "false"
    js.write_text(json.dumps(meta))
    with pytest.raises(DataFormatError, match="flagged"):
        IRLResult.load(tmp_path / "r")
    meta["validation"]["flagged"] = False
    meta["extra"] = 1
    js.write_text(json.dumps(meta))
    with pytest.raises(DataFormatError, match="unknown keys"):
        IRLResult.load(tmp_path / "r")


def test_load_refuses_arrays_of_the_wrong_dtype(result: IRLResult, tmp_path: Path) -> None:
    js, npz = result.save(tmp_path / "r")
    with np.load(npz) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["start_values"] = np.array(["a"] * arrays["start_values"].size)
    _resave_npz_with_digest(js, npz, arrays)
    with pytest.raises(DataFormatError, match="dtype"):
        IRLResult.load(tmp_path / "r")


def test_a_mixed_old_new_pair_is_refused(scalar0: IRLProblem, tmp_path: Path) -> None:
    """A kill between the two writes of a save leaves the new npz beside the old JSON (the JSON
    is written last): load must refuse the pair, never mix two results."""
    old = solve_irl(scalar0, starts=[([0.6, 0.4], 0.5)], options=OuterOptions(max_iter=3))
    new = solve_irl(scalar0, starts=[([0.2, 0.8], 0.3)])
    js, _ = old.save(tmp_path / "r")
    old_json = js.read_bytes()
    new.save(tmp_path / "r")
    js.write_bytes(old_json)  # as if the JSON rename of the second save never happened
    with pytest.raises(DataFormatError, match="mixed"):
        IRLResult.load(tmp_path / "r")
    new.save(tmp_path / "r")
    assert IRLResult.load(tmp_path / "r").value == new.value


def test_bad_fields_are_refused_in_memory(result: IRLResult) -> None:
    with pytest.raises(ParameterError, match="settings"):
        IRLResult(**{**result.__dict__, "settings": {"x": float("nan")}})
    with pytest.raises(ParameterError, match="converged"):
        IRLResult(**{**result.__dict__, "converged": "false"})
    with pytest.raises(ParameterError, match="validation"):
        IRLResult(**{**result.__dict__, "validation": {"flagged": False}})


def test_validation_round_trips(result: IRLResult, tmp_path: Path) -> None:
    assert result.validation is not None and not result.flagged
    result.save(tmp_path / "r")
    loaded = IRLResult.load(tmp_path / "r")
    assert loaded.validation == result.validation


def test_learned_reward_is_phi_theta(result: IRLResult, scalar0: IRLProblem) -> None:
    r = result.reward_function()
    assert r.gamma == result.gamma
    s = np.linspace(-1, 1, 7).reshape(-1, 1)
    a = np.linspace(0.5, -0.5, 7).reshape(-1, 1)
    phi = np.asarray(scalar0.reward_features(s, a))
    np.testing.assert_allclose(r(s, a), phi @ result.theta)
    custom = result.reward_function(lambda s, a: np.hstack([s, a]))
    np.testing.assert_allclose(custom(s, a), np.hstack([s, a]) @ result.theta)
    with pytest.raises(NonFiniteError):
        LearnedReward(lambda s, a: np.full((len(s), 2), np.nan), result.theta, 0.5)(s, a)


def test_result_without_serializable_features_needs_them(result: IRLResult) -> None:
    bare = IRLResult(
        theta=result.theta,
        gamma=result.gamma,
        eta=result.eta,
        value=result.value,
        multiplier=result.multiplier,
        inner_status=result.inner_status,
        converged=result.converged,
        stop_reason=result.stop_reason,
        n_iterations=result.n_iterations,
        history=result.history,
        start_points=result.start_points,
        start_values=result.start_values,
    )
    with pytest.raises(ParameterError, match="reward_features"):
        bare.reward_function()
    with pytest.raises(NonFiniteError):
        IRLResult(**{**bare.__dict__, "value": math.inf})


def test_gymnasium_wrapper(result: IRLResult) -> None:
    import frugalrl.envs  # noqa: F401  (registers the frugalrl ids)

    env = learned_reward_wrapper(
        gym.make("frugalrl/ScalarLQG-v0", action_bound=None, state_bound=None), result
    )
    obs, _ = env.reset(seed=0)
    action = np.array([0.25])
    _, reward, _, _, info = env.step(action)
    expected = result.reward_function()(np.reshape(obs, (1, -1)), action.reshape(1, -1))[0]
    assert reward == pytest.approx(expected)
    assert "original_reward" in info
    assert info["original_reward"] == pytest.approx(-(float(obs[0]) ** 2) - 0.25**2)
    assert env.reward_fn.gamma == result.gamma  # type: ignore[attr-defined]
    env.close()
