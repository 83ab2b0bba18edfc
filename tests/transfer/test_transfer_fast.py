"""The fast adversarial loop of Algorithm 3 (frugalrl.transfer._fast) against autograd on the
modules and against the reference implementation; the convergence option; GAANHistory records."""

from __future__ import annotations

import copy
import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from frugalrl.data.types import Triplets
from frugalrl.errors import ConfigError, EmptyDataError, ParameterError
from frugalrl.models import NetworkConfig, TrainSettings, TransitionModel, TripletDims
from frugalrl.transfer import (
    Discriminator,
    GAANConfig,
    GAANHistory,
    Mapping,
    TripletAutoencoder,
    autoencoder_loss,
    fit_gaan,
)
from frugalrl.transfer._fast import FastGAAN, FusedNet, flush_denormals, unpad

from .reference_gaan import fit_gaan_reference

NETWORKS = {
    "table-4.2": (NetworkConfig(), False, "sum"),
    "tanh-deep": (
        NetworkConfig(
            branch_hidden=(8, 16, 4),
            trunk_hidden=(8, 6),
            activation="tanh",
            autoencoder_output="tanh",
        ),
        True,
        "mean",
    ),
    "elu-no-trunk": (
        NetworkConfig(branch_hidden=(8,), trunk_hidden=(), activation="elu"),
        False,
        "sum",
    ),
    "leaky": (
        NetworkConfig(branch_hidden=(8, 16), trunk_hidden=(8,), activation="leaky_relu"),
        True,
        "sum",
    ),
}


PENDULUM_TO_MC = (TripletDims(3, 1), TripletDims(2, 1))
WIDE_ACTIONS = (TripletDims(1, 2), TripletDims(2, 3))  # actions wider than states: other padding


def _setup(
    name: str, src: TripletDims = PENDULUM_TO_MC[0], tgt: TripletDims = PENDULUM_TO_MC[1]
) -> tuple[TripletAutoencoder, TransitionModel, Discriminator, GAANConfig]:
    network, delta, reduction = NETWORKS[name]
    g = torch.Generator().manual_seed(0)
    ae = TripletAutoencoder(src, tgt, network=network, generator=g)
    model = TransitionModel(
        tgt.obs_dim, tgt.act_dim, network=network, predict_delta=delta, generator=g
    )
    disc = Discriminator(tgt, network=network, generator=g)
    return ae, model, disc, GAANConfig(network=network, loss_reduction=reduction)


def _fused_grads_as_module(net: FusedNet) -> list[torch.Tensor]:
    """The fused gradient buffers in the module's parameter layout."""
    saved = [p.clone() for p in net.params]
    module = net.net
    twin = copy.deepcopy(module)
    for p, g in zip(net.params, net.grads, strict=True):
        p.copy_(g)
    net.net = twin
    net.store()
    net.net = module
    for p, s in zip(net.params, saved, strict=True):
        p.copy_(s)
    return [p.detach().clone() for p in twin.parameters()]


