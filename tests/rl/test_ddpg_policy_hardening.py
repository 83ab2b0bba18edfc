"""Tampered, garbage and oversized DDPG policy files (issue 19).

:func:`load_ddpg_policy` reads the file with a size limit, bounds the actor's parameter count
computed from the saved layer sizes before building any network, refuses NaN or infinite
weights and expanded tensor views, and loads with ``torch.load(weights_only=True)``. Anything
in the file loads or raises a one-line :class:`~frugalrl.errors.FrugalError`.
"""

from __future__ import annotations

import copy
import functools
import io
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import frugalrl.rl.ddpg as ddpg_mod
from frugalrl.errors import DataFormatError, FrugalError
from frugalrl.rl.ddpg import THESIS_DDPG, load_ddpg_policy, make_ddpg, save_ddpg_policy

EXAMPLES = int(os.environ.get("FRUGALRL_FUZZ_EXAMPLES", "40"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


@functools.cache
def _saved() -> bytes:
    model = make_ddpg(gym.make("Pendulum-v1"), replace(THESIS_DDPG, learning_starts=100), seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        save_ddpg_policy(model, Path(tmp) / "p.pt")
        return (Path(tmp) / "p.pt").read_bytes()


def _payload() -> dict[str, Any]:
    out: dict[str, Any] = torch.load(io.BytesIO(_saved()), weights_only=True)
    return out


def _write(path: Path, payload: dict[str, Any]) -> Path:
    torch.save(payload, path)
    return path


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert text.strip() and "\n" not in text, f"{type(exc).__name__}: {text!r}"
    return text


def test_the_saved_policy_loads(tmp_path: Path) -> None:
    path = tmp_path / "p.pt"
    path.write_bytes(_saved())
    actor = load_ddpg_policy(path)
    assert actor.predict(np.zeros((1, 3), dtype=np.float32), deterministic=True)[0].shape == (1, 1)


@pytest.mark.parametrize("width", [10**9, 10**12])
def test_huge_layer_sizes_are_refused_before_building(tmp_path: Path, width: int) -> None:
    """Before issue 19, net_arch=[10**9] made the loader allocate 12 GB (RuntimeError)."""
    payload = _payload()
    payload["net_arch"] = [width]
    start = time.monotonic()
    with pytest.raises(DataFormatError, match=r"parameters, more than the .* limit") as info:
        load_ddpg_policy(_write(tmp_path / "p.pt", payload))
    assert time.monotonic() - start < 5
    _one_line(info.value)


def test_layer_sizes_that_do_not_match_the_weights_are_refused(tmp_path: Path) -> None:
    payload = _payload()
    payload["net_arch"] = [32, 32]
    with pytest.raises(DataFormatError, match="do not fit the saved layers"):
        load_ddpg_policy(_write(tmp_path / "p.pt", payload))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_weights_are_refused(tmp_path: Path, bad: float) -> None:
    """Before issue 19 NaN weights loaded (and acted NaN)."""
    payload = _payload()
    key = next(k for k in payload["actor"] if k.endswith("weight"))
    payload["actor"][key] = payload["actor"][key].clone()
    payload["actor"][key][0, 0] = bad
    with pytest.raises(DataFormatError, match="NaN or infinite actor weights") as info:
        load_ddpg_policy(_write(tmp_path / "p.pt", payload))
    assert key in _one_line(info.value)


def test_expanded_tensor_views_are_refused(tmp_path: Path) -> None:
    payload = _payload()
    payload["observation_space"]["low"] = torch.zeros(1, dtype=torch.float64).expand(10**8)
    path = _write(tmp_path / "p.pt", payload)
    assert path.stat().st_size < 10**6
    with pytest.raises(DataFormatError, match=r"more values than its .* bytes"):
        load_ddpg_policy(path)


def test_nan_space_bounds_are_refused(tmp_path: Path) -> None:
    payload = _payload()
    payload["action_space"]["low"] = torch.tensor([float("nan")], dtype=torch.float64)
    with pytest.raises(DataFormatError, match="action space is malformed"):
        load_ddpg_policy(_write(tmp_path / "p.pt", payload))


def test_oversized_and_non_regular_files_are_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "p.pt"
    path.write_bytes(_saved())
    monkeypatch.setattr(ddpg_mod, "POLICY_MAX_BYTES", len(_saved()) - 1)
    with pytest.raises(DataFormatError, match=r"DDPG policy file .* more than the"):
        load_ddpg_policy(path)
    monkeypatch.undo()
    link = tmp_path / "zero.pt"
    link.symlink_to("/dev/zero")
    with pytest.raises(DataFormatError, match="character device") as info:
        load_ddpg_policy(link)
    _one_line(info.value)


# -- fuzzing ---------------------------------------------------------------------------------------


def _outcome(blob: bytes) -> Any:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "p.pt"
        path.write_bytes(blob)
        try:
            return load_ddpg_policy(path)
        except FrugalError as exc:
            _one_line(exc)
            return exc


@FUZZ
@given(data=st.data())
def test_fuzz_damaged_bytes(data: st.DataObject) -> None:
    blob = bytearray(_saved())
    for _ in range(data.draw(st.integers(1, 8), label="edits")):
        blob[data.draw(st.integers(0, len(blob) - 1))] = data.draw(st.integers(0, 255))
    _outcome(bytes(blob[: data.draw(st.integers(0, len(blob)), label="length")]))


_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.text(max_size=8),
    st.lists(st.integers(-5, 10**10), max_size=4),
    st.sampled_from(["ReLU", "Tanh", "Softmax", "float32", "int64", "frugalrl.ddpg_policy"]),
)


@FUZZ
@given(
    path=st.sampled_from(
        [
            ("format_version",),
            ("net_arch",),
            ("activation",),
            ("observation_space", "dtype"),
            ("action_space", "low"),
            ("observation_space",),
            ("actor",),
        ]
    ),
    value=_VALUES,
)
def test_fuzz_payload_fields(path: tuple[str, ...], value: Any) -> None:
    payload = copy.deepcopy(_payload())
    node = payload
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    buf = io.BytesIO()
    torch.save(payload, buf)
    _outcome(buf.getvalue())
