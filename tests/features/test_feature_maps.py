"""Property and closed-form tests of the feature maps in frugalrl.features."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from frugalrl.errors import EmptyDataError, NonFiniteError, ParameterError, ShapeError
from frugalrl.features import (
    ActionBlockFeatures,
    CallableFeatures,
    ConcatFeatures,
    Features,
    LinearFeatures,
    PolynomialFeatures,
    QuadraticFeatures,
    RBFFeatures,
    polynomial_feature_dim,
    quadratic_features,
    rbf_features,
)

finite = st.floats(min_value=-10, max_value=10, allow_nan=False, allow_infinity=False)


@st.composite
def state_action(draw: Any) -> tuple[np.ndarray, np.ndarray]:
    n = draw(st.integers(1, 8))
    ds = draw(st.integers(1, 3))
    da = draw(st.integers(1, 2))
    s = draw(arrays(np.float64, (n, ds), elements=finite))
    a = draw(arrays(np.float64, (n, da), elements=finite))
    return s, a


def _maps(ds: int, da: int) -> list[Features]:
    d = ds + da
    return [
        LinearFeatures(),
        LinearFeatures(constant=True),
        QuadraticFeatures(),
        QuadraticFeatures(linear=True, constant=True),
        PolynomialFeatures(1),
        PolynomialFeatures(3, constant=True),
        RBFFeatures.grid(-np.ones(d), np.ones(d), 2, width=1.5),
        CallableFeatures(lambda s, a: np.hstack([s.sum(1, keepdims=True), a[:, :1] ** 3]), 2),
        ConcatFeatures(QuadraticFeatures(), LinearFeatures(constant=True)),
    ]


@settings(max_examples=40, deadline=None)
@given(sa=state_action())
def test_shape_dtype_finite_and_batch_consistency(sa: tuple[np.ndarray, np.ndarray]) -> None:
    s, a = sa
    n, ds, da = s.shape[0], s.shape[1], a.shape[1]
    for f in _maps(ds, da):
        out = f(s, a)
        assert out.shape == (n, f.out_dim(ds, da)), f
        assert out.dtype == np.float64
        assert np.all(np.isfinite(out))
        for i in range(n):
            np.testing.assert_allclose(f(s[i : i + 1], a[i : i + 1])[0], out[i], rtol=1e-12)


@settings(max_examples=30, deadline=None)
@given(sa=state_action())
def test_concat_dim_is_sum_and_columns_are_parts(sa: tuple[np.ndarray, np.ndarray]) -> None:
    s, a = sa
    parts = _maps(s.shape[1], a.shape[1])[:7]
    cat = ConcatFeatures(*parts)
    assert cat.out_dim(s.shape[1], a.shape[1]) == sum(
        p.out_dim(s.shape[1], a.shape[1]) for p in parts
    )
    np.testing.assert_array_equal(cat(s, a), np.hstack([p(s, a) for p in parts]))


def test_quadratic_scalar_closed_form() -> None:
    s, a = np.array([2.0, -1.0]), np.array([3.0, 0.5])
    np.testing.assert_array_equal(QuadraticFeatures()(s, a), [[4.0, 9.0, 6.0], [1.0, 0.25, -0.5]])
    np.testing.assert_array_equal(
        QuadraticFeatures(linear=True, constant=True)(s, a)[0], [4.0, 9.0, 6.0, 2.0, 3.0, 1.0]
    )
    np.testing.assert_array_equal(QuadraticFeatures()(s, a), quadratic_features(s, a))


def test_polynomial_order_closed_form() -> None:
    y = np.array([[2.0, 3.0]])
    np.testing.assert_array_equal(PolynomialFeatures(2)(y), [[2.0, 3.0, 4.0, 6.0, 9.0]])
    np.testing.assert_array_equal(
        PolynomialFeatures(3, constant=True)(y),
        [[2.0, 3.0, 4.0, 6.0, 9.0, 8.0, 12.0, 18.0, 27.0, 1.0]],
    )
    assert polynomial_feature_dim(3, 2) == 9 and polynomial_feature_dim(2, 3, constant=True) == 10


@settings(max_examples=20, deadline=None)
@given(sa=state_action())
def test_polynomial_degree_two_spans_quadratic(sa: tuple[np.ndarray, np.ndarray]) -> None:
    s, a = sa
    quad = QuadraticFeatures(linear=True)(s, a)
    poly = PolynomialFeatures(2)(s, a)
    # the same columns, up to order: sort each row's multiset of values
    np.testing.assert_allclose(np.sort(quad, axis=1), np.sort(poly, axis=1))
    rng = np.random.default_rng(0)
    big = rng.normal(size=(40, s.shape[1] + a.shape[1]))
    q, p = QuadraticFeatures(linear=True)(big), PolynomialFeatures(2)(big)
    coef, *_ = np.linalg.lstsq(p, q, rcond=None)
    np.testing.assert_allclose(p @ coef, q, atol=1e-8)


def test_rbf_closed_form() -> None:
    centers = np.array([[0.0, 0.0], [1.0, 2.0]])
    f = RBFFeatures(centers, [1.0, 2.0])
    np.testing.assert_allclose(f(centers), [[1.0, np.exp(-0.5 * (1 + 1))], [np.exp(-1.0), 1.0]])
    np.testing.assert_allclose(np.diag(rbf_features(centers, centers, 0.3)), 1.0)


def test_rbf_grid() -> None:
    g = RBFFeatures.grid([-1.0, 0.0], [1.0, 4.0], [3, 2])
    assert g.n_centers == 6 and g.out_dim(2) == 6
    np.testing.assert_array_equal(g.centers[:3], [[-1.0, 0.0], [-1.0, 4.0], [0.0, 0.0]])
    np.testing.assert_array_equal(g.widths[0], [1.0, 4.0])  # default width: grid spacing
    np.testing.assert_allclose(np.diag(g(g.centers)), 1.0)
    one = RBFFeatures.grid([2.0], [2.0], 1)
    np.testing.assert_array_equal(one.centers, [[2.0]])
    np.testing.assert_array_equal(one.widths, [[1.0]])
    assert RBFFeatures.grid(0.0, 1.0, 5, constant=True).out_dim(1) == 6


def test_linear_features() -> None:
    s = np.array([[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(LinearFeatures(constant=True)(s), [[1, 2, 1], [3, 4, 1]])
    out = LinearFeatures()(s)
    out[0, 0] = 99.0  # a copy, not a view of the input
    assert s[0, 0] == 1.0


def test_action_block_features() -> None:
    phi = LinearFeatures(constant=True)
    f = ActionBlockFeatures(phi, 3)
    s = np.array([[1.0, 2.0], [3.0, 4.0]])
    out = f(s, np.array([2.0, 0.0]))
    assert f.out_dim(2, 1) == 9
    np.testing.assert_array_equal(out, [[0, 0, 0, 0, 0, 0, 1, 2, 1], [3, 4, 1, 0, 0, 0, 0, 0, 0]])
    with pytest.raises(ParameterError, match=r"integers in \[0, 3\)"):
        f(s, np.array([3.0, 0.0]))
    with pytest.raises(ParameterError, match="integers"):
        f(s, np.array([0.5, 0.0]))
    with pytest.raises(ShapeError, match="one column"):
        f(s, np.zeros((2, 2)))
    with pytest.raises(ShapeError, match=r"\(obs, act\)"):
        f(s)
    with pytest.raises(ParameterError, match="n_actions"):
        ActionBlockFeatures(phi, 0)


def test_callable_accepts_vector_output_for_dim_one() -> None:
    q = CallableFeatures(lambda s, a: (s * a).sum(1), 1, name="q")
    np.testing.assert_array_equal(q(np.array([[1.0, 2.0]]), np.array([[3.0, 4.0]])), [[11.0]])
    assert q.out_dim(2, 2) == 1


def test_callable_bad_outputs() -> None:
    s = np.zeros((4, 2))
    with pytest.raises(ShapeError, match=r"'wrong' returned shape \(4, 3\), expected \(4, 2\)"):
        CallableFeatures(lambda x: np.zeros((4, 3)), 2, name="wrong")(s)
    with pytest.raises(ShapeError, match=r"returned shape \(3, 2\)"):
        CallableFeatures(lambda x: np.zeros((3, 2)), 2)(s)
    with pytest.raises(NonFiniteError, match="output of feature function"):
        CallableFeatures(lambda x: np.full((4, 1), np.nan), 1)(s)
    with pytest.raises(ShapeError, match="non-numeric"):
        CallableFeatures(lambda x: [["a"]] * 4, 1)(s)
    with pytest.raises(ParameterError, match="dim must be"):
        CallableFeatures(lambda x: x, 0)
    with pytest.raises(ParameterError, match="callable"):
        CallableFeatures(3, 1)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "f",
    [
        QuadraticFeatures(),
        PolynomialFeatures(2),
        LinearFeatures(),
        RBFFeatures.grid([-1, -1], [1, 1], 2),
    ],
)
def test_bad_inputs(f: Features) -> None:
    with pytest.raises(NonFiniteError, match="NaN"):
        f(np.array([[np.nan]]), np.array([[1.0]]))
    with pytest.raises(ShapeError, match="different numbers of rows"):
        f(np.zeros((3, 1)), np.zeros((2, 1)))
    with pytest.raises(ShapeError, match="dimension"):
        f(np.zeros((2, 1, 1)), np.zeros((2, 1)))
    with pytest.raises(ShapeError, match="at least one input"):
        f()


def test_rbf_wrong_dims_and_bad_construction() -> None:
    f = RBFFeatures.grid([-1, -1], [1, 1], 2)
    with pytest.raises(ShapeError, match="2-dimensional, inputs have 3"):
        f(np.zeros((4, 2)), np.zeros((4, 1)))
    with pytest.raises(ShapeError, match="2-dimensional, inputs have 1"):
        f.out_dim(1)
    with pytest.raises(ParameterError, match="> 0"):
        RBFFeatures(np.zeros((2, 1)), 0.0)
    with pytest.raises(ShapeError, match="do not fit"):
        RBFFeatures(np.zeros((2, 3)), [1.0, 1.0])
    with pytest.raises(EmptyDataError):
        RBFFeatures(np.zeros((0, 2)), 1.0)
    with pytest.raises(ParameterError, match="n_per_dim"):
        RBFFeatures.grid([0, 0], [1, 1], 0)
    with pytest.raises(ParameterError, match="high < low"):
        RBFFeatures.grid([1], [0], 3)


def test_polynomial_bad_degree_and_size() -> None:
    with pytest.raises(ParameterError, match="degree"):
        PolynomialFeatures(0)
    with pytest.raises(ParameterError, match="features"):
        PolynomialFeatures(6)(np.zeros((1, 40)))


def test_concat_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="at least one"):
        ConcatFeatures()
    with pytest.raises(ParameterError, match="CallableFeatures"):
        ConcatFeatures(QuadraticFeatures(), np.sin)  # type: ignore[arg-type]


def test_out_dim_bad() -> None:
    with pytest.raises(ShapeError, match="column count"):
        QuadraticFeatures().out_dim()
