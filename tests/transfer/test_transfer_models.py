"""The networks of Fig. 4.2: shapes for any dimensions, architecture, seeded initialization."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn

from frugalrl.data.types import Triplets
from frugalrl.errors import ShapeError
from frugalrl.models import NetworkConfig, TransitionModel, TripletDims
from frugalrl.transfer import Discriminator, Mapping, TripletAutoencoder

dims_st = st.builds(TripletDims, st.integers(1, 5), st.integers(1, 4))


@settings(max_examples=15, deadline=None)
@given(source=dims_st, target=dims_st, n=st.integers(0, 7))
def test_shapes_for_any_dimensions(source: TripletDims, target: TripletDims, n: int) -> None:
    net = NetworkConfig(branch_hidden=(4, 6), trunk_hidden=(5,))
    ae = TripletAutoencoder(source, target, network=net)
    z = torch.randn(n, source.stacked_dim)
    mapped, rec = ae(z)
    assert mapped.shape == (n, target.stacked_dim)
    assert rec.shape == (n, source.stacked_dim)
    disc = Discriminator(target, network=net)
    assert disc(mapped).shape == (n,)
    p = disc.probability(mapped)
    assert torch.all((p > 0) & (p < 1))
    model = TransitionModel(target.obs_dim, target.act_dim, network=net)
    pred = model.predict(np.zeros((n, target.obs_dim)), np.zeros((n, target.act_dim)))
    assert pred.shape == (n, target.obs_dim)
    mapping = Mapping(ae)
    rng = np.random.default_rng(n)
    src = Triplets(
        rng.normal(size=(n, source.obs_dim)),
        rng.normal(size=(n, source.act_dim)),
        rng.normal(size=(n, source.obs_dim)),
    )
    out = mapping.to_target(src)
    assert (len(out), out.obs_dim, out.act_dim) == (n, target.obs_dim, target.act_dim)
    back = mapping.to_source(out)
    assert (len(back), back.obs_dim, back.act_dim) == (n, source.obs_dim, source.act_dim)


def _linears(module: nn.Module) -> list[tuple[int, int]]:
    return [(m.in_features, m.out_features) for m in module.modules() if isinstance(m, nn.Linear)]


def test_architecture_is_fig_4_2() -> None:
    ae = TripletAutoencoder(TripletDims(3, 1), TripletDims(2, 1))
    enc = ae.encoder
    assert [_linears(b) for b in enc.branches] == [
        [(3, 64), (64, 128)],
        [(1, 64), (64, 128)],
        [(3, 64), (64, 128)],
    ]
    assert _linears(enc.trunk) == [(384, 64), (64, 5)]
    assert _linears(ae.decoder.trunk) == [(384, 64), (64, 7)]
    assert _linears(Discriminator(TripletDims(2, 1)).net.trunk) == [(384, 64), (64, 1)]
    model = TransitionModel(2, 1)
    assert len(model.net.branches) == 2
    assert _linears(model.net.trunk) == [(256, 64), (64, 2)]
    relus = [m for m in enc.modules() if isinstance(m, nn.ReLU)]
    assert len(relus) == 3 * 2 + 1  # two per branch, one after the 64-unit trunk layer
    assert not isinstance(list(enc.trunk)[-1], nn.ReLU | nn.Tanh)  # linear output by default


def test_tanh_output_option_bounds_the_mapping() -> None:
    ae = TripletAutoencoder(
        TripletDims(1, 1), TripletDims(1, 1), network=NetworkConfig(autoencoder_output="tanh")
    )
    mapped, rec = ae(100 * torch.randn(50, 3))
    assert mapped.abs().max() <= 1 and rec.abs().max() <= 1
    assert isinstance(list(ae.encoder.trunk)[-1], nn.Tanh)


def test_generator_makes_initialization_reproducible() -> None:
    def params(seed: int) -> list[torch.Tensor]:
        g = torch.Generator().manual_seed(seed)
        return [
            p.detach().clone() for p in Discriminator(TripletDims(2, 1), generator=g).parameters()
        ]

    a, b, c = params(0), params(0), params(1)
    assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(torch.equal(x, y) for x, y in zip(a, c, strict=True))
    # Same scheme as torch.nn.Linear: weights within ±1/sqrt(fan_in).
    first = a[0]
    assert first.abs().max() <= 1 / np.sqrt(first.shape[1]) + 1e-7


def test_predict_delta_adds_the_state() -> None:
    model = TransitionModel(2, 1, predict_delta=True)
    last = list(model.net.trunk)[-1]
    assert isinstance(last, nn.Linear)
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    obs = np.array([[0.3, -0.2], [1.0, 0.5]])
    np.testing.assert_allclose(model.predict(obs, np.zeros((2, 1))), obs, atol=1e-7)
    plain = TransitionModel(2, 1)
    plast = list(plain.net.trunk)[-1]
    assert isinstance(plast, nn.Linear)
    with torch.no_grad():
        plast.weight.zero_()
        plast.bias.zero_()
    np.testing.assert_allclose(plain.predict(obs, np.zeros((2, 1))), 0.0)


def test_bad_dimensions() -> None:
    with pytest.raises(ShapeError, match="obs_dim"):
        TripletDims(0, 1)
    with pytest.raises(ShapeError, match="act_dim"):
        TripletDims(2, 1.5)  # type: ignore[arg-type]
    model = TransitionModel(2, 1)
    with pytest.raises(ShapeError, match="columns"):
        model.predict(np.zeros((3, 3)), np.zeros((3, 1)))
    with pytest.raises(ShapeError, match="rows"):
        model.predict(np.zeros((3, 2)), np.zeros((2, 1)))