@pytest.mark.parametrize("name", list(NETWORKS))
@pytest.mark.parametrize(
    "dims", [(TripletDims(3, 1), TripletDims(2, 1)), (TripletDims(1, 2), TripletDims(2, 3))]
)
def test_autoencoder_step_gradients_equal_autograd(
    name: str, dims: tuple[TripletDims, TripletDims]
) -> None:
    ae, model, disc, cfg = _setup(name, *dims)
    g = torch.Generator().manual_seed(1)
    z_s = torch.randn(40, dims[0].stacked_dim, generator=g)
    z_t = torch.randn(10, dims[1].stacked_dim, generator=g)
    idx = torch.arange(0, 40, 3)
    loss = autoencoder_loss(ae, model, disc, z_s[idx], cfg)
    loss.total.backward()  # type: ignore[no-untyped-call]
    fast = FastGAAN(ae, model, disc, cfg, z_s, z_t)
    fast.ae_opt.step = lambda: None  # type: ignore[method-assign]  # gradients only
    record = torch.empty(4)
    with torch.no_grad():
        fast.autoencoder_step(idx, record)
    expected = torch.stack([loss.total, loss.reconstruction, loss.model, loss.adversarial])
    torch.testing.assert_close(record, expected.detach(), rtol=1e-5, atol=1e-6)
    for net, module in ((fast.enc, ae.encoder), (fast.dec, ae.decoder)):
        got = _fused_grads_as_module(net)
        for p, g_fast in zip(module.parameters(), got, strict=True):
            assert p.grad is not None
            torch.testing.assert_close(g_fast, p.grad, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("name", list(NETWORKS))
def test_fused_layout_round_trips_and_forwards_like_the_module(name: str) -> None:
    ae, _, disc, _ = _setup(name)
    before = [p.detach().clone() for p in ae.parameters()]
    enc = FusedNet(ae.encoder, out_parts=ae.target.parts)
    enc.store()
    assert all(torch.equal(a, b) for a, b in zip(before, ae.parameters(), strict=True))
    z = torch.randn(33, 7, generator=torch.Generator().manual_seed(2))
    with torch.no_grad():
        padded = enc(enc.pad_input(z))
        mapped = unpad(padded.view(33, 3, -1).transpose(0, 1), ae.target.parts)
        torch.testing.assert_close(mapped, ae.encoder(z), rtol=1e-5, atol=1e-6)
        # padded output columns are exactly zero
        assert torch.all(padded.view(33, 3, -1)[:, 1, 1:] == 0)
        d = FusedNet(disc.net)
        torch.testing.assert_close(
            d(d.pad_input(mapped)).squeeze(1), disc(mapped), rtol=1e-5, atol=1e-6
        )


def _data(n_s: int, n_t: int, seed: int) -> tuple[Triplets, Triplets]:
    rng = np.random.default_rng(seed)

    def rand(n: int, d_s: int, d_a: int) -> Triplets:
        return Triplets(
            rng.uniform(-1, 1, (n, d_s)), rng.uniform(-1, 1, (n, d_a)), rng.uniform(-1, 1, (n, d_s))
        )

    return rand(n_s, 3, 1), rand(n_t, 2, 1)


SMALL_RUN = GAANConfig(
    transition=replace(GAANConfig().transition, train=TrainSettings(0.003, 50, 3)),
    discriminator_pretrain=TrainSettings(0.00256, 64, 3),
    discriminator_adversarial=TrainSettings(0.00256, 64, 3),
    autoencoder=TrainSettings(0.00256, 64, 3),
    adversarial_iterations=3,
)


@pytest.mark.parametrize("name", ["table-4.2", "tanh-deep"])
def test_fast_fit_equals_the_reference_to_rounding(name: str) -> None:
    # Same seed, same minibatches: the fast loop and the autograd reference differ only by
    # float32 summation order. Over 3 iterations × (15 + 18) steps: relative 1e-4 on every
    # recorded loss, mapped triplets within 1e-4, identical accuracies.
    network, delta, reduction = NETWORKS[name]
    cfg = replace(
        SMALL_RUN,
        network=network,
        loss_reduction=reduction,
        transition=replace(SMALL_RUN.transition, predict_delta=delta),
    )
    source, target = _data(300, 60, 0)
    fast, ref = (
        fit_gaan(source, target, cfg, seed=1),
        fit_gaan_reference(source, target, cfg, seed=1),
    )
    for f in (
        "autoencoder_total",
        "autoencoder_reconstruction",
        "autoencoder_model",
        "autoencoder_adversarial",
        "discriminator_loss",
    ):
        np.testing.assert_allclose(getattr(fast.history, f), getattr(ref.history, f), rtol=1e-4)
    for f in ("discriminator_accuracy_before", "discriminator_accuracy"):
        np.testing.assert_allclose(getattr(fast.history, f), getattr(ref.history, f), atol=1e-6)
    np.testing.assert_allclose(
        fast.mapping.to_target(source).stacked(),
        ref.mapping.to_target(source).stacked(),
        atol=1e-4,
    )
    for p, q in zip(fast.discriminator.parameters(), ref.discriminator.parameters(), strict=True):
        torch.testing.assert_close(p, q, rtol=1e-3, atol=1e-5)


def test_history_keeps_the_game_visible() -> None:
    source, target = _data(200, 40, 3)
    h = fit_gaan(source, target, SMALL_RUN, seed=0).history
    it = SMALL_RUN.adversarial_iterations
    assert h.iterations == it and h.best_iteration == it - 1 and not h.converged
    assert h.discriminator_class_accuracy.shape == (it, 2, 2)
    np.testing.assert_allclose(
        h.discriminator_class_accuracy.mean(axis=2),
        np.stack([h.discriminator_accuracy_before, h.discriminator_accuracy], axis=1),
        atol=1e-6,
    )
    for obj in (h.objective_before, h.objective_after):
        assert obj.shape == (it, 4)
        np.testing.assert_allclose(obj[:, 0], obj[:, 1:].sum(axis=1), rtol=1e-5)
    # the discriminator's step changes only the adversarial term
    np.testing.assert_allclose(h.objective_before[:, 1:3], h.objective_after[:, 1:3])
    assert not np.allclose(h.objective_before[:, 3], h.objective_after[:, 3])
    assert h.validation_objective.shape == (0, 4) and h.validation_accuracy.shape == (0,)
    back = GAANHistory.from_dict(json.loads(json.dumps(h.to_dict())))
    for name, value in h.__dict__.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(getattr(back, name), value)
        else:
            assert getattr(back, name) == value
    with pytest.raises(ConfigError, match="unknown GAAN history"):
        GAANHistory.from_dict({**h.to_dict(), "nope": 1})
    with pytest.raises(ConfigError, match="mapping"):
        GAANHistory.from_dict([1, 2])


def test_convergence_on_a_validation_split() -> None:
    source, target = _data(200, 40, 4)
    cfg = replace(
        SMALL_RUN,
        adversarial_iterations=8,
        validation_fraction=0.25,
        convergence_patience=1,
        convergence_tolerance=0.9,  # demand a 90 % improvement: stops after the 2nd iteration
    )
    res = fit_gaan(source, target, cfg, seed=0)
    h = res.history
    assert h.iterations == 2 and h.converged
    assert h.validation_objective.shape == (2, 4)
    assert h.validation_accuracy.shape == h.validation_accuracy_before.shape == (2,)
    assert h.best_iteration == int(np.argmin(h.validation_objective[:, 0]))
    assert h.autoencoder_total.shape == (2, cfg.autoencoder.epochs)
    assert len(res.mapping.to_target(source)) == len(source)
    again = fit_gaan(source, target, cfg, seed=0)
    np.testing.assert_array_equal(again.history.validation_objective, h.validation_objective)
    patient = fit_gaan(
        source, target, replace(cfg, convergence_tolerance=0.0, convergence_patience=8), seed=0
    )
    assert patient.history.iterations == 8 and not patient.history.converged


def test_convergence_settings_are_validated() -> None:
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(ParameterError, match="validation_fraction"):
            GAANConfig(validation_fraction=bad)
    with pytest.raises(ParameterError, match="convergence_patience"):
        GAANConfig(convergence_patience=0)
    with pytest.raises(ParameterError, match="convergence_tolerance"):
        GAANConfig(convergence_tolerance=-1.0)
    source, target = _data(20, 1, 5)
    with pytest.raises(EmptyDataError, match="validation_fraction"):
        fit_gaan(source, target, replace(SMALL_RUN, validation_fraction=0.2), seed=0)


@pytest.mark.parametrize("batch_size", [1, 7, 4096])
def test_mapping_inference_equals_the_modules(batch_size: int) -> None:
    ae, _, _, cfg = _setup("table-4.2")
    mapping = Mapping(ae, cfg)
    z = np.random.default_rng(0).uniform(-1, 1, (50, 7))
    with torch.no_grad():
        expected_s = ae.encoder(torch.as_tensor(z, dtype=torch.float32)).double().numpy()
        expected_t = ae.decoder(torch.as_tensor(expected_s, dtype=torch.float32)).double().numpy()
    got = mapping.encode(z, batch_size=batch_size)
    assert got.dtype == np.float64 and got.flags.c_contiguous
    np.testing.assert_allclose(got, expected_s, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(mapping.decode(got, batch_size=batch_size), expected_t, atol=1e-5)


def _denormal_survives() -> bool:
    return float(torch.tensor([1e-39], dtype=torch.float32).mul_(1.0)) != 0.0


def test_flush_denormals_flushes_inside_and_restores_the_mode_after() -> None:
    assert _denormal_survives()  # torch's default: denormals kept
    with flush_denormals() as supported:
        if not supported:  # pragma: no cover - non-x86 CPUs
            pytest.skip("this CPU cannot flush denormals")
        assert not _denormal_survives()
    assert _denormal_survives()
    # a caller that already flushes keeps flushing
    torch.set_flush_denormal(True)
    try:
        with flush_denormals():
            assert not _denormal_survives()
        assert not _denormal_survives()
    finally:
        torch.set_flush_denormal(False)
    assert _denormal_survives()


def test_fit_gaan_leaves_the_denormal_mode_as_it_found_it() -> None:
    source, target = _data(120, 40, 3)
    fit_gaan(source, target, SMALL_RUN, seed=0)
    assert _denormal_survives()
