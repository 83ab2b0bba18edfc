"""Config resolution: defaults, presets, config files, --set overrides, type and range errors
(every bad value listed in issue 10), size bounds, hashing, field docs, --show-config text."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments import get_experiment, list_experiments
from frugalrl.experiments.config import (
    config_from_dict,
    config_hash,
    config_to_dict,
    describe_config,
    field_docs,
    load_config_file,
    parse_overrides,
    resolve_config,
)


@dataclass(frozen=True)
class Cfg:
    """A test config."""

    n: int = 3
    """Number of things."""
    lr: float = 0.1
    """Learning rate."""
    flag: bool = False
    """A switch."""
    goals: tuple[float, ...] = (0.0, 0.1)
    """Goals."""
    mode: Literal["sum", "mean"] = "sum"
    """Aggregation."""
    budget: float = math.inf
    """Budget (inf allowed)."""
    name: str | None = None
    """Optional name."""


def test_defaults_preset_and_overrides_apply_in_order() -> None:
    cfg = resolve_config(Cfg, preset={"n": 5, "lr": 0.5}, overrides={"n": "7", "flag": "true"})
    assert (cfg.n, cfg.lr, cfg.flag) == (7, 0.5, True)


@pytest.mark.parametrize(
    ("field", "text", "expected"),
    [
        ("goals", "0,0.2,0.4", (0.0, 0.2, 0.4)),
        ("goals", "[0.3]", (0.3,)),
        ("n", "1e3", 1000),
        ("budget", "inf", math.inf),
        ("mode", "mean", "mean"),
        ("name", "none", None),
        ("name", "abc", "abc"),
    ],
)
def test_string_values_are_coerced(field: str, text: str, expected: object) -> None:
    assert getattr(resolve_config(Cfg, overrides={field: text}), field) == expected


@pytest.mark.parametrize(
    ("field", "text", "match"),
    [
        ("n", "abc", "integer"),
        ("n", "2.5", "integer"),
        ("lr", "fast", "number"),
        ("lr", "nan", "NaN"),
        ("flag", "maybe", "true or false"),
        ("mode", "median", "one of"),
        ("goals", "a,b", "number"),
        ("nope", "1", "unknown config field 'nope'"),
    ],
)
def test_bad_values_raise_config_error(field: str, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        resolve_config(Cfg, overrides={field: text})


def test_parse_overrides_rejects_items_without_equals() -> None:
    assert parse_overrides(["a=1", "b = x=y"]) == {"a": "1", "b": "x=y"}
    with pytest.raises(ConfigError, match="field=value"):
        parse_overrides(["oops"])


def test_dict_round_trip_and_hash() -> None:
    cfg = resolve_config(Cfg, overrides={"goals": "0.4", "budget": "inf"})
    data = config_to_dict(cfg)
    assert data["budget"] == "inf"
    assert config_from_dict(Cfg, data) == cfg
    assert config_hash(cfg) == config_hash(config_from_dict(Cfg, data))
    assert config_hash(cfg) != config_hash(Cfg())


def test_field_docs_reads_the_docstring_of_each_field() -> None:
    docs = field_docs(Cfg)
    assert docs["lr"] == "Learning rate."
    assert set(docs) == {"n", "lr", "flag", "goals", "mode", "budget", "name"}


@dataclass(frozen=True)
class Derived(Cfg):
    """A config that inherits fields."""

    extra: int = 1
    """An extra field."""


def test_field_docs_include_inherited_fields() -> None:
    docs = field_docs(Derived)
    assert docs["extra"] == "An extra field."
    assert docs["lr"] == "Learning rate."


# -- the experiment configs through the one config layer ---------------------------------------


# Values that passed validation and failed inside a unit, or gave tracebacks (issue 10).
_SCALAR_BAD = [
    ("policy_std", "-1", "policy_std: must be > 0"),
    ("policy_std", "0", "policy_std: must be > 0"),
    ("policy_std", "inf", "policy_std: must be a finite number"),
    ("learning_rate", "-inf", "learning_rate: must be > 0"),
    ("gamma_expert", "1.5", "gamma_expert: must be < 1"),
    ("n_eval_states", "0", "n_eval_states: must be >= 1"),
    ("irl_horizon", "0", "irl_horizon: must be >= 1"),
    ("irl_n_gammas", "-1", "irl_n_gammas: must be >= 2"),
    ("sample_budget", "1e12", "sample_budget: must be <= 100_000_000 (a size bound"),
    ("max_grad_norm", "-1", "max_grad_norm: must be >= 0"),
    ("tolerance", "nan", "tolerance: must be a number, got NaN"),
]


@pytest.mark.parametrize("experiment", ["irl-sample-efficiency", "irl-vs-real"])
@pytest.mark.parametrize(("field", "text", "match"), _SCALAR_BAD)
def test_listed_bad_values_are_refused(experiment: str, field: str, text: str, match: str) -> None:
    cls = get_experiment(experiment).config_cls
    with pytest.raises(ConfigError) as exc:
        resolve_config(cls, overrides={field: text})
    assert match in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize(
    ("experiment", "field", "text", "match"),
    [
        ("lqg-basics", "policy_std", "-1", "policy_std: must be > 0"),
        ("lqg-basics", "gamma", "1", "gamma: must be < 1"),
        ("irl-pitch", "n_eval_states", "0", "n_eval_states: must be >= 1"),
        ("irl-pitch", "eval_gamma", "1.5", "eval_gamma: must be <= 1"),
        ("irl-mountaincar", "sample_budget", "1e12", "size bound"),
        ("irl-landscape", "n_gammas", "1e9", "size bound"),
        ("irl-landscape", "goals", "0,nan", "goals[1]: must be a number, got NaN"),
        ("tl-prediction", "adversarial_iterations", "1e12", "size bound"),
        ("tl-prediction", "test_size", "0", "test_size: must be >= 1"),
        ("tl-control", "eval_episodes", "0", "eval_episodes: must be >= 1"),
        ("tl-synthetic-budget", "budgets", "0,-5", "budgets[1]: must be >= 0"),
        ("selftest", "n_draws", "-3", "n_draws: must be >= 1"),
    ],
)
def test_ranges_of_other_experiments(experiment: str, field: str, text: str, match: str) -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_config(get_experiment(experiment).config_cls, overrides={field: text})
    assert match in str(exc.value)


def test_size_bounds_lift_with_allow_large_and_saved_configs_reload() -> None:
    cls = get_experiment("irl-vs-real").config_cls
    cfg = resolve_config(cls, overrides={"sample_budget": "2e8"}, allow_large=True)
    assert cfg.sample_budget == 200_000_000
    # a saved config (manifest.json) is not re-bounded: the run was started with --allow-large
    assert config_from_dict(cls, config_to_dict(cfg)) == cfg


def test_every_preset_resolves_and_round_trips() -> None:
    for exp in list_experiments():
        cfg = resolve_config(exp.config_cls, preset=exp.quick)
        assert config_from_dict(exp.config_cls, config_to_dict(cfg)) == cfg
        text = describe_config(cfg)
        assert text.count("\n") >= 2 * len(config_to_dict(cfg)) - 1  # a docstring per field


def test_config_file_sits_between_preset_and_set(tmp_path: Path) -> None:
    path = tmp_path / "exp.toml"
    path.write_text("n = 9\nlr = 0.25\ngoals = [0.5]\n")
    cfg = resolve_config(Cfg, preset={"n": 5, "flag": True}, config_file=path, overrides={"n": "2"})
    assert (cfg.n, cfg.lr, cfg.flag, cfg.goals) == (2, 0.25, True, (0.5,))
    path.write_text("[table]\nn = 1\n")
    with pytest.raises(ConfigError, match=r"flat 'field = value' lines; remove the table"):
        load_config_file(path)
    path.write_text("nope = 1\n")
    with pytest.raises(ConfigError, match="unknown config field 'nope'"):
        resolve_config(Cfg, config_file=path)
    with pytest.raises(ConfigError, match="not a regular file"):
        resolve_config(Cfg, config_file="/dev/zero")


def test_describe_config_shows_types_defaults_and_docstrings() -> None:
    text = describe_config(resolve_config(Cfg, overrides={"n": "7"}))
    assert "n: int = 7  [default 3]" in text
    assert "    Number of things." in text
    assert "mode: 'sum' | 'mean' = 'sum'" in text
    assert "budget: float = inf" in text


# -- issue 19: irl-baselines through the config layer, values that failed at run time, typed TOML
# files, equal configs hashing equal, hard bounds that --allow-large does not lift ------------

_BASELINES_BAD = [
    ("policy_std", "-1", "policy_std: must be > 0"),
    ("policy_std", "0", "policy_std: must be > 0"),
    ("policy_std", "inf", "policy_std: must be a finite number"),
    ("policy_std", "1e-300", "policy_std: must be >= 1e-06"),
    ("learning_rate", "-inf", "learning_rate: must be > 0"),
    ("learning_rate", "1e300", "learning_rate: must be <= 10"),
    ("sample_budget", "1e12", "sample_budget: must be <= 100_000_000 (a size bound"),
    ("sample_budget", "1", "sample_budget (1) is less than one REINFORCE update"),
    ("pitch_sample_budget", "0", "pitch_sample_budget: must be >= 1"),
    ("pitch_policy_std", "-0.2", "pitch_policy_std: must be > 0"),
    ("pitch_learning_rate", "nan", "pitch_learning_rate: must be a number, got NaN"),
    ("gamma_expert", "1", "gamma_expert: must be < 1"),
    ("gamma_expert", "0", "gamma_expert: must be > 0"),
    ("goal", "inf", "goal: must be a finite number"),
    ("n_demo_starts", "0", "n_demo_starts: must be >= 1"),
    ("demo_horizon", "-1", "demo_horizon: must be >= 1"),
    ("demo_horizon", "1e8", "demo_horizon: must be <= 1_000_000 (a size bound"),
    ("expert_noise", "0", "expert_noise: must be > 0"),
    ("noisy_expert_noise", "inf", "noisy_expert_noise: must be a finite number"),
    ("saturation", "0", "saturation: must be > 0"),
    ("shift_range", "1,inf", "shift_range[1]: must be a finite number"),
    ("shift_range", "-1,1", "shift_range[0]: must be >= 0"),
    ("max_horizon", "0", "max_horizon: must be >= 1"),
    ("n_init_states", "1e9", "n_init_states: must be <= 1_000_000 (a size bound"),
    ("eval_spacing", "0", "eval_spacing: must be >= 1"),
    ("eval_horizon", "0", "eval_horizon: must be >= 1"),
    ("n_eval_states", "-5", "n_eval_states: must be >= 1"),
    ("tolerance", "1", "tolerance: must be < 1"),
    ("irl_n_gammas", "1", "irl_n_gammas: must be >= 2"),
    ("irl_n_theta0", "1e9", "irl_n_theta0: must be <= 10_000 (a size bound"),
    ("irl_max_iter", "-1", "irl_max_iter: must be >= 0"),
    ("mc_expert_weights", "0,nan,0", "mc_expert_weights[1]: must be a number, got NaN"),
    ("mc_demo_episodes", "0", "mc_demo_episodes: must be >= 1"),
    ("mc_sample_budget", "1e12", "mc_sample_budget: must be <= 100_000_000 (a size bound"),
    ("mc_eval_episodes", "0", "mc_eval_episodes: must be >= 1"),
    ("mc_irl_n_gammas", "0", "mc_irl_n_gammas: must be >= 2"),
    ("mc_irl_n_directions", "2.5", "mc_irl_n_directions: must be an integer"),
]


@pytest.mark.parametrize(("field", "text", "match"), _BASELINES_BAD)
def test_irl_baselines_refuses_bad_values(field: str, text: str, match: str) -> None:
    cls = get_experiment("irl-baselines").config_cls
    with pytest.raises(ConfigError) as exc:
        resolve_config(cls, overrides={field: text})
    assert match in str(exc.value) and "\n" not in str(exc.value)


def test_irl_baselines_defaults_and_quick_preset_are_unchanged() -> None:
    exp = get_experiment("irl-baselines")
    # the hashes of results/records.json (irl-baselines measured at these defaults)
    assert config_hash(exp.config_cls()) == "b3a9b4b56d782211"
    assert config_hash(resolve_config(exp.config_cls, preset=exp.quick)) == "c66dcea8d6e5ca9a"


def test_irl_baselines_cli_refuses_a_negative_std_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from frugalrl.cli import main

    out = tmp_path / "o"
    argv = ["run", "irl-baselines", "--quick", "--set", "policy_std=-1", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == "frugalrl: error: policy_std: must be > 0 (got -1)\n"
    assert not out.exists()


# Values that passed validation and then failed inside a unit (after the run folder was made).
_RUNTIME_FAILURES = [
    ("lqg-basics", {"sample_budget": "1"}, "sample_budget (1) is less than one REINFORCE update"),
    ("lqg-basics", {"action_noise_std": "0"}, "action_noise_std: must be > 0"),
    ("lqg-basics", {"action_noise_std": "1e-6"}, "action_noise_std: must be >= 0.001"),
    ("lqg-basics", {"learning_rate": "1e300"}, "learning_rate: must be <= 10"),
    ("lqg-basics", {"lr_decay": "1e300"}, "lr_decay: must be <= 1"),
    ("lqg-basics", {"policy_std": "1e-300"}, "policy_std: must be >= 1e-06"),
    ("irl-pitch", {"policy_std": "1e-300"}, "policy_std: must be >= 1e-06"),
    ("irl-pitch", {"learning_rate": "1e300"}, "learning_rate: must be <= 10"),
    (
        "irl-pitch",
        {"sample_budget": "150", "early_samples": "100"},
        "sample_budget (150) is less than one REINFORCE update",
    ),
    ("irl-sample-efficiency", {"learning_rate": "1e300"}, "learning_rate: must be <= 10"),
    ("irl-sample-efficiency", {"learning_rates": "0.1,1e300"}, "learning_rates[1]: must be <="),
    ("irl-sample-efficiency", {"policy_std": "1e-300"}, "policy_std: must be >= 1e-06"),
    (
        "irl-sample-efficiency",
        {"sample_budget": "100", "eval_spacing": "10"},
        "sample_budget (100) is less than one REINFORCE update",
    ),
    (
        "irl-vs-real",
        {"sample_budget": "300", "early_samples": "100"},
        "sample_budget (300) is less than one REINFORCE update",
    ),
    ("irl-mountaincar", {"r0_std": "1e-300"}, "r0_std: must be >= 1e-06"),
    ("irl-mountaincar", {"learning_rate": "1e300"}, "learning_rate: must be <= 10"),
    (
        "irl-mountaincar",
        {"sample_budget": "1000"},
        "sample_budget (1000) is less than one REINFORCE update",
    ),
]


@pytest.mark.parametrize(("experiment", "overrides", "match"), _RUNTIME_FAILURES)
def test_values_that_failed_at_run_time_are_refused_by_validation(
    experiment: str, overrides: dict[str, str], match: str
) -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_config(get_experiment(experiment).config_cls, overrides=overrides)
    assert match in str(exc.value) and "\n" not in str(exc.value)


def test_a_too_small_budget_is_refused_before_the_run_folder_is_made(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from frugalrl.cli import main

    out = tmp_path / "o"
    assert main(["run", "lqg-basics", "--set", "sample_budget=1", "--out", str(out)]) == 2
    assert "is less than one REINFORCE update" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ('n = "40"', r"exp.toml: n: must be an integer, not the string '40'"),
        ('flag = "yes"', r"exp.toml: flag: must be true or false, not the string 'yes'"),
        ("flag = 1", r"flag: must be true or false, not 1"),
        ('lr = "0.5"', r"lr: must be a number, not the string '0.5'"),
        ('goals = "0.1,0.2"', r"goals: must be a list, not the string '0.1,0.2'"),
        ('goals = [0.1, "0.2"]', r"goals\[1\]: must be a number, not the string '0.2'"),
    ],
)
def test_toml_values_are_typed_strictly(tmp_path: Path, line: str, match: str) -> None:
    path = tmp_path / "exp.toml"
    path.write_text(line + "\n")
    with pytest.raises(ConfigError, match=match) as exc:
        resolve_config(Cfg, config_file=path)
    assert "\n" not in str(exc.value)


def test_toml_types_that_fit_and_set_strings_still_parse(tmp_path: Path) -> None:
    path = tmp_path / "exp.toml"
    path.write_text('n = 4\nlr = 1\nbudget = "inf"\ngoals = [0, 0.5]\nflag = true\nname = "x"\n')
    cfg = resolve_config(Cfg, config_file=path)
    assert (cfg.n, cfg.lr, cfg.budget, cfg.goals, cfg.flag, cfg.name) == (
        4,
        1.0,
        math.inf,
        (0.0, 0.5),
        True,
        "x",
    )
    path.write_text("budget = inf\n")  # TOML's own infinity
    assert resolve_config(Cfg, config_file=path).budget == math.inf
    # --set strings are parsed by the field's type, as before
    cfg = resolve_config(Cfg, overrides={"n": "40", "flag": "yes", "goals": "0.1,0.2"})
    assert (cfg.n, cfg.flag, cfg.goals) == (40, True, (0.1, 0.2))
    # on an experiment: a quoted number in the file is refused
    path.write_text('sample_budget = "6000"\n')
    with pytest.raises(ConfigError, match="sample_budget: must be an integer, not the string"):
        resolve_config(get_experiment("irl-baselines").config_cls, config_file=path)


def _set_text(value: object) -> str:
    """A config_to_dict value as a --set string."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return ",".join(_set_text(v) for v in value)
    return repr(value) if isinstance(value, float) else str(value)


