"""Discrete-action encodings for discrete-action sources (CartPole)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.errors import ParameterError, ShapeError
from frugalrl.models import (
    decode_discrete_actions,
    encode_discrete_actions,
    encoded_action_dim,
)


def test_two_actions_map_to_minus_one_and_plus_one() -> None:
    out = encode_discrete_actions(np.array([0, 1, 1, 0]), 2)
    np.testing.assert_array_equal(out, [[-1.0], [1.0], [1.0], [-1.0]])
    assert encoded_action_dim(2) == 1


def test_onehot_for_more_actions_and_on_request() -> None:
    out = encode_discrete_actions(np.array([[2], [0]]), 3)
    np.testing.assert_array_equal(out, [[0, 0, 1], [1, 0, 0]])
    assert encode_discrete_actions([1], 2, scheme="onehot").tolist() == [[0.0, 1.0]]
    assert encoded_action_dim(2, scheme="onehot") == 2


@settings(max_examples=30, deadline=None)
@given(
    n_actions=st.integers(2, 6),
    scheme=st.sampled_from(["auto", "onehot"]),
    data=st.data(),
)
def test_decode_inverts_encode(n_actions: int, scheme: str, data: st.DataObject) -> None:
    idx = np.array(data.draw(st.lists(st.integers(0, n_actions - 1), max_size=20)), dtype=int)
    enc = encode_discrete_actions(idx, n_actions, scheme=scheme)  # type: ignore[arg-type]
    assert enc.shape == (idx.size, encoded_action_dim(n_actions, scheme=scheme))  # type: ignore[arg-type]
    np.testing.assert_array_equal(decode_discrete_actions(enc, n_actions, scheme=scheme), idx)  # type: ignore[arg-type]


def test_decode_rounds_inexact_rows() -> None:
    np.testing.assert_array_equal(decode_discrete_actions([[-0.3], [0.2]], 2), [0, 1])
    np.testing.assert_array_equal(decode_discrete_actions([[0.1, 0.7, 0.2]], 3), [1])


def test_bad_actions_are_refused() -> None:
    with pytest.raises(ParameterError, match="integers in"):
        encode_discrete_actions([0, 2], 2)
    with pytest.raises(ParameterError, match="integers in"):
        encode_discrete_actions([0.5], 2)
    with pytest.raises(ParameterError, match="exactly 2"):
        encode_discrete_actions([0], 3, scheme="signed")
    with pytest.raises(ParameterError, match="n_actions"):
        encode_discrete_actions([0], 1)
    with pytest.raises(ShapeError, match=r"\(n,\) or \(n, 1\)"):
        encode_discrete_actions([[0, 1]], 2)
    with pytest.raises(ShapeError, match="column"):
        decode_discrete_actions([[0.1, 0.2]], 3)
