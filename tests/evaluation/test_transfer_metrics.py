"""Transfer metrics of learning curves (thesis §4.2.3, eq. 4.28) against hand-computed values."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.errors import EmptyDataError, FrugalError, NonFiniteError, ParameterError, ShapeError
from frugalrl.evaluation import (
    TransferMetrics,
    area_under_curve,
    jumpstart,
    time_to_threshold,
    transfer_efficiency,
    ultimate_performance,
)

X = [0.0, 1.0, 2.0, 4.0]
Y_T = [0.2, 0.6, 1.0, 1.0]  # transfer
Y_B = [0.0, 0.2, 0.4, 1.0]  # baseline


def test_hand_computed_values() -> None:
    assert jumpstart(Y_T, Y_B) == pytest.approx(0.2)
    assert ultimate_performance(Y_B) == 1.0
    assert ultimate_performance(Y_B, last=2) == pytest.approx(0.7)
    # trapezoids: (0.2+0.6)/2 + (0.6+1)/2 + 2·(1+1)/2 = 0.4 + 0.8 + 2 = 3.2
    assert area_under_curve(X, Y_T) == pytest.approx(3.2)
    # 0.1 + 0.3 + 2·0.7 = 1.8
    assert area_under_curve(X, Y_B) == pytest.approx(1.8)
    assert transfer_efficiency(X, Y_T, Y_B) == pytest.approx((3.2 - 1.8) / 1.8)
    assert time_to_threshold(X, Y_T, 0.9) == 2.0
    assert time_to_threshold(X, Y_B, 0.9) == 4.0
    assert time_to_threshold(X, Y_B, 0.0) == 0.0  # reached at the first point
    assert time_to_threshold(X, Y_B, 1.5) is None


def test_negative_areas_keep_the_sign_meaning() -> None:
    # Returns of a cost: the transfer curve is less negative, so it is better: r > 0.
    yb, yt = [-4.0, -4.0], [-2.0, -2.0]
    assert transfer_efficiency([0, 1], yt, yb) == pytest.approx(0.5)


def test_bundle_and_to_dict() -> None:
    m = TransferMetrics.from_curves(X, Y_T, Y_B, threshold=0.9, last=2, x_baseline=X)
    assert m.jumpstart == pytest.approx(0.2)
    assert m.ultimate_transfer == 1.0 and m.ultimate_baseline == pytest.approx(0.7)
    assert m.ultimate_gain == pytest.approx(0.3)
    assert m.auc_transfer == pytest.approx(3.2) and m.auc_baseline == pytest.approx(1.8)
    assert m.transfer_efficiency == pytest.approx(1.4 / 1.8)
    assert (m.time_to_threshold_transfer, m.time_to_threshold_baseline) == (2.0, 4.0)
    d = json.loads(json.dumps(m.to_dict()))
    assert d["ultimate_gain"] == pytest.approx(0.3) and d["last"] == 2


def test_bundle_with_zero_baseline_area_has_no_efficiency() -> None:
    m = TransferMetrics.from_curves(X, Y_T, [0, 0, 0, 0], threshold=0.9)
    assert m.transfer_efficiency is None
    assert m.time_to_threshold_baseline is None


def test_zero_baseline_area_raises() -> None:
    with pytest.raises(ParameterError, match="baseline curve's area is 0"):
        transfer_efficiency(X, Y_T, [0, 0, 0, 0])


def test_mismatched_grids_raise() -> None:
    with pytest.raises(ParameterError, match="different x grids"):
        transfer_efficiency(X, Y_T, Y_B, x_baseline=[0, 1, 2, 3])
    with pytest.raises(ParameterError, match="different x grids"):
        TransferMetrics.from_curves(X, Y_T, Y_B, threshold=0.5, x_baseline=[0, 1])


@pytest.mark.parametrize(
    ("call", "error"),
    [
        (lambda: area_under_curve([0, 1], [0, np.nan]), NonFiniteError),
        (lambda: jumpstart([np.inf], [0]), NonFiniteError),
        (lambda: area_under_curve([0, 1, 2], [0, 1]), ShapeError),
        (lambda: transfer_efficiency(X, Y_T, [1, 2]), ShapeError),
        (lambda: area_under_curve([[0, 1]], [[0, 1]]), ShapeError),
        (lambda: jumpstart([], [0]), EmptyDataError),
        (lambda: area_under_curve([0], [1]), EmptyDataError),
        (lambda: area_under_curve([0, 0], [1, 1]), ParameterError),
        (lambda: area_under_curve([1, 0], [1, 1]), ParameterError),
        (lambda: ultimate_performance([1, 2], last=3), ParameterError),
        (lambda: ultimate_performance([1, 2], last=0), ParameterError),
        (lambda: time_to_threshold([0, 1], [0, 1], np.nan), ParameterError),
    ],
)
def test_bad_input_raises_a_frugal_error(call: object, error: type[FrugalError]) -> None:
    with pytest.raises(error):
        call()  # type: ignore[operator]


def test_bundle_validates_its_fields() -> None:
    with pytest.raises(ParameterError, match="jumpstart"):
        TransferMetrics(np.nan, 0, 0, 0, 1, None, None, None, 0.9, 1)
    with pytest.raises(ParameterError, match="last"):
        TransferMetrics(0, 0, 0, 0, 1, None, None, None, 0.9, 0)


curves = st.integers(2, 12).flatmap(
    lambda n: st.tuples(
        st.lists(st.floats(0.1, 10.0), min_size=n, max_size=n),
        st.lists(st.floats(-5.0, 5.0), min_size=n, max_size=n),
    )
)


@settings(max_examples=50, deadline=None)
@given(curves, st.data())
def test_area_is_additive_over_a_split(
    curve: tuple[list[float], list[float]], data: st.DataObject
) -> None:
    steps, y = curve
    x = np.cumsum(steps)
    k = data.draw(st.integers(1, len(x) - 2)) if len(x) > 2 else 1
    whole = area_under_curve(x, y)
    parts = area_under_curve(x[: k + 1], y[: k + 1]) + (
        area_under_curve(x[k:], y[k:]) if k < len(x) - 1 else 0.0
    )
    assert whole == pytest.approx(parts, abs=1e-9 * (1 + abs(whole)))


@settings(max_examples=50, deadline=None)
@given(curves)
def test_identical_curves_have_zero_jumpstart_and_efficiency(
    curve: tuple[list[float], list[float]],
) -> None:
    steps, y = curve
    x = np.cumsum(steps)
    y_pos = np.abs(y) + 0.01  # a non-zero area
    assert jumpstart(y_pos, y_pos) == 0.0
    assert transfer_efficiency(x, y_pos, y_pos) == 0.0
    m = TransferMetrics.from_curves(x, y_pos, y_pos, threshold=float(np.median(y_pos)))
    assert m.time_to_threshold_transfer == m.time_to_threshold_baseline
    assert m.time_to_threshold_transfer is not None
