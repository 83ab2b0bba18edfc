"""Episodes of length 0 are refused (issue 19): by :class:`Trajectories` (ShapeError naming the
episode) and so by the loaders (a file whose ``episode_lengths`` holds a 0: DataFormatError)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.data.io import load_npz, save_npz
from frugalrl.data.types import Trajectories, Transitions
from frugalrl.errors import DataFormatError, FrugalError, ShapeError


def _episode(n: int, rng: np.random.Generator) -> Transitions:
    return Transitions(
        rng.normal(size=(n, 2)),
        rng.normal(size=(n, 1)),
        rng.normal(size=n),
        rng.normal(size=(n, 2)),
        np.zeros(n, bool),
        np.arange(n) == n - 1,
    )


@settings(max_examples=60, deadline=None)
@given(lengths=st.lists(st.integers(0, 5), max_size=6), seed=st.integers(0, 2**16))
def test_trajectories_refuse_every_empty_episode(lengths: list[int], seed: int) -> None:
    rng = np.random.default_rng(seed)
    episodes = tuple(_episode(n, rng) for n in lengths)
    if 0 in lengths:
        with pytest.raises(ShapeError, match=rf"^episode {lengths.index(0)} has no steps") as exc:
            Trajectories(episodes)
        assert "\n" not in str(exc.value)
    else:
        trajs = Trajectories(episodes)
        assert trajs.lengths.tolist() == lengths
        assert np.all(trajs.lengths >= 1)
        if lengths:
            assert len(trajs.flatten()) == sum(lengths)


def test_an_empty_slice_of_an_episode_is_not_an_episode() -> None:
    ep = _episode(4, np.random.default_rng(0))
    with pytest.raises(FrugalError, match="episode 1 has no steps"):
        Trajectories((ep[:2], ep[2:2], ep[2:]))


@settings(max_examples=20, deadline=None)
@given(zero_at=st.integers(0, 2))
def test_a_file_with_an_episode_of_length_zero_is_refused(zero_at: int) -> None:
    rng = np.random.default_rng(zero_at)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "e.npz"
        save_npz(path, Trajectories((_episode(2, rng), _episode(3, rng), _episode(1, rng))))
        with np.load(path) as npz:
            arrays = {k: npz[k] for k in npz.files}
        lengths = np.array([2, 3, 1], dtype=np.int64)
        lengths[(zero_at + 1) % 3] += lengths[zero_at]  # same total, one episode of 0 steps
        lengths[zero_at] = 0
        arrays["episode_lengths"] = lengths
        np.savez(path, **arrays)
        with pytest.raises(DataFormatError, match=f"episode {zero_at} has no steps") as exc:
            load_npz(path)
    assert "\n" not in str(exc.value)
