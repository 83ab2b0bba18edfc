"""Algorithm 3: losses (4.29)-(4.34), training steps, determinism, learnability, bad input."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest
import torch

from frugalrl.data.types import Triplets
from frugalrl.errors import EmptyDataError, NonFiniteError, ParameterError, ShapeError
from frugalrl.models import (
    NetworkConfig,
    TrainSettings,
    TransitionModel,
    TransitionModelConfig,
    TripletDims,
    fit_transition_model,
    pool,
    prediction_errors,
    reference_predictors,
)
from frugalrl.models._torch import frozen, torch_threads
from frugalrl.transfer import (
    Discriminator,
    GAANConfig,
    TripletAutoencoder,
    autoencoder_loss,
    discriminator_accuracy,
    discriminator_loss,
    fit_gaan,
    fit_multi_source,
    make_negatives,
    pretrain_discriminator,
)

SMALL = NetworkConfig(branch_hidden=(8, 16), trunk_hidden=(8,))
TERMS = ("reconstruction", "model", "adversarial")


def _nets(seed: int = 0) -> tuple[TripletAutoencoder, TransitionModel, Discriminator, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    src, tgt = TripletDims(3, 1), TripletDims(2, 1)
    ae = TripletAutoencoder(src, tgt, network=SMALL, generator=g)
    model = TransitionModel(2, 1, network=SMALL, generator=g)
    disc = Discriminator(tgt, network=SMALL, generator=g)
    return ae, model, disc, torch.randn(32, src.stacked_dim, generator=g)


def _grads(value: torch.Tensor, module: torch.nn.Module) -> list[torch.Tensor]:
    params = list(module.parameters())
    grads = torch.autograd.grad(value, params, allow_unused=True, retain_graph=True)
    return [torch.zeros_like(p) if g is None else g for p, g in zip(params, grads, strict=True)]


def _norm(grads: list[torch.Tensor]) -> float:
    return float(sum(g.pow(2).sum() for g in grads))


def _unit(which: str) -> GAANConfig:
    lam = {"lambda_r": 0.0, "lambda_t": 0.0, "lambda_d": 0.0}
    lam[{"reconstruction": "lambda_r", "model": "lambda_t", "adversarial": "lambda_d"}[which]] = 1.0
    return replace(GAANConfig(), **lam)


# ---- losses --------------------------------------------------------------------------------------


def test_total_is_the_sum_of_the_weighted_terms() -> None:
    ae, model, disc, z = _nets()
    loss = autoencoder_loss(ae, model, disc, z)
    torch.testing.assert_close(loss.total, loss.reconstruction + loss.model + loss.adversarial)
    # Each term against its formula: (4.29) L1 norm, (4.31) squared L2, (4.33) -log D.
    cfg = GAANConfig()
    mapped, rec = ae(z)
    torch.testing.assert_close(loss.reconstruction, cfg.lambda_r * (z - rec).abs().sum(1).mean())
    s, a, s2 = mapped[:, :2], mapped[:, 2:3], mapped[:, 3:]
    torch.testing.assert_close(loss.model, cfg.lambda_t * (model(s, a) - s2).pow(2).sum(1).mean())
    torch.testing.assert_close(
        loss.adversarial, cfg.lambda_d * (-torch.log(disc.probability(mapped))).mean()
    )


def test_mean_reduction_divides_by_columns() -> None:
    ae, model, disc, z = _nets()
    total = autoencoder_loss(ae, model, disc, z, GAANConfig(loss_reduction="sum"))
    mean = autoencoder_loss(ae, model, disc, z, GAANConfig(loss_reduction="mean"))
    torch.testing.assert_close(mean.reconstruction, total.reconstruction / 7)
    torch.testing.assert_close(mean.model, total.model / 2)
    torch.testing.assert_close(mean.adversarial, total.adversarial)


@pytest.mark.parametrize("term", TERMS)
def test_every_term_carries_gradient_to_the_encoder(term: str) -> None:
    ae, model, disc, z = _nets()
    value = getattr(autoencoder_loss(ae, model, disc, z), term)
    assert _norm(_grads(value, ae.encoder)) > 0
    decoder = _norm(_grads(value, ae.decoder))
    if term == "reconstruction":
        assert decoder > 0
    else:  # (4.31) and (4.33) only see M(z_S)
        assert decoder == 0


def test_each_lambda_scales_only_its_own_term() -> None:
    ae, model, disc, z = _nets()
    unit = {t: _grads(autoencoder_loss(ae, model, disc, z, _unit(t)).total, ae) for t in TERMS}
    cfg = GAANConfig()
    lam = {"reconstruction": cfg.lambda_r, "model": cfg.lambda_t, "adversarial": cfg.lambda_d}
    full = _grads(autoencoder_loss(ae, model, disc, z, cfg).total, ae)
    for i, g in enumerate(full):
        torch.testing.assert_close(g, sum(lam[t] * unit[t][i] for t in TERMS))
    base = autoencoder_loss(ae, model, disc, z, cfg)
    for t, field in (
        ("reconstruction", "lambda_r"),
        ("model", "lambda_t"),
        ("adversarial", "lambda_d"),
    ):
        zeroed_cfg = replace(cfg, **{field: 0.0})
        zeroed = autoencoder_loss(ae, model, disc, z, zeroed_cfg)
        assert float(getattr(zeroed, t).detach()) == 0.0
        for other in TERMS:
            if other != t:  # the other terms are unchanged
                torch.testing.assert_close(getattr(zeroed, other), getattr(base, other))
        diff = [a - b for a, b in zip(full, _grads(zeroed.total, ae), strict=True)]
        for i, d in enumerate(diff):  # removing λ removes exactly that term's contribution
            torch.testing.assert_close(d, lam[t] * unit[t][i])


def test_frozen_blocks_parameter_gradients_but_not_input_gradients() -> None:
    ae, model, disc, z = _nets()
    with frozen(model, disc):
        loss = autoencoder_loss(ae, model, disc, z)
        loss.total.backward()
        assert all(p.grad is None for p in [*model.parameters(), *disc.parameters()])
        assert all(p.grad is not None for p in ae.encoder.parameters())
    assert all(p.requires_grad for p in [*model.parameters(), *disc.parameters()])


def test_discriminator_loss_is_minus_4_32() -> None:
    _, _, disc, _ = _nets()
    g = torch.Generator().manual_seed(1)
    real, fake = torch.randn(10, 5, generator=g), torch.randn(7, 5, generator=g)
    expected = -(
        torch.log(disc.probability(real)).mean() + torch.log(1 - disc.probability(fake)).mean()
    )
    torch.testing.assert_close(discriminator_loss(disc, real, fake), expected)
    bal, r, f = discriminator_accuracy(disc, real, fake)
    assert bal == pytest.approx(0.5 * (r + f))


def test_negatives(rng: np.random.Generator) -> None:
    z = torch.as_tensor(rng.uniform(-0.5, 0.3, (20, 5)), dtype=torch.float32)
    dims = TripletDims(2, 1)
    g = torch.Generator().manual_seed(0)
    box = make_negatives(z, dims, "box", g)
    assert box.shape == z.shape
    assert torch.all(box >= z.min(0).values) and torch.all(box <= z.max(0).values)
    sh = make_negatives(z, dims, "shuffled", g, n=50)
    real_sa = {tuple(r) for r in z[:, :3].tolist()}
    real_s2 = {tuple(r) for r in z[:, 3:].tolist()}
    assert all(tuple(r) in real_sa for r in sh[:, :3].tolist())
    assert all(tuple(r) in real_s2 for r in sh[:, 3:].tolist())
    assert make_negatives(z, dims, "box_and_shuffled", g, n=9).shape == (9, 5)
    g1, g2 = torch.Generator().manual_seed(3), torch.Generator().manual_seed(3)
    assert torch.equal(make_negatives(z, dims, "box", g1), make_negatives(z, dims, "box", g2))
    with pytest.raises(ParameterError, match="encoder"):
        make_negatives(z, dims, "encoder", g)


def test_torch_threads_context_restores() -> None:
    before = torch.get_num_threads()
    with torch_threads(before + 1):
        assert torch.get_num_threads() == before + 1
    assert torch.get_num_threads() == before


# ---- training steps ------------------------------------------------------------------------------

FAST_T = TransitionModelConfig(train=TrainSettings(lr=0.003, batch_size=50, epochs=40))


@pytest.mark.parametrize("delta", [False, True])
def test_transition_model_learns_linear_dynamics(
    rng: np.random.Generator, domains: Any, delta: bool
) -> None:
    train, test = domains.target(200, rng), domains.target(500, rng)
    model, losses = fit_transition_model(train, replace(FAST_T, predict_delta=delta), seed=0)
    assert losses.shape == (40,) and losses[-1] < 0.1 * losses[0]
    refs = reference_predictors(train)
    err = np.median(prediction_errors(model, test))
    assert err < 0.05 * np.median(prediction_errors(refs["persistence"], test))
    assert not model.training


def test_transition_model_is_deterministic(target: Triplets, tiny_transition: Any) -> None:
    a, ha = fit_transition_model(target, tiny_transition, seed=3)
    b, hb = fit_transition_model(target, tiny_transition, seed=3)
    c, _ = fit_transition_model(target, tiny_transition, seed=4)
    np.testing.assert_array_equal(ha, hb)
    x, u = target.obs, target.acts
    np.testing.assert_array_equal(a.predict(x, u), b.predict(x, u))
    assert not np.array_equal(a.predict(x, u), c.predict(x, u))


def test_pretraining_separates_real_from_negatives(rng: np.random.Generator, domains: Any) -> None:
    target = domains.target(200, rng)
    cfg = replace(GAANConfig(), discriminator_pretrain=TrainSettings(0.00256, 64, 30))
    disc, losses = pretrain_discriminator(target, cfg, seed=0)
    assert losses.shape == (30,) and losses[-1] < losses[0]
    z = torch.as_tensor(target.stacked(), dtype=torch.float32)
    fake = make_negatives(
        z, TripletDims(2, 1), "box_and_shuffled", torch.Generator().manual_seed(9)
    )
    assert discriminator_accuracy(disc, z, fake)[0] > 0.7


def test_encoder_negatives_need_the_mapped_source(target: Triplets, tiny: GAANConfig) -> None:
    with pytest.raises(ParameterError, match="negatives="):
        pretrain_discriminator(target, replace(tiny, pretrain_negatives="encoder"), seed=0)


# ---- fit_gaan ------------------------------------------------------------------------------------


def test_fit_gaan_records_every_term(source: Triplets, target: Triplets, tiny: GAANConfig) -> None:
    res = fit_gaan(source, target, tiny, seed=0)
    h = res.history
    it, ep = tiny.adversarial_iterations, tiny.autoencoder.epochs
    for name in (
        "autoencoder_total",
        "autoencoder_reconstruction",
        "autoencoder_model",
        "autoencoder_adversarial",
    ):
        assert getattr(h, name).shape == (it, ep)
    np.testing.assert_allclose(
        h.autoencoder_total,
        h.autoencoder_reconstruction + h.autoencoder_model + h.autoencoder_adversarial,
        rtol=1e-5,
    )
    assert h.discriminator_loss.shape == (it, tiny.discriminator_adversarial.epochs)
    assert h.discriminator_accuracy.shape == h.discriminator_accuracy_before.shape == (it,)
    assert h.transition_loss.shape == (tiny.transition.train.epochs,)
    assert h.pretrain_loss.shape == (tiny.discriminator_pretrain.epochs,)
    assert set(h.seconds) == {
        "transition",
        "pretrain",
        "autoencoder",
        "discriminator",
        "mapping",
        "diagnostics",
    }
    d = h.to_dict()
    assert isinstance(d["autoencoder_total"], list)
    m = res.mapping
    assert (m.source_dims, m.target_dims) == (TripletDims(3, 1), TripletDims(2, 1))
    assert m.config == tiny
    assert len(m.to_target(source)) == len(source)


def test_fit_gaan_is_deterministic(source: Triplets, target: Triplets, tiny: GAANConfig) -> None:
    a = fit_gaan(source, target, tiny, seed=5)
    b = fit_gaan(source, target, tiny, seed=5)
    c = fit_gaan(source, target, tiny, seed=6)
    za, zb, zc = (r.mapping.to_target(source).stacked() for r in (a, b, c))
    np.testing.assert_array_equal(za, zb)
    np.testing.assert_array_equal(a.history.autoencoder_total, b.history.autoencoder_total)
    np.testing.assert_array_equal(a.history.discriminator_loss, b.history.discriminator_loss)
    assert not np.allclose(za, zc)


def test_given_transition_model_is_used_unchanged(
    source: Triplets, target: Triplets, tiny: GAANConfig
) -> None:
    model, _ = fit_transition_model(target, tiny.transition, seed=0)
    before = [p.detach().clone() for p in model.parameters()]
    res = fit_gaan(source, target, tiny, seed=0, transition_model=model)
    assert res.transition_model is model
    assert res.history.transition_loss.shape == (0,)
    assert all(torch.equal(p, q) for p, q in zip(model.parameters(), before, strict=True))
    assert all(p.requires_grad for p in model.parameters())


def test_fit_gaan_restores_torch_threads(
    source: Triplets, target: Triplets, tiny: GAANConfig, monkeypatch: pytest.MonkeyPatch
) -> None:
    from frugalrl.transfer._fast import FastGAAN

    torch.set_num_threads(2)  # the autouse fixture restores the original count afterwards
    seen: list[int] = []
    step = FastGAAN.autoencoder_step

    def spy(self: FastGAAN, *args: Any) -> None:
        seen.append(torch.get_num_threads())
        step(self, *args)

    monkeypatch.setattr(FastGAAN, "autoencoder_step", spy)
    fit_gaan(source, target, replace(tiny, torch_threads=1), seed=0)
    assert seen and set(seen) == {1}
    assert torch.get_num_threads() == 2


@pytest.mark.parametrize("scheme", ["box", "shuffled", "encoder"])
def test_every_negative_scheme_runs(
    source: Triplets, target: Triplets, tiny: GAANConfig, scheme: str
) -> None:
    res = fit_gaan(source, target, replace(tiny, pretrain_negatives=scheme), seed=0)
    assert np.all(np.isfinite(res.history.pretrain_loss))


def test_model_term_pulls_mapped_triplets_onto_the_dynamics(
    rng: np.random.Generator, domains: Any
) -> None:
    # Reconstruction keeps the mapped triplets spread out; (4.31) must then make their s' follow
    # the target dynamics. Without it (λ_T = 0) nothing does.
    target, source = domains.target(200, rng), domains.source(300, rng)
    model, _ = fit_transition_model(target, FAST_T, seed=0)
    base = GAANConfig(
        lambda_d=0.0,
        adversarial_iterations=1,
        autoencoder=TrainSettings(0.00256, 64, 30),
        discriminator_pretrain=TrainSettings(0.00256, 64, 1),
        discriminator_adversarial=TrainSettings(0.00256, 64, 1),
    )

    def relative_residual(lambda_t: float) -> float:
        cfg = replace(base, lambda_t=lambda_t)
        mapped = fit_gaan(source, target, cfg, seed=0, transition_model=model).mapping.to_target(
            source
        )
        spread = np.mean(np.sum((mapped.next_obs - mapped.next_obs.mean(0)) ** 2, axis=1))
        return float(np.median(domains.residual(mapped)) / spread)

    assert relative_residual(10.0) < 0.05
    assert relative_residual(0.0) > 0.5


@pytest.mark.slow
def test_gaan_learns_a_linear_change_of_variables(rng: np.random.Generator, domains: Any) -> None:
    # Table 4.2 defaults (~45 s); the source is a linear change of variables of the target
    # domain. The mapped source triplets must obey the real target dynamics (well below the
    # persistence error) without collapsing onto a small region of the state space. (A model
    # trained on the mapped triplets alone is seed-sensitive: 0.1-1.4x persistence in our runs.)
    target, source = domains.target(200, rng), domains.source(1000, rng)
    t_cfg = TransitionModelConfig(train=TrainSettings(lr=0.003, batch_size=50, epochs=40))
    mapped = fit_gaan(source, target, GAANConfig(transition=t_cfg), seed=0).mapping.to_target(
        source
    )
    test = domains.target(2000, rng)
    persistence = np.median(prediction_errors(reference_predictors(target)["persistence"], test))
    residual = np.median(domains.residual(mapped))
    spread = mapped.obs.std(axis=0)
    assert residual < 0.5 * persistence, (residual, persistence)
    assert np.all(spread > 0.2), spread  # uniform target states have std 0.58


# ---- multi-source and pooling --------------------------------------------------------------------


def test_multi_source_shares_one_transition_model(
    rng: np.random.Generator, target: Triplets, tiny: GAANConfig
) -> None:
    def rand(n: int, d_s: int, d_a: int) -> Triplets:
        return Triplets(
            rng.normal(size=(n, d_s)), rng.normal(size=(n, d_a)), rng.normal(size=(n, d_s))
        )

    sources = [rand(50, 3, 1), rand(60, 4, 2)]
    results = fit_multi_source(sources, target, tiny, seed=0)
    assert len(results) == 2
    assert results[0].transition_model is results[1].transition_model
    assert [r.mapping.source_dims for r in results] == [TripletDims(3, 1), TripletDims(4, 2)]
    synthetic = [r.mapping.to_target(s) for r, s in zip(results, sources, strict=True)]
    pooled = pool(target, *synthetic)
    assert len(pooled) == len(target) + 110
    np.testing.assert_array_equal(pooled.obs[: len(target)], target.obs)
    assert pool(target) is not None and len(pool(target)) == len(target)


# ---- bad input -----------------------------------------------------------------------------------


def test_bad_inputs(source: Triplets, target: Triplets, tiny: GAANConfig) -> None:
    with pytest.raises(EmptyDataError, match="source"):
        fit_gaan(source[:0], target, tiny, seed=0)
    with pytest.raises(EmptyDataError, match="target"):
        fit_gaan(source, target[:0], tiny, seed=0)
    with pytest.raises(EmptyDataError):
        fit_transition_model(target[:0], seed=0)
    with pytest.raises(ParameterError, match="Triplets"):
        fit_gaan(source.stacked(), target, tiny, seed=0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="seed"):
        fit_gaan(source, target, tiny, seed=-1)
    with pytest.raises(ParameterError, match="config"):
        fit_gaan(source, target, tiny.transition, seed=0)  # type: ignore[arg-type]
    wrong = TransitionModel(3, 1)
    with pytest.raises(ShapeError, match="transition model"):
        fit_gaan(source, target, tiny, seed=0, transition_model=wrong)
    with pytest.raises(EmptyDataError, match="no source"):
        fit_multi_source([], target, tiny, seed=0)
    with pytest.raises(ParameterError, match="sequence"):
        fit_multi_source(source, target, tiny, seed=0)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="synthetic set 0"):
        pool(target, source)
    with pytest.raises(ParameterError, match="synthetic set 0"):
        pool(target, target.stacked())  # type: ignore[arg-type]
    with pytest.raises(NonFiniteError, match="NaN"):
        Triplets(np.array([[np.nan, 0.0]]), np.zeros((1, 1)), np.zeros((1, 2)))
    with pytest.raises(ParameterError, match=r"^TrainSettings\.lr: must be <= 10"):
        TrainSettings(lr=1e10, batch_size=10, epochs=3)  # a step size that diverges is refused
    # finite but unnormalized targets (1e30) overflow the squared error: training diverges
    unscaled = Triplets(target.obs, target.acts, target.next_obs * 1e30)
    with pytest.raises(NonFiniteError, match="diverged"):
        fit_transition_model(unscaled, tiny.transition, seed=0)


def test_mapping_bad_inputs(source: Triplets, target: Triplets, tiny: GAANConfig) -> None:
    mapping = fit_gaan(source, target, replace(tiny, adversarial_iterations=0), seed=0).mapping
    with pytest.raises(ShapeError, match="source triplets"):
        mapping.to_target(target)
    with pytest.raises(ShapeError, match="target triplets"):
        mapping.to_source(source)
    with pytest.raises(ParameterError, match="Triplets"):
        mapping.to_target(source.stacked())  # type: ignore[arg-type]
    with pytest.raises(NonFiniteError):
        mapping.encode(np.full((2, 7), np.nan))
    with pytest.raises(ShapeError, match="columns"):
        mapping.encode(np.zeros((2, 5)))
    with pytest.raises(ParameterError, match="batch_size"):
        mapping.encode(np.zeros((2, 7)), batch_size=0)
    assert len(mapping.to_target(source[:0])) == 0
