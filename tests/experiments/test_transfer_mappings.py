"""tl-mappings: spec parsing, config checks, units (the quick preset runs in test_quick_presets)."""

from __future__ import annotations

import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.transfer_mappings import (
    DEFAULT_MAPPINGS,
    MappingsConfig,
    parse_mapping_spec,
)


def test_parse_mapping_spec() -> None:
    assert parse_mapping_spec("thesis") == ("thesis", False, False)
    assert parse_mapping_spec("affine+support") == ("affine", True, False)
    assert parse_mapping_spec("mlp+support+dynamics") == ("mlp", True, True)
    for bad in ("quadratic", "affine+nope", "gw+support", "affine+support+support", ""):
        with pytest.raises(ConfigError):
            parse_mapping_spec(bad)
    for spec in DEFAULT_MAPPINGS:
        parse_mapping_spec(spec)


def test_config_checks() -> None:
    with pytest.raises(ConfigError):
        MappingsConfig(mappings=("affine+x",))
    with pytest.raises(ConfigError):
        MappingsConfig(target_sizes=(100, 99_999))
    with pytest.raises(ConfigError):
        MappingsConfig(sources=())
    with pytest.raises(ConfigError):
        MappingsConfig(box_test_size=1)


def test_units_cover_every_mapping_source_and_budget() -> None:
    exp = get_experiment("tl-mappings")
    cfg = resolve_config(exp.config_cls, preset=exp.quick)
    units = exp.units(cfg, [0, 3])
    keys = [u.key for u in units]
    assert len(keys) == len(set(keys))
    per_seed = 1 + len(cfg.target_sizes) * len(cfg.sources) * len(cfg.mappings)
    assert len(units) == 2 * per_seed
    assert "seed=3/L=200/src=pend/map=mlp_support_dynamics" in keys
