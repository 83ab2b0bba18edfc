"""Hyperparameter dataclasses: Table 4.2 defaults, validation, JSON round trips."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from frugalrl.errors import ConfigError, ParameterError
from frugalrl.transfer import GAANConfig, NetworkConfig, TrainSettings, TransitionModelConfig


def test_defaults_are_table_4_2() -> None:
    cfg = GAANConfig()
    assert cfg.discriminator_pretrain == TrainSettings(0.00256, 237, 23)
    assert cfg.discriminator_adversarial == TrainSettings(0.00256, 176, 18)
    assert cfg.transition.train == TrainSettings(0.001, 100, 100)
    assert cfg.autoencoder == TrainSettings(0.00256, 237, 68)
    assert cfg.adversarial_iterations == 20
    assert (cfg.lambda_d, cfg.lambda_t, cfg.lambda_r) == (5.31979, 1.14826, 12.62707)
    assert cfg.network.branch_hidden == (64, 128)
    assert cfg.network.trunk_hidden == (64,)
    assert cfg.network.activation == "relu"
    assert cfg.transition.predict_delta is False
    assert cfg.torch_threads == 1 and cfg.device == "cpu"


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: TrainSettings(0.0, 10, 1), "lr"),
        (lambda: TrainSettings(1e-3, 0, 1), "batch_size"),
        (lambda: TrainSettings(1e-3, 10, -1), "epochs"),
        (lambda: TrainSettings(float("nan"), 10, 1), "lr"),
        (lambda: GAANConfig(lambda_d=-1.0), "lambda_d"),
        (lambda: GAANConfig(adversarial_iterations=-1), "adversarial_iterations"),
        (lambda: GAANConfig(pretrain_negatives="noise"), "pretrain_negatives"),  # type: ignore[arg-type]
        (lambda: GAANConfig(loss_reduction="max"), "loss_reduction"),  # type: ignore[arg-type]
        (lambda: GAANConfig(torch_threads=0), "torch_threads"),
        (lambda: NetworkConfig(activation="swish"), "activation"),  # type: ignore[arg-type]
        (lambda: NetworkConfig(branch_hidden=()), "branch_hidden"),
        (lambda: TransitionModelConfig(predict_delta=1), "predict_delta"),  # type: ignore[arg-type]
    ],
)
def test_invalid_values_are_refused(make: object, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        make()  # type: ignore[operator]


def test_zero_lambda_is_allowed_for_ablations() -> None:
    assert replace(GAANConfig(), lambda_t=0.0).lambda_t == 0.0


def test_round_trip_through_json() -> None:
    cfg = replace(
        GAANConfig(),
        lambda_t=0.5,
        network=NetworkConfig(branch_hidden=(8, 16), trunk_hidden=(4, 4)),
        transition=TransitionModelConfig(predict_delta=True),
    )
    text = json.dumps(cfg.to_dict())
    assert GAANConfig.from_dict(json.loads(text)) == cfg
    tcfg = TransitionModelConfig(train=TrainSettings(0.01, 5, 2))
    assert TransitionModelConfig.from_dict(json.loads(json.dumps(tcfg.to_dict()))) == tcfg


def test_from_dict_refuses_unknown_and_invalid_fields() -> None:
    with pytest.raises(ConfigError, match="unknown GAANConfig field"):
        GAANConfig.from_dict({"lambda_x": 1.0})
    with pytest.raises(ConfigError, match=r"GAANConfig\.autoencoder"):
        GAANConfig.from_dict({"autoencoder": {"lr": 0.1, "batch_size": 1, "epochs": 1, "x": 1}})
    with pytest.raises(ConfigError, match="lr"):
        GAANConfig.from_dict({"autoencoder": {"lr": -1, "batch_size": 1, "epochs": 1}})
    with pytest.raises(ConfigError, match="mapping"):
        GAANConfig.from_dict([1, 2])
    assert GAANConfig.from_dict({}) == GAANConfig()
