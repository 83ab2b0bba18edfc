"""Hyperparameter dataclasses: Table 4.2 defaults, validation, JSON round trips."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest

from frugalrl.errors import ConfigError, ParameterError
from frugalrl.models import NetworkConfig, TrainSettings, TransitionModelConfig
from frugalrl.transfer import GAANConfig
from frugalrl.transfer.gw import GWConfig
from frugalrl.transfer.structured import StructuredMappingConfig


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
    with pytest.raises(ConfigError, match="unknown config field 'lambda_x' of GAANConfig"):
        GAANConfig.from_dict({"lambda_x": 1.0})
    with pytest.raises(ConfigError, match=r"unknown config field 'autoencoder\.x' of TrainSett"):
        GAANConfig.from_dict({"autoencoder": {"lr": 0.1, "batch_size": 1, "epochs": 1, "x": 1}})
    with pytest.raises(ConfigError, match=r"^autoencoder\.lr: must be > 0"):
        GAANConfig.from_dict({"autoencoder": {"lr": -1, "batch_size": 1, "epochs": 1}})
    with pytest.raises(ConfigError, match="GAANConfig needs a table of fields"):
        GAANConfig.from_dict([1, 2])
    assert GAANConfig.from_dict({}) == GAANConfig()


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"torch_threads": "2"}, r"^torch_threads: must be an integer, not the string '2'"),
        ({"torch_threads": True}, r"^torch_threads: must be a number, not true/false"),
        ({"transition": {"predict_delta": 1}}, r"^transition\.predict_delta: must be true or"),
        ({"network": {"branch_hidden": []}}, r"^network: branch_hidden needs at least one layer"),
        ({"network": {"branch_hidden": [8.5]}}, r"^network\.branch_hidden\[0\]: must be an"),
        ({"lambda_d": float("nan")}, r"^lambda_d: must be a number, got NaN"),
        ({"transition": 3}, r"^transition: must be a table of fields"),
        ({"autoencoder": {"lr": 0.1}}, r"^autoencoder\.batch_size: is required \(it has no"),
    ],
)
def test_from_dict_refuses_values_of_the_wrong_type(data: dict[str, object], match: str) -> None:
    """A saved config has typed values: a string for a number, a number for true/false, a
    non-integral width are refused with a one-line message naming the field, not converted."""
    with pytest.raises(ConfigError, match=match) as info:
        GAANConfig.from_dict(data)
    assert "\n" not in str(info.value)


def test_from_dict_loads_any_size_and_integral_floats() -> None:
    """A saved config loads whatever its sizes (no --allow-large bound), lists become tuples,
    and an integral float (a JSON writer's 8.0) is the integer it spells."""
    cfg = GAANConfig.from_dict(
        {"autoencoder": {"lr": 0.1, "batch_size": 10**7, "epochs": 10**6}, "torch_threads": 2.0}
    )
    assert cfg.autoencoder.batch_size == 10**7 and cfg.autoencoder.epochs == 10**6
    assert cfg.torch_threads == 2 and isinstance(cfg.torch_threads, int)
    net = NetworkConfig.from_dict({"branch_hidden": [8, 9], "trunk_hidden": []})
    assert net.branch_hidden == (8, 9) and net.trunk_hidden == ()


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: TrainSettings(1e-3, "10", 1), r"^TrainSettings\.batch_size: must be an integer"),  # type: ignore[arg-type]
        (lambda: TrainSettings(1e-3, 10, 2.0), r"^TrainSettings\.epochs: must be an integer"),  # type: ignore[arg-type]
        (lambda: TrainSettings(11.0, 10, 1), r"^TrainSettings\.lr: must be <= 10"),
        (
            lambda: TrainSettings(1e-3, 10**9, 1),
            r"^TrainSettings\.batch_size: must be <= 100_000_000",
        ),
        (
            lambda: NetworkConfig(branch_hidden=(70_000,)),
            r"^NetworkConfig\.branch_hidden: must be <=",
        ),
        (
            lambda: NetworkConfig(trunk_hidden=(True,)),
            r"^NetworkConfig\.trunk_hidden: must be a number",
        ),
        (
            lambda: GAANConfig(validation_fraction=1.0),
            r"^GAANConfig\.validation_fraction: must be < 1",
        ),
        (lambda: GAANConfig(device="meta"), r"^GAANConfig\.device: 'meta' is torch's shape-only"),
        (lambda: TransitionModelConfig(device=""), r"^TransitionModelConfig\.device: '' is not a"),
        (lambda: GWConfig(mass=1.5), r"^GWConfig\.mass: must be <= 1"),
        (lambda: GWConfig(max_iter=0), r"^GWConfig\.max_iter: must be >= 1"),
        (lambda: GWConfig(normalize_costs=1), r"^GWConfig\.normalize_costs: must be true or"),  # type: ignore[arg-type]
        (
            lambda: StructuredMappingConfig(state_assignment=(0, -1)),
            r"^StructuredMappingConfig\.state_assignment: must be >= 0",
        ),
        (
            lambda: StructuredMappingConfig(mlp_hidden=(0,)),
            r"^StructuredMappingConfig\.mlp_hidden: must be >= 1",
        ),
        (
            lambda: StructuredMappingConfig(support_k=0),
            r"^StructuredMappingConfig\.support_k: must be >= 1",
        ),
        (
            lambda: StructuredMappingConfig(lambda_t=math.inf),
            r"^StructuredMappingConfig\.lambda_t: must be a finite number",
        ),
    ],
)
def test_direct_construction_states_class_field_and_rule(make: object, match: str) -> None:
    """Built in Python, a config checks every field against its annotated type
    (:func:`frugalrl.config.check_fields`): one line naming the class, the field and the rule."""
    with pytest.raises(ParameterError, match=match) as info:
        make()  # type: ignore[operator]
    assert "\n" not in str(info.value)


def test_a_config_saved_on_a_gpu_machine_loads_here_on_the_cpu() -> None:
    import torch

    from frugalrl.models.config import TransitionModelConfig
    from frugalrl.transfer import GAANConfig

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    data = TransitionModelConfig().to_dict()
    data["device"] = "cuda:0"
    assert TransitionModelConfig.from_dict(data).device == "cpu"
    gaan = GAANConfig().to_dict()
    gaan["device"] = "cuda"
    gaan["transition"]["device"] = "cuda"
    loaded = GAANConfig.from_dict(gaan)
    assert (loaded.device, loaded.transition.device) == ("cpu", "cpu")
    data["device"] = "gpu"  # not a torch device at all: refused
    with pytest.raises(ConfigError, match="device"):
        TransitionModelConfig.from_dict(data)
