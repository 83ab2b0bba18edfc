"""Tests of frugalrl.data.normalize: closed forms, round trips, constant columns, bad input."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from frugalrl.data import (
    MinMaxNormalizer,
    Trajectories,
    Transitions,
    TripletNormalizer,
    Triplets,
    ZScoreNormalizer,
    normalizer_from_dict,
)
from frugalrl.errors import (
    DataFormatError,
    EmptyDataError,
    NonFiniteError,
    ParameterError,
    ShapeError,
)

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
matrices = st.tuples(st.integers(1, 20), st.integers(1, 5)).flatmap(
    lambda s: arrays(np.float64, s, elements=finite)
)


def test_minmax_closed_form() -> None:
    norm = MinMaxNormalizer.from_bounds([0.0, -2.0], [4.0, 2.0])
    y = norm.transform(np.array([[0.0, -2.0], [4.0, 2.0], [2.0, 1.0]]))
    np.testing.assert_allclose(y, [[-1.0, -1.0], [1.0, 1.0], [0.0, 0.5]])


def test_zscore_closed_form() -> None:
    x = np.array([[1.0, 10.0], [3.0, 10.0]])
    norm = ZScoreNormalizer.from_data(x)
    np.testing.assert_allclose(norm.mean, [2.0, 10.0])
    np.testing.assert_allclose(norm.std, [1.0, 0.0])
    np.testing.assert_allclose(norm.transform(x), [[-1.0, 0.0], [1.0, 0.0]])


@settings(max_examples=50, deadline=None)
@given(x=matrices)
def test_round_trip_and_range(x: np.ndarray) -> None:
    for norm in (MinMaxNormalizer.from_data(x), ZScoreNormalizer.from_data(x)):
        y = norm.transform(x)
        assert y.dtype == np.float64 and np.all(np.isfinite(y))
        np.testing.assert_allclose(norm.inverse_transform(y), x, rtol=1e-9, atol=1e-6)
    y = MinMaxNormalizer.from_data(x).transform(x)
    assert np.all(y >= -1 - 1e-12) and np.all(y <= 1 + 1e-12)


@settings(max_examples=30, deadline=None)
@given(x=matrices)
def test_to_dict_is_json_and_round_trips(x: np.ndarray) -> None:
    for norm in (MinMaxNormalizer.from_data(x), ZScoreNormalizer.from_data(x)):
        d = json.loads(json.dumps(norm.to_dict()))
        back = normalizer_from_dict(d)
        assert type(back) is type(norm)
        np.testing.assert_array_equal(back.transform(x), norm.transform(x))


def test_constant_column_is_only_centred() -> None:
    x = np.array([[1.0, 7.0], [3.0, 7.0], [2.0, 7.0]])
    for norm in (MinMaxNormalizer.from_data(x), ZScoreNormalizer.from_data(x)):
        y = norm.transform(x)
        assert np.all(np.isfinite(y))
        np.testing.assert_array_equal(y[:, 1], 0.0)
        np.testing.assert_allclose(norm.transform([[1.0, 8.0]])[0, 1], 1.0)
        np.testing.assert_allclose(norm.inverse_transform(y), x)


def test_from_space_box_and_discrete() -> None:
    env = gym.make("Pendulum-v1")
    norm = MinMaxNormalizer.from_space(env.observation_space)
    np.testing.assert_allclose(norm.transform([[1.0, -1.0, 8.0]]), [[1.0, -1.0, 1.0]])
    disc = MinMaxNormalizer.from_space(gym.spaces.Discrete(3))
    np.testing.assert_allclose(disc.transform(np.array([0.0, 1.0, 2.0])), [-1.0, 0.0, 1.0])


def test_infinite_bounds_refused() -> None:
    env = gym.make("CartPole-v1")
    with pytest.raises(ParameterError, match=r"finite.*from_data"):
        MinMaxNormalizer.from_space(env.observation_space)


def test_wrong_columns_raise_shape_error() -> None:
    norm = MinMaxNormalizer.from_bounds([0, 0, 0], [1, 1, 1])
    with pytest.raises(ShapeError, match=r"expects 3 column\(s\).*\(5, 2\)"):
        norm.transform(np.zeros((5, 2)))
    with pytest.raises(ShapeError, match="expects 3"):
        ZScoreNormalizer.from_data(np.zeros((4, 3))).inverse_transform(np.zeros(4))


def test_bad_construction() -> None:
    with pytest.raises(ParameterError, match="high < low"):
        MinMaxNormalizer.from_bounds([1.0], [0.0])
    with pytest.raises(ShapeError, match="low has shape"):
        MinMaxNormalizer(np.zeros(2), np.ones(3))
    with pytest.raises(ParameterError, match="std must be >= 0"):
        ZScoreNormalizer(np.zeros(1), -np.ones(1))
    with pytest.raises(EmptyDataError):
        MinMaxNormalizer.from_data(np.zeros((0, 2)))
    with pytest.raises(NonFiniteError):
        ZScoreNormalizer.from_data([[np.nan, 1.0]])
    with pytest.raises(NonFiniteError):
        MinMaxNormalizer.from_data([[0.0]]).transform([[np.inf]])


def test_bad_dicts_raise_data_format_error() -> None:
    with pytest.raises(DataFormatError, match="unknown normalizer kind"):
        normalizer_from_dict({"kind": "bogus"})
    with pytest.raises(DataFormatError, match="lacks key"):
        normalizer_from_dict({"kind": "minmax", "low": [0.0]})
    with pytest.raises(DataFormatError, match="invalid MinMaxNormalizer"):
        normalizer_from_dict({"kind": "minmax", "low": [1.0], "high": [0.0]})
    with pytest.raises(DataFormatError, match="unknown normalizer kind"):
        normalizer_from_dict([1, 2])  # type: ignore[arg-type]


def _triplets(rng: np.random.Generator, n: int = 30) -> Triplets:
    return Triplets(
        rng.normal(3.0, 2.0, (n, 3)), rng.uniform(-2, 2, (n, 1)), rng.normal(size=(n, 3))
    )


@pytest.mark.parametrize("kind", ["minmax", "zscore"])
def test_triplet_normalizer_round_trip(rng: np.random.Generator, kind: str) -> None:
    z = _triplets(rng)
    tn = TripletNormalizer.from_data(z, kind=kind)
    zn = tn.transform(z)
    # one state normalizer for s and s': fitted on both together
    both = np.vstack([zn.obs, zn.next_obs])
    if kind == "minmax":
        np.testing.assert_allclose(both.min(axis=0), -1.0)
        np.testing.assert_allclose(both.max(axis=0), 1.0)
    else:
        np.testing.assert_allclose(both.mean(axis=0), 0.0, atol=1e-12)
        np.testing.assert_allclose(both.std(axis=0), 1.0)
    back = tn.inverse_transform(zn)
    np.testing.assert_allclose(back.stacked(), z.stacked())
    d = json.loads(json.dumps(tn.to_dict()))
    again = normalizer_from_dict(d)
    assert isinstance(again, TripletNormalizer)
    np.testing.assert_array_equal(again.transform(z).stacked(), zn.stacked())


def test_triplet_normalizer_on_transitions_and_trajectories(rng: np.random.Generator) -> None:
    z = _triplets(rng, 6)
    tr = Transitions(z.obs, z.acts, np.arange(6.0), z.next_obs, np.zeros(6, bool), np.ones(6, bool))
    tn = TripletNormalizer.from_data(tr)
    out = tn.transform(tr)
    np.testing.assert_array_equal(out.rews, tr.rews)
    np.testing.assert_array_equal(out.truncated, tr.truncated)
    np.testing.assert_allclose(out.obs, tn.obs.transform(tr.obs))
    trajs = tn.transform(Trajectories((tr, tr[:2])))
    assert isinstance(trajs, Trajectories)
    np.testing.assert_array_equal(trajs.lengths, [6, 2])


def test_triplet_normalizer_mismatch(rng: np.random.Generator) -> None:
    tn = TripletNormalizer.from_data(_triplets(rng))
    other = Triplets(np.zeros((4, 2)), np.zeros((4, 1)), np.zeros((4, 2)))
    with pytest.raises(ShapeError, match=r"state normalizer is for 3 column.*dimension 2"):
        tn.transform(other)
    other = Triplets(np.zeros((4, 3)), np.zeros((4, 2)), np.zeros((4, 3)))
    with pytest.raises(ShapeError, match=r"action normalizer is for 1 column.*dimension 2"):
        tn.inverse_transform(other)
    with pytest.raises(ParameterError, match="must be a normalizer"):
        TripletNormalizer(tn, tn.acts)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="unknown normalizer kind"):
        TripletNormalizer.from_data(_triplets(rng), kind="robust")
    with pytest.raises(EmptyDataError):
        TripletNormalizer.from_data(_triplets(rng)[:0])


def test_from_spaces_mountain_car() -> None:
    env = gym.make("MountainCarContinuous-v0")
    tn = TripletNormalizer.from_spaces(env.observation_space, env.action_space)
    z = Triplets([[-1.2, -0.07]], [[1.0]], [[0.6, 0.07]])
    zn = tn.transform(z)
    np.testing.assert_allclose(zn.stacked(), [[-1.0, -1.0, 1.0, 1.0, 1.0]], atol=1e-6)
