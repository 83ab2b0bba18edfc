"""``frugalrl irl`` config (issue 19): TOML values are typed strictly, and grid sizes lifted by
``--allow-large`` still end in a one-line error (a hard bound, the grid's memory against this
machine's, a MemoryError turned into a ConfigError) instead of a traceback."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import pytest

from frugalrl.errors import ConfigError
from frugalrl.irl.entry import add_arguments, load_config, main, run_config, write_scalar_lqg_demo

MINIMAL = """
[data]
path = "demo.npz"

[reward_features]
name = "lqg_reward"
A = 1.0
B = 1.0
Q = 1.0
R = 1.0

[solver]
n_gammas = 20
n_thetas = 11
"""


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    write_scalar_lqg_demo(tmp_path / "demo.npz")
    return tmp_path


def _config(workdir: Path, solver: str = "", irl: str = "") -> Path:
    text = MINIMAL.replace("n_gammas = 20\nn_thetas = 11\n", solver or "n_gammas = 20\n")
    path = workdir / "irl.toml"
    path.write_text(text + (f"\n[irl]\n{irl}\n" if irl else ""), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("solver", "irl", "match"),
    [
        ('n_gammas = "40"\n', "", r"^\[solver\] n_gammas: must be an integer, not the string '40'"),
        (
            'nonsmooth = "yes"\n',
            "",
            r"^\[solver\] nonsmooth: must be true or false, not the string",
        ),
        ("nonsmooth = 1\n", "", r"^\[solver\] nonsmooth: must be true or false, not 1"),
        ('start_theta = ["0.5", 0.5]\n', "", r"start_theta\[0\]: must be a number, not the string"),
        ("", 'c1 = "0.01"', r"^\[irl\] c1: must be a number, not the string '0.01'"),
        ("", 'N = "200"', r"^\[irl\] N: must be an integer, not the string '200'"),
    ],
)
def test_toml_values_are_typed_strictly(workdir: Path, solver: str, irl: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as exc:
        load_config(_config(workdir, solver, irl))
    assert "\n" not in str(exc.value)


def test_typed_values_that_fit_are_accepted(workdir: Path) -> None:
    cfg = load_config(_config(workdir, "n_gammas = 20\nstep_theta = 2\n", 'M = "inf"\nc1 = 1'))
    assert cfg.solver["step_theta"] == 2.0 and cfg.irl["M"] == float("inf")
    assert cfg.irl["c1"] == 1.0


@pytest.mark.parametrize(
    ("solver", "match"),
    [
        ("n_gammas = 1e9\n", r"\[solver\] n_gammas: must be <= 1_000_000 \(a hard bound"),
        ("n_thetas = 1e9\n", r"\[solver\] n_thetas: must be <= 1_000_000 \(a hard bound"),
        ("n_starts = 1e9\n", r"\[solver\] n_starts: must be <= 100_000_000 \(a hard bound"),
        ("lattice_resolution = 1e6\n", r"lattice_resolution: must be <= 10_000 \(a hard bound"),
    ],
)
def test_allow_large_grids_end_in_a_clear_error(workdir: Path, solver: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match) as exc:
        load_config(_config(workdir, solver), allow_large=True)
    assert "\n" not in str(exc.value) and "--allow-large does not lift" in str(exc.value)


def test_a_grid_larger_than_memory_is_refused_before_it_is_allocated(workdir: Path) -> None:
    # Each axis is within its hard bound; the 10¹² grid points are not. Before the data are
    # read the number of θ is not known (two reward features: n_thetas; more: the lattice), so
    # run_config checks the grid of the problem before allocating it.
    cfg = load_config(
        _config(workdir, "n_gammas = 1_000_000\nn_thetas = 1_000_000\n"), allow_large=True
    )
    with pytest.raises(ConfigError, match=r"\[solver\] n_gammas × n_thetas: .* GiB\), more than"):
        run_config(cfg)
    lattice = "n_gammas = 1_000_000\nn_thetas = 1_000_000\nlattice_resolution = 10_000\n"
    with pytest.raises(ConfigError, match="does not lift"):
        load_config(_config(workdir, lattice), allow_large=True)


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return parser.parse_args(list(argv))


def test_cli_refuses_a_huge_grid_on_one_line(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from frugalrl.cli import main as cli_main

    out = workdir / "out"
    config = _config(workdir, "n_gammas = 1e9\n")
    code = cli_main(["irl", "--config", str(config), "--out", str(out), "--allow-large"])
    err = capsys.readouterr().err
    assert (
        code == 2 and err.startswith("frugalrl: error: [solver] n_gammas") and err.count("\n") == 1
    )
    assert not out.exists()
    with pytest.raises(ConfigError):
        main(_args("--config", str(config), "--out", str(out), "--allow-large"))


def test_a_memory_error_in_the_grid_is_a_one_line_error(
    workdir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import frugalrl.irl.entry as entry

    def exhausts_memory(*args: Any, **kwargs: Any) -> Any:
        raise MemoryError  # numpy's _ArrayMemoryError is a MemoryError

    monkeypatch.setattr(entry, "potential_grid", exhausts_memory)
    cfg = load_config(_config(workdir))
    with pytest.raises(
        ConfigError, match=r"^not enough memory for the potential grid of \[solver\]"
    ):
        run_config(cfg)
