"""Tests of dynamics-consistent inter-task mappings and GW alignment
(frugalrl.transfer.structured, frugalrl.transfer.gw)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from frugalrl.data import Triplets
from frugalrl.errors import EmptyDataError, FrugalError, ParameterError, ShapeError
from frugalrl.models import (
    TrainSettings,
    TransitionModelConfig,
    fit_linear_model,
    fit_transition_model,
    prediction_errors,
)
from frugalrl.models.networks import TripletDims
from frugalrl.transfer.gw import GWConfig, barycentric_targets, gw_coupling
from frugalrl.transfer.structured import (
    FittedMapping,
    MappingConfig,
    StructuredMapping,
    StructuredMappingConfig,
    TripletMapping,
    discriminator_features,
    fit_mapping,
    fit_structured,
    knn_support_weights,
)

# --------------------------------------------------------------------------------------------
# a synthetic pair of domains with a known answer: the target is an affine (here isometric)
# transform of the source, s_T = R s_S + c, a_T = -a_S, with nonlinear source dynamics.

R = np.array([[0.0, -1.0], [1.0, 0.0]])
C = np.array([0.2, -0.1])


def _step(s: np.ndarray, a: np.ndarray) -> np.ndarray:
    th, om = s[:, 0], s[:, 1]
    return np.stack([th + 0.2 * om, om + 0.2 * (-2.0 * np.sin(1.5 * th) + a[:, 0])], axis=1)


def _domain(n: int, rng: np.random.Generator, *, target: bool) -> Triplets:
    s = np.stack([rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n)], axis=1)
    a = rng.uniform(-1, 1, (n, 1))
    s2 = _step(s, a)
    if target:
        return Triplets(s @ R.T + C, -a, s2 @ R.T + C)
    return Triplets(s, a, s2)


@pytest.fixture(scope="module")
def domains() -> dict[str, Triplets]:
    rng = np.random.default_rng(0)
    return {
        "source": _domain(1500, rng, target=False),
        "target": _domain(60, rng, target=True),
        "test": _domain(2000, rng, target=True),
    }


_TCFG = TransitionModelConfig(
    predict_delta=True, train=TrainSettings(lr=0.003, batch_size=30, epochs=60)
)


@pytest.fixture(scope="module")
def model(domains: dict[str, Triplets]):  # type: ignore[no-untyped-def]
    m, _ = fit_transition_model(domains["target"], _TCFG, seed=0)
    return m


def _small(**kw: object) -> StructuredMappingConfig:
    base = StructuredMappingConfig(
        mapping=TrainSettings(lr=0.01, batch_size=256, epochs=2),
        adversarial_iterations=2,
        discriminator_pretrain=TrainSettings(lr=0.00256, batch_size=64, epochs=2),
        discriminator_adversarial=TrainSettings(lr=0.00256, batch_size=256, epochs=2),
        gw=GWConfig(max_source_points=200, max_target_points=60, restarts=2),
        gw_fit_steps=20,
    )
    return replace(base, **kw)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# GW alignment


def test_gw_recovers_the_correspondence_of_an_isometric_copy() -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=(40, 3)) * np.array([3.0, 1.0, 0.3])  # no symmetric axes
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    perm = rng.permutation(40)
    y = x[perm] @ q.T + 5.0  # rotated, shifted, reordered copy
    cfg = GWConfig(max_source_points=40, max_target_points=40, restarts=3, features="triplet")
    align = gw_coupling(x, y, cfg, rng=np.random.default_rng(0))
    match = align.target_index[np.argmax(align.coupling, axis=1)]
    # source row i must be sent to the target row holding x[i]
    expected = np.argsort(perm)[align.source_index]
    assert np.mean(match == expected) > 0.95
    rows, proj = barycentric_targets(align, y)
    np.testing.assert_allclose(proj[np.argsort(rows)], (x @ q.T + 5.0)[np.sort(rows)], atol=1e-3)


def test_gw_is_deterministic_and_partial_mass() -> None:
    rng = np.random.default_rng(1)
    x, y = rng.normal(size=(30, 2)), rng.normal(size=(20, 4))
    a = gw_coupling(x, y, GWConfig(restarts=2), rng=np.random.default_rng(5))
    b = gw_coupling(x, y, GWConfig(restarts=2), rng=np.random.default_rng(5))
    np.testing.assert_array_equal(a.coupling, b.coupling)
    assert a.coupling.sum() == pytest.approx(1.0)
    p = gw_coupling(x, y, GWConfig(mass=0.5, restarts=1), rng=np.random.default_rng(5))
    assert p.coupling.sum() == pytest.approx(0.5, abs=1e-6)


def test_gw_bad_input() -> None:
    with pytest.raises(ParameterError):
        GWConfig(mass=0.0)
    with pytest.raises(ParameterError):
        GWConfig(features="nope")  # type: ignore[arg-type]
    with pytest.raises(EmptyDataError):
        gw_coupling(np.zeros((1, 2)), np.zeros((5, 2)), rng=np.random.default_rng(0))
    with pytest.raises(ParameterError):
        gw_coupling(np.zeros((5, 2)), np.zeros((5, 2)), rng=0)  # type: ignore[arg-type]
    with pytest.raises(FrugalError):
        gw_coupling(np.full((5, 2), np.nan), np.zeros((5, 2)), rng=np.random.default_rng(0))


# --------------------------------------------------------------------------------------------
# pure pieces


def test_knn_support_weights_closed_form() -> None:
    ref = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    pts = torch.tensor([[0.0, 0.0], [3.0, 4.0]])
    w = knn_support_weights(pts, ref, k=1, bandwidth=2.0)
    # distance to the nearest reference row: 0 and 5 - hmm: nearest of (3, 4) is (0, 1) or (1, 0)
    d = np.sqrt(min(9 + 9, 4 + 16))
    np.testing.assert_allclose(w.numpy(), [1.0, np.exp(-0.5 * (d / 2.0) ** 2)], rtol=1e-5)
    with pytest.raises(ShapeError):
        knn_support_weights(pts, torch.zeros(3, 3), k=1, bandwidth=1.0)
    with pytest.raises(ParameterError):
        knn_support_weights(pts, ref, k=1, bandwidth=0.0)


def test_discriminator_features() -> None:
    dims = TripletDims(2, 1)
    z = torch.tensor([[1.0, 2.0, 3.0, 5.0, 7.0]])
    assert torch.equal(discriminator_features(z, dims, "triplet"), z)
    assert discriminator_features(z, dims, "delta").tolist() == [[1.0, 2.0, 3.0, 4.0, 5.0]]
    assert discriminator_features(z, dims, "dynamics").tolist() == [[3.0, 4.0, 5.0]]


# --------------------------------------------------------------------------------------------
# mappings


def test_gw_kind_recovers_the_affine_map(domains: dict[str, Triplets], model: object) -> None:
    """Target = isometric affine transform of the source: GW + orientation recovers R, c and
    the action flip (within the accuracy a 60-row correspondence allows), and the pooled model
    beats linear least squares on the target rows. (On this smooth toy problem the target-only
    MLP on 60 rows spread over the box is better still: see docs/transfer.md.)"""
    src, tgt, test = domains["source"], domains["target"], domains["test"]
    cfg = MappingConfig(
        structured=StructuredMappingConfig(
            gw=GWConfig(max_source_points=300, max_target_points=60, restarts=4)
        )
    )
    fit = fit_mapping("gw", src, tgt, cfg, np.random.default_rng(1), transition_model=model)  # type: ignore[arg-type]
    assert isinstance(fit, FittedMapping) and isinstance(fit, TripletMapping)
    state = fit.mapping.maps.state.linear  # type: ignore[attr-defined]
    W, b = state.weight.detach().numpy(), state.bias.detach().numpy()
    np.testing.assert_allclose(W, R, atol=0.4)
    np.testing.assert_allclose(b, C, atol=0.25)
    act = fit.mapping.maps.action.linear.weight.detach().numpy()  # type: ignore[attr-defined]
    assert act[0, 0] == pytest.approx(-1.0, abs=0.2)
    synthetic = fit.to_target(src)
    pooled, _ = fit_transition_model(Triplets.concatenate([tgt, synthetic[:500]]), _TCFG, seed=0)
    with_transfer = np.median(prediction_errors(pooled, test))
    linear = np.median(prediction_errors(fit_linear_model(tgt), test))
    assert with_transfer < linear


def test_one_state_map_for_s_and_s_next(domains: dict[str, Triplets], model: object) -> None:
    res = fit_structured(
        domains["source"],
        domains["target"],
        _small(state_map="mlp"),
        seed=0,
        transition_model=model,  # type: ignore[arg-type]
    )
    src = domains["source"][:50]
    out = res.mapping.to_target(src)
    np.testing.assert_allclose(out.obs, res.mapping.map_states(src.obs), rtol=1e-6)
    np.testing.assert_allclose(out.next_obs, res.mapping.map_states(src.next_obs), rtol=1e-6)
    back = res.mapping.to_source(out)
    assert back.obs.shape == src.obs.shape and back.acts.shape == src.acts.shape
    h = res.history
    assert h.mapping_total.shape == (2, 2) and h.discriminator_loss.shape == (2, 2)
    assert h.discriminator_accuracy_before.shape == (2,)
    assert np.all((h.discriminator_accuracy >= 0) & (h.discriminator_accuracy <= 1))
    assert h.gw_cost is not None and h.orientation_score is not None


@pytest.mark.parametrize(
    "variant",
    [
        {"state_map": "affine-diag"},
        {"state_map": "affine", "support_weighting": "knn", "discriminator_input": "dynamics"},
        {"state_map": "affine", "init": "random", "discriminator_input": "delta"},
        {"state_map": "affine", "lambda_d": 0.0},
    ],
)
def test_variants_run_and_are_deterministic(
    domains: dict[str, Triplets], model: object, variant: dict[str, object]
) -> None:
    cfg = _small(**variant)
    src, tgt = domains["source"], domains["target"]
    a = fit_structured(src, tgt, cfg, seed=4, transition_model=model)  # type: ignore[arg-type]
    b = fit_structured(src, tgt, cfg, seed=4, transition_model=model)  # type: ignore[arg-type]
    za, zb = a.mapping.to_target(src), b.mapping.to_target(src)
    np.testing.assert_array_equal(za.stacked(), zb.stacked())
    assert np.all(np.isfinite(za.stacked()))
    if variant.get("state_map") == "affine-diag":
        assert a.history.state_assignment is not None
        assert len(a.history.state_assignment) == 2


def test_discrete_source_actions(domains: dict[str, Triplets], model: object) -> None:
    src = domains["source"]
    signed = Triplets(src.obs, np.where(src.acts >= 0, 1.0, -1.0), src.next_obs)
    res = fit_structured(signed, domains["target"], _small(), seed=0, transition_model=model)  # type: ignore[arg-type]
    acts = res.mapping.to_target(signed).acts
    assert len(np.unique(np.round(acts, 5))) == 2  # a discrete source gives two target actions


def test_thesis_kind_is_fit_gaan(domains: dict[str, Triplets], model: object) -> None:
    from frugalrl.transfer import GAANConfig, Mapping

    g = GAANConfig()
    g = replace(
        g,
        discriminator_pretrain=replace(g.discriminator_pretrain, epochs=1),
        discriminator_adversarial=replace(g.discriminator_adversarial, epochs=1),
        autoencoder=replace(g.autoencoder, epochs=1),
        adversarial_iterations=1,
    )
    src = domains["source"][:300]
    fit = fit_mapping(
        "thesis",
        src,
        domains["target"],
        MappingConfig(gaan=g),
        np.random.default_rng(0),
        transition_model=model,  # type: ignore[arg-type]
    )
    assert isinstance(fit.mapping, Mapping)
    assert fit.to_target(src).obs.shape == (300, 2)


def test_bad_input(domains: dict[str, Triplets], model: object) -> None:
    src, tgt = domains["source"], domains["target"]
    rng = np.random.default_rng(0)
    with pytest.raises(ParameterError, match="unknown mapping kind"):
        fit_mapping("nope", src, tgt, None, rng)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="rng"):
        fit_mapping("gw", src, tgt, None, 0)  # type: ignore[arg-type]
    with pytest.raises(EmptyDataError):
        fit_mapping("gw", src[:0], tgt, None, rng)
    with pytest.raises(ParameterError):
        fit_mapping("gw", src, tgt, StructuredMappingConfig(), rng)  # type: ignore[arg-type]
    with pytest.raises(ParameterError):
        StructuredMappingConfig(state_map="quadratic")  # type: ignore[arg-type]
    with pytest.raises(ParameterError):
        StructuredMappingConfig(lambda_t=-1.0)
    with pytest.raises(ParameterError):
        StructuredMappingConfig(support_scale=0.0)
    with pytest.raises(ShapeError, match="state_assignment"):
        fit_structured(
            src,
            tgt,
            _small(state_map="affine-diag", state_assignment=(0,)),
            seed=0,
            transition_model=model,
        )  # type: ignore[arg-type]
    other = Triplets(np.zeros((10, 3)), np.zeros((10, 1)), np.zeros((10, 3)))
    with pytest.raises(ShapeError):
        fit_structured(src, other, _small(), seed=0, transition_model=model)  # type: ignore[arg-type]
    res = fit_structured(src, tgt, _small(adversarial_iterations=0), seed=0, transition_model=model)  # type: ignore[arg-type]
    assert isinstance(res.mapping, StructuredMapping)
    with pytest.raises(ShapeError):
        res.mapping.to_target(other)
    with pytest.raises(ParameterError):
        res.mapping.to_target(src.stacked())  # type: ignore[arg-type]
