"""Gymnasium ids from configs and data never import code without ``--allow-import``."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frugalrl.cli import main
from frugalrl.envs.ids import check_env_id, make_env
from frugalrl.errors import ConfigError

MODULE = "frugalrl_untrusted_probe"


@pytest.fixture
def probe(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A module on ``sys.path`` that leaves a marker file when (and only when) it is imported."""
    marker = tmp_path / "imported"
    (tmp_path / f"{MODULE}.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop(MODULE, None)
    yield marker
    sys.modules.pop(MODULE, None)


def test_registered_ids_pass_and_make_envs() -> None:
    for env_id in ("Pendulum-v1", "MountainCarContinuous-v0", "frugalrl/ScalarLQG-v0"):
        assert check_env_id(env_id) == env_id
    env = make_env("Pendulum-v1", max_episode_steps=7)
    try:
        assert env.spec is not None and env.spec.max_episode_steps == 7
    finally:
        env.close()


def test_import_paths_and_unknown_ids_are_refused_without_importing(probe: Path) -> None:
    with pytest.raises(ConfigError, match=r"names a module to import.*--allow-import"):
        check_env_id(f"{MODULE}:Foo-v0")
    with pytest.raises(
        ConfigError, match=r"not a registered Gymnasium id \(did you mean Pendulum-v1"
    ):
        check_env_id("Pendulum-v9")
    with pytest.raises(ConfigError, match="must be a Gymnasium id"):
        check_env_id("")
    with pytest.raises(ConfigError, match="must be a Gymnasium id"):
        check_env_id(3)
    with pytest.raises(ConfigError, match="names a module"):
        make_env(f"{MODULE}:Foo-v0")
    assert not probe.exists()


def test_allow_import_lets_gymnasium_import_the_module(probe: Path) -> None:
    assert check_env_id(f"{MODULE}:Foo-v0", allow_import=True) == f"{MODULE}:Foo-v0"
    assert not probe.exists()  # the check itself imports nothing
    with pytest.raises(ConfigError, match="cannot make the Gymnasium env"):
        make_env(f"{MODULE}:Foo-v0", allow_import=True)  # imported, then no such env
    assert probe.exists()


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.text(min_size=1, max_size=20).filter(lambda s: ":" not in s),
    st.text(max_size=20),
)
def test_fuzz_any_import_path_is_refused(probe: Path, module: str, name: str) -> None:
    with pytest.raises(ConfigError):
        check_env_id(f"{module}:{name}")
    assert not probe.exists()


@pytest.mark.parametrize(
    ("experiment", "field"),
    [
        ("irl-mountaincar", "env_id"),
        ("tl-prediction", "target_env"),
        ("tl-prediction", "sources"),
        ("tl-control", "sources"),
    ],
)
def test_run_refuses_an_import_id_in_the_config_before_writing(
    experiment: str,
    field: str,
    probe: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "run"
    argv = ["run", experiment, "--quick", "--set", f"{field}={MODULE}:Foo-v0", "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "names a module to import" in err and len(err.strip().splitlines()) == 1
    assert "registered ids only" in err and "--allow-import" not in err  # run has no such flag
    assert not probe.exists()
    assert not out.exists()


def test_transfer_refuses_a_data_file_naming_an_import_id(
    probe: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from frugalrl.data import Triplets, save_npz

    rng = np.random.default_rng(0)
    tr = Triplets(rng.normal(size=(30, 2)), rng.normal(size=(30, 1)), rng.normal(size=(30, 2)))
    src, tgt = tmp_path / "src.npz", tmp_path / "tgt.npz"
    save_npz(src, tr)
    save_npz(tgt, tr, metadata={"env_id": f"{MODULE}:Foo-v0"})
    out = tmp_path / "out"
    argv = ["transfer", "--source", str(src), "--target", str(tgt), "--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "metadata env_id" in err and "--allow-import" in err
    assert not probe.exists()
    assert not out.exists()