def _toml_text(value: object) -> str:
    """A config_to_dict value as a TOML value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_toml_text(v) for v in value) + "]"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(value)


def _toml_file(path: Path, data: dict[str, object]) -> Path:
    # TOML has no null: a None field (always its default here) is left out
    path.write_text("".join(f"{k} = {_toml_text(v)}\n" for k, v in data.items() if v is not None))
    return path


@pytest.mark.parametrize("name", [e.name for e in list_experiments()])
def test_equal_configs_hash_equal(name: str, tmp_path: Path) -> None:
    exp = get_experiment(name)
    cls = exp.config_cls
    for preset in (None, exp.quick):
        cfg = resolve_config(cls, preset=preset)
        data = config_to_dict(cfg)
        expected = config_hash(cfg)
        if preset is None:
            assert expected == config_hash(cls())
        restated = [
            # every field restated on the command line, as --set strings
            resolve_config(cls, overrides={k: _set_text(v) for k, v in data.items()}),
            # ... and as Python values
            resolve_config(cls, overrides=data),
            # a TOML file holding every field
            resolve_config(cls, config_file=_toml_file(tmp_path / f"{name}.toml", data)),
            # a saved manifest.json
            config_from_dict(cls, json.loads(json.dumps(data))),
        ]
        for other in restated:
            assert other == cfg
            assert config_hash(other) == expected
            assert config_to_dict(other) == data


def test_int_and_float_spellings_hash_equal() -> None:
    cls = get_experiment("irl-pitch").config_cls
    default = resolve_config(cls)
    assert isinstance(default.thesis_crossover, int)  # 16_000 in the dataclass
    explicit = resolve_config(cls, overrides={"thesis_crossover": "16000"})
    assert isinstance(explicit.thesis_crossover, float)
    assert config_hash(explicit) == config_hash(default) == "ceeaccdb345d9bba"  # records.json
    for spelling in ("20000", "20000.0", "2e4"):
        other = resolve_config(cls, overrides={"thesis_crossover": spelling})
        assert config_hash(other) == config_hash(cls(thesis_crossover=20_000.0))
    assert config_hash(cls(thesis_crossover=20_000)) == config_hash(cls(thesis_crossover=2e4))
    assert config_to_dict(cls(thesis_crossover=20_000))["thesis_crossover"] == 20_000.0


def test_resume_accepts_an_equal_config(tmp_path: Path) -> None:
    from frugalrl.runner import run_experiment

    cls = get_experiment("irl-pitch").config_cls
    small = {
        "policies": "linear",
        "irl_budgets": "2000",
        "sample_budget": "1000",
        "early_samples": "500",
        "eval_spacing": "500",
        "n_eval_states": "5",
    }
    first = resolve_config(cls, overrides=small)
    run_experiment("irl-pitch", first, tmp_path, seeds=[0], backend="serial", progress=False)
    # `--set thesis_crossover=16000 --resume`: the default restated is the same config
    again = resolve_config(cls, overrides={**small, "thesis_crossover": "16000"})
    summary = run_experiment(
        "irl-pitch", again, tmp_path, seeds=[0], backend="serial", progress=False, resume=True
    )
    assert summary.n_computed == 0


@pytest.mark.parametrize(
    ("experiment", "overrides", "match"),
    [
        ("lqg-basics", {"n_starts": "1e9"}, "n_starts: must be <= 100_000_000 (a hard bound"),
        ("lqg-basics", {"demo_horizon": "1e8"}, "(n_starts × demo_horizon:"),
        ("lqg-basics", {"horizon": "1e8", "sample_budget": "1e10"}, "lower horizon ×"),
        ("irl-baselines", {"demo_horizon": "1e8"}, "lower n_demo_starts × demo_horizon"),
        ("irl-baselines", {"irl_n_gammas": "1e6", "irl_n_theta0": "1e6"}, "irl_n_gammas ×"),
        ("irl-sample-efficiency", {"sample_budget": "1e11"}, "(a hard bound"),
        ("irl-sample-efficiency", {"irl_n_gammas": "1e6", "irl_n_theta0": "1e6"}, "lower irl_n_"),
        ("irl-landscape", {"lstd_horizon": "1e8"}, "lower n_lstd_starts × lstd_horizon"),
        ("irl-vs-real", {"real_horizon": "1e8", "sample_budget": "1e10"}, "× real_horizon"),
        ("irl-pitch", {"eval_horizon": "1e8"}, "lower n_eval_states × eval_horizon"),
        ("irl-mountaincar", {"r0_horizon": "1e8", "sample_budget": "1e10"}, "lower trajectories"),
        ("tl-prediction", {"transition_epochs": "1e9"}, "(a hard bound"),
    ],
)
def test_allow_large_still_ends_in_a_clear_error(
    experiment: str, overrides: dict[str, str], match: str
) -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_config(get_experiment(experiment).config_cls, overrides=overrides, allow_large=True)
    assert match in str(exc.value) and "\n" not in str(exc.value)
    assert "--allow-large does not lift" in str(exc.value)


def test_allow_large_cli_refuses_a_huge_size_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from frugalrl.cli import main

    out = tmp_path / "o"
    for setting in ("n_starts=1e9", "demo_horizon=1e8"):
        argv = ["run", "lqg-basics", "--allow-large", "--set", setting, "--out", str(out)]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("frugalrl: error: ") and err.count("\n") == 1
        assert not out.exists()


def test_a_memory_error_in_a_unit_is_a_one_line_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses as dc

    import frugalrl.runner.core as core

    exp = get_experiment("selftest")

    def exhausts_memory(config: object, unit: object, ctx: object) -> object:
        raise MemoryError

    monkeypatch.setattr(
        core, "get_experiment", lambda name: dc.replace(exp, run_unit=exhausts_memory)
    )
    unit = exp.units(exp.config_cls(), [0])[0]
    with pytest.raises(ConfigError, match=r"^not enough memory for unit .* of selftest"):
        core.run_unit_by_name("selftest", config_to_dict(exp.config_cls()), unit)
