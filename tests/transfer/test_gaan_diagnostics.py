"""Mapping diagnostics of the GAAN fit (issue 17 part 4): coverage of the target's state spread
and the true-step error of the mapped rows, recorded per adversarial iteration without changing
training."""

from __future__ import annotations

import json
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from frugalrl.data.types import Triplets
from frugalrl.errors import ParameterError, ShapeError
from frugalrl.transfer import GAANConfig, GAANHistory, fit_gaan, fit_multi_source
from frugalrl.transfer.diagnostics import (
    coverage_from_width,
    mapping_coverage,
    state_width,
    true_step_error,
)
from frugalrl.transfer.train import DIAGNOSTIC_ROWS

from .conftest import LinearDomains


def _true_step(domains: LinearDomains) -> Any:
    def step(obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        out: np.ndarray = obs @ domains.A.T + acts @ domains.B.T
        return out

    return step


# ---- pure functions ------------------------------------------------------------------------------


def test_coverage_of_the_same_rows_is_one(rng: np.random.Generator, domains: LinearDomains) -> None:
    tr = domains.target(300, rng)
    assert mapping_coverage(tr, tr) == pytest.approx(1.0, abs=1e-12)


def test_coverage_of_a_collapsed_mapping_is_zero(
    rng: np.random.Generator, domains: LinearDomains
) -> None:
    ref = domains.target(300, rng)
    point = np.full((300, 2), 0.3)
    collapsed = Triplets(point, ref.acts, point)
    assert mapping_coverage(collapsed, ref) == pytest.approx(0.0, abs=1e-12)
    # nearly collapsed: tiny noise around a point scores ≈ 0
    near = Triplets(point + 1e-4 * rng.standard_normal((300, 2)), ref.acts, point)
    assert mapping_coverage(near, ref) < 1e-3


def test_coverage_is_the_mean_width_ratio(rng: np.random.Generator) -> None:
    s = rng.uniform(-1, 1, (500, 2))
    a = rng.uniform(-1, 1, (500, 1))
    ref = Triplets(s, a, s)
    half = Triplets(s * np.array([0.5, 1.0]), a, s)  # column 0 spans half, column 1 all
    assert mapping_coverage(half, ref) == pytest.approx(0.75, rel=1e-12)
    width = state_width(s)
    lo, hi = np.percentile(s, [1, 99], axis=0)
    np.testing.assert_allclose(width, hi - lo)
    # a constant reference column is left out; all constant -> NaN
    const = s.copy()
    const[:, 1] = 2.0
    assert coverage_from_width(s * 0.5, state_width(const)) == pytest.approx(0.5, rel=1e-12)
    assert np.isnan(coverage_from_width(s, np.zeros(2)))
    assert np.isnan(coverage_from_width(np.full((3, 2), np.nan), width))
    with pytest.raises(ShapeError):
        mapping_coverage(Triplets(rng.uniform(size=(5, 3)), a[:5], rng.uniform(size=(5, 3))), ref)


def test_true_step_error_is_zero_on_true_dynamics(
    rng: np.random.Generator, domains: LinearDomains
) -> None:
    tr = domains.target(200, rng)
    step = _true_step(domains)
    assert true_step_error(tr.obs, tr.acts, tr.next_obs, step) == pytest.approx(0.0, abs=1e-12)
    shifted = tr.next_obs + np.array([0.3, 0.4])  # every row off by 0.5 in Euclidean norm
    assert true_step_error(tr.obs, tr.acts, shifted, step) == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(ShapeError, match="true_step returned"):
        true_step_error(tr.obs, tr.acts, tr.next_obs, lambda s, a: s[:, :1])


# ---- fit_gaan records ----------------------------------------------------------------------------


def test_diagnostics_without_a_simulator(
    source: Triplets, target: Triplets, tiny: GAANConfig
) -> None:
    h = fit_gaan(source, target, tiny, seed=0).history
    it = tiny.adversarial_iterations
    assert h.mapped_coverage.shape == (it,)
    assert np.all(np.isfinite(h.mapped_coverage)) and np.all(h.mapped_coverage >= 0)
    assert h.mapped_state_range.shape == (it, 2, target.obs_dim)
    assert np.all(h.mapped_state_range[:, 0] <= h.mapped_state_range[:, 1])
    assert h.mapped_true_step_error.shape == (0,)
    assert "diagnostics" in h.seconds


def test_true_step_error_is_recorded_and_changes_nothing_else(
    rng: np.random.Generator, domains: LinearDomains, tiny: GAANConfig
) -> None:
    # More source rows than DIAGNOSTIC_ROWS: the simulator sees the fixed subsample only.
    source, target = domains.source(DIAGNOSTIC_ROWS + 200, rng), domains.target(60, rng)
    calls: list[tuple[int, int]] = []
    step = _true_step(domains)

    def counted(obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        calls.append((obs.shape[0], acts.shape[0]))
        return step(obs, acts)  # type: ignore[no-any-return]

    plain = fit_gaan(source, target, tiny, seed=3)
    diag = fit_gaan(source, target, tiny, seed=3, true_step=counted)
    it = tiny.adversarial_iterations
    assert calls == [(DIAGNOSTIC_ROWS, DIAGNOSTIC_ROWS)] * it
    e = diag.history.mapped_true_step_error
    assert e.shape == (it,) and np.all(np.isfinite(e)) and np.all(e >= 0)
    assert plain.history.mapped_true_step_error.shape == (0,)
    # the mapping and every other record are bit-for-bit the same
    np.testing.assert_array_equal(
        plain.mapping.to_target(source).stacked(), diag.mapping.to_target(source).stacked()
    )
    for name, value in plain.history.__dict__.items():
        if isinstance(value, np.ndarray) and name != "mapped_true_step_error":
            np.testing.assert_array_equal(getattr(diag.history, name), value, err_msg=name)


def test_diagnostics_are_deterministic(
    rng: np.random.Generator, domains: LinearDomains, tiny: GAANConfig
) -> None:
    source, target = domains.source(DIAGNOSTIC_ROWS + 100, rng), domains.target(60, rng)
    step = _true_step(domains)
    a, b = (fit_gaan(source, target, tiny, seed=7, true_step=step).history for _ in range(2))
    for name in ("mapped_coverage", "mapped_state_range", "mapped_true_step_error"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_history_round_trip_and_old_histories(
    source: Triplets, target: Triplets, tiny: GAANConfig, domains: LinearDomains
) -> None:
    h = fit_gaan(source, target, tiny, seed=0, true_step=lambda s, a: s).history
    d = h.to_dict()
    for name in ("mapped_coverage", "mapped_state_range", "mapped_true_step_error"):
        assert isinstance(d[name], list) and len(d[name]) == tiny.adversarial_iterations
    back = GAANHistory.from_dict(json.loads(json.dumps(d)))
    for name, value in h.__dict__.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(back, name), value, err_msg=name)
        else:
            assert getattr(back, name) == value
    # a history saved before the diagnostics existed still loads, with empty records
    old = {
        k: v
        for k, v in d.items()
        if k not in ("mapped_coverage", "mapped_state_range", "mapped_true_step_error")
    }
    loaded = GAANHistory.from_dict(json.loads(json.dumps(old)))
    assert loaded.mapped_coverage.shape == (0,)
    assert loaded.mapped_state_range.shape == (0, 2, 0)
    assert loaded.mapped_true_step_error.shape == (0,)
    np.testing.assert_array_equal(loaded.autoencoder_total, h.autoencoder_total)


def test_multi_source_passes_the_simulator(
    rng: np.random.Generator, domains: LinearDomains, tiny: GAANConfig
) -> None:
    sources = [domains.source(80, rng), domains.source(90, rng)]
    target = domains.target(40, rng)
    cfg = replace(tiny, adversarial_iterations=1)
    fits = fit_multi_source(sources, target, cfg, seed=0, true_step=_true_step(domains))
    assert [f.history.mapped_true_step_error.shape for f in fits] == [(1,), (1,)]


def test_bad_simulators_are_refused(source: Triplets, target: Triplets, tiny: GAANConfig) -> None:
    with pytest.raises(ParameterError, match="true_step"):
        fit_gaan(source, target, tiny, seed=0, true_step=3)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="true_step returned"):
        fit_gaan(source, target, tiny, seed=0, true_step=lambda s, a: s[:, :1])
