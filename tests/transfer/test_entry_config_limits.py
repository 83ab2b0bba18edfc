"""``frugalrl transfer`` config (issue 19): a TOML file's values are typed strictly, learning
rates are bounded, ``meta`` and devices torch cannot compute on here are refused, on one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from frugalrl.errors import ConfigError
from frugalrl.transfer.entry import gaan_config_from_overrides


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            '[autoencoder]\nepochs = "10"\n',
            r"autoencoder.epochs: must be an integer, not the string",
        ),
        ('lambda_d = "2.5"\n', r"lambda_d: must be a number, not the string '2.5'"),
        (
            '[transition]\npredict_delta = "yes"\n',
            r"transition.predict_delta: must be true or false",
        ),
        ('[network]\nbranch_hidden = "16,32"\n', r"network.branch_hidden: must be a list"),
        (
            '[network]\nbranch_hidden = [16, "32"]\n',
            r"network.branch_hidden\[1\]: must be an integer",
        ),
    ],
)
def test_toml_values_are_typed_strictly(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "gaan.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=match) as exc:
        gaan_config_from_overrides(config_file=path)
    assert str(exc.value).startswith(str(path)) and "\n" not in str(exc.value)


def test_typed_toml_values_and_set_strings(tmp_path: Path) -> None:
    path = tmp_path / "gaan.toml"
    path.write_text("lambda_d = 2\n[autoencoder]\nepochs = 10\n[network]\nbranch_hidden = [16]\n")
    cfg = gaan_config_from_overrides(config_file=path)
    assert (
        cfg.lambda_d == 2.0 and cfg.autoencoder.epochs == 10 and cfg.network.branch_hidden == (16,)
    )
    cfg = gaan_config_from_overrides(
        {"autoencoder.epochs": "12", "transition.predict_delta": "yes"}
    )
    assert cfg.autoencoder.epochs == 12 and cfg.transition.predict_delta is True


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"device": "meta"}, r"^device: 'meta' is torch's shape-only device"),
        ({"transition.device": "meta"}, r"^transition.device: 'meta' is torch's shape-only"),
        ({"autoencoder.lr": "1e300"}, r"^autoencoder.lr: must be <= 10 \(larger steps diverge"),
        ({"transition.train.lr": "inf"}, r"^transition.train.lr: must be a finite number"),
    ],
)
def test_bad_devices_and_learning_rates(overrides: dict[str, str], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        gaan_config_from_overrides(overrides)


def test_devices_torch_cannot_use_here_are_refused() -> None:
    import torch

    if torch.cuda.is_available():
        n = torch.cuda.device_count()
        with pytest.raises(ConfigError, match=f"this machine has {n} cuda device"):
            gaan_config_from_overrides({"device": f"cuda:{n}"})
    else:
        with pytest.raises(ConfigError, match="torch finds no cuda device on this machine"):
            gaan_config_from_overrides({"device": "cuda"})
    assert gaan_config_from_overrides({"device": "cpu"}).device == "cpu"


def test_cli_set_device_meta_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from frugalrl.cli import main

    out = tmp_path / "o"
    argv = ["transfer", "--source", "s.npz", "--target", "t.npz", "--out", str(out)]
    assert main([*argv, "--set", "device=meta"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("frugalrl: error: device: 'meta'") and err.count("\n") == 1
    assert not out.exists()
