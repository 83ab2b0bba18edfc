"""Property tests of the dataset types (frugalrl.data.types) and their npz round trip."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.data import Trajectories, Transitions, Triplets, load_npz, save_npz
from frugalrl.errors import NonFiniteError, ShapeError

dims = st.integers(min_value=1, max_value=4)
rows = st.integers(min_value=0, max_value=12)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def make_transitions(rng: np.random.Generator, n: int, ds: int, da: int) -> Transitions:
    return Transitions(
        rng.normal(size=(n, ds)),
        rng.normal(size=(n, da)),
        rng.normal(size=n),
        rng.normal(size=(n, ds)),
        rng.random(n) < 0.2,
        rng.random(n) < 0.2,
    )


def assert_transitions_equal(a: Transitions, b: Transitions) -> None:
    for name in ("obs", "acts", "rews", "next_obs", "terminated", "truncated"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(x, y)


@settings(max_examples=25, deadline=None)
@given(n=rows, ds=dims, da=dims, seed=seeds)
def test_triplets_and_transitions_round_trip(n: int, ds: int, da: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    tr = make_transitions(rng, n, ds, da)
    with tempfile.TemporaryDirectory() as tmp:
        save_npz(Path(tmp) / "t.npz", tr)
        back = load_npz(Path(tmp) / "t.npz", kind="transitions").data
        assert isinstance(back, Transitions)
        assert_transitions_equal(tr, back)
        save_npz(Path(tmp) / "z.npz", tr.triplets())
        z = load_npz(Path(tmp) / "z.npz").data
        assert isinstance(z, Triplets)
        np.testing.assert_array_equal(z.stacked(), tr.triplets().stacked())


@settings(max_examples=25, deadline=None)
@given(lengths=st.lists(st.integers(1, 6), min_size=0, max_size=5), ds=dims, da=dims, seed=seeds)
def test_trajectories_round_trip(lengths: list[int], ds: int, da: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    trajs = Trajectories(tuple(make_transitions(rng, n, ds, da) for n in lengths))
    with tempfile.TemporaryDirectory() as tmp:
        save_npz(Path(tmp) / "e.npz", trajs)
        back = load_npz(Path(tmp) / "e.npz").data
    assert isinstance(back, Trajectories)
    np.testing.assert_array_equal(back.lengths, trajs.lengths)
    for a, b in zip(trajs, back, strict=True):
        assert_transitions_equal(a, b)


@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(1, 10),
    delta=st.integers(-3, 3).filter(bool),
    ds=dims,
    da=dims,
    which=st.sampled_from(["acts", "next_obs", "rews", "terminated"]),
)
def test_row_count_mismatch_raises(n: int, delta: int, ds: int, da: int, which: str) -> None:
    m = max(n + delta, 0)
    if m == n:
        m = n + 1
    cols = {
        "obs": np.zeros((n, ds)),
        "acts": np.zeros((n, da)),
        "rews": np.zeros(n),
        "next_obs": np.zeros((n, ds)),
        "terminated": np.zeros(n, dtype=bool),
        "truncated": np.zeros(n, dtype=bool),
    }
    shape = (m,) if which in ("rews", "terminated") else (m, cols[which].shape[1])
    cols[which] = np.zeros(shape, dtype=cols[which].dtype)
    with pytest.raises(ShapeError, match=rf"{which} has {m} rows, expected {n}"):
        Transitions(**cols)
    if which in ("acts", "next_obs"):
        args = {k: cols[k] for k in ("obs", "acts", "next_obs")}
        with pytest.raises(ShapeError, match="rows"):
            Triplets(**args)


@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(1, 8),
    ds=dims,
    da=dims,
    seed=seeds,
    field=st.sampled_from(["obs", "acts", "next_obs"]),
    bad=st.sampled_from([np.nan, np.inf]),
)
def test_non_finite_raises(n: int, ds: int, da: int, seed: int, field: str, bad: float) -> None:
    rng = np.random.default_rng(seed)
    arrays = {
        "obs": rng.normal(size=(n, ds)),
        "acts": rng.normal(size=(n, da)),
        "next_obs": rng.normal(size=(n, ds)),
    }
    arr = arrays[field]
    arr[rng.integers(arr.shape[0]), rng.integers(arr.shape[1])] = bad
    with pytest.raises(NonFiniteError, match=field):
        Triplets(**arrays)


def test_arrays_are_read_only_copies() -> None:
    obs = np.zeros((3, 2))
    z = Triplets(obs, np.zeros(3), np.ones((3, 2)))
    obs[0, 0] = 5.0  # the dataset holds a copy
    assert z.obs[0, 0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        z.obs[0, 0] = 1.0
    tr = make_transitions(np.random.default_rng(0), 3, 2, 1)
    for name in ("obs", "acts", "rews", "next_obs", "terminated", "truncated"):
        assert not getattr(tr, name).flags.writeable, name


def test_one_dimensional_inputs_are_one_column() -> None:
    z = Triplets(np.arange(4.0), np.arange(4.0), np.arange(4.0))
    assert z.obs.shape == (4, 1) and z.obs_dim == 1 and z.act_dim == 1


def test_integer_index_gives_one_row() -> None:
    obs = np.arange(12.0).reshape(4, 3)
    z = Triplets(obs, np.zeros((4, 1)), obs + 1)
    assert z[0].obs.shape == (1, 3)
    np.testing.assert_array_equal(z[-1].obs, obs[-1:])
    np.testing.assert_array_equal(z[np.int64(2)].next_obs, obs[2:3] + 1)
    np.testing.assert_array_equal(z[-2].obs, obs[2:3])


def test_out_of_range_row_raises_so_iteration_stops() -> None:
    obs = np.arange(6.0).reshape(3, 2)
    z = Triplets(obs, np.zeros((3, 1)), obs)
    for bad in (3, -4):
        with pytest.raises(IndexError, match="out of range"):
            z[bad]
    rows = list(z)  # a sequence's iteration: it stops at the first IndexError
    assert [r.obs.tolist() for r in rows] == [[[0.0, 1.0]], [[2.0, 3.0]], [[4.0, 5.0]]]
