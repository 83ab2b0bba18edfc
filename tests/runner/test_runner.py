"""The runner: backends agree, storage is crash-safe, resume recomputes nothing it has."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from frugalrl.errors import ConfigError, OutputError
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.selftest import SelftestConfig
from frugalrl.runner import UnitFileWarning, run_experiment


def _draws(out: Path) -> dict[str, list[float]]:
    data = json.loads((out / "results.json").read_text())
    return data["results"]["unit_means"]


def test_serial_and_local_pool_give_identical_results(tmp_path: Path) -> None:
    cfg = SelftestConfig()
    a = run_experiment("selftest", cfg, tmp_path / "a", backend="serial", progress=False)
    b = run_experiment("selftest", cfg, tmp_path / "b", backend="local", workers=2, progress=False)
    assert a.n_units == b.n_units == 6
    assert _draws(tmp_path / "a") == _draws(tmp_path / "b")
    for name in ("results.json", "summary.md", "units.csv", "manifest.json"):
        assert (tmp_path / "a" / name).exists()


def test_different_seeds_give_different_results(tmp_path: Path) -> None:
    cfg = SelftestConfig(n_settings=1)
    run_experiment("selftest", cfg, tmp_path / "a", seeds=[0], backend="serial", progress=False)
    run_experiment("selftest", cfg, tmp_path / "b", seeds=[1], backend="serial", progress=False)
    assert list(_draws(tmp_path / "a").values()) != list(_draws(tmp_path / "b").values())


def test_existing_run_is_refused_without_resume_or_force(tmp_path: Path) -> None:
    cfg = SelftestConfig()
    run_experiment("selftest", cfg, tmp_path, backend="serial", progress=False)
    with pytest.raises(ConfigError, match="--resume"):
        run_experiment("selftest", cfg, tmp_path, backend="serial", progress=False)
    with pytest.raises(ConfigError, match="another config"):
        run_experiment(
            "selftest", SelftestConfig(n_draws=9), tmp_path, backend="serial", progress=False
        )
    again = run_experiment("selftest", cfg, tmp_path, backend="serial", resume=True, progress=False)
    assert again.n_computed == 0
    forced = run_experiment(
        "selftest",
        SelftestConfig(n_draws=9),
        tmp_path,
        backend="serial",
        force=True,
        progress=False,
    )
    assert forced.n_computed == forced.n_units


def test_corrupt_unit_is_recomputed_with_a_warning(tmp_path: Path) -> None:
    cfg = SelftestConfig()
    run_experiment("selftest", cfg, tmp_path, backend="serial", progress=False)
    before = _draws(tmp_path)
    victim = sorted((tmp_path / "units").glob("*.npz"))[0]
    victim.write_bytes(b"garbage")
    with pytest.warns(UnitFileWarning, match="corrupt"):
        again = run_experiment(
            "selftest", cfg, tmp_path, backend="serial", resume=True, progress=False
        )
    assert again.n_computed == 1
    assert _draws(tmp_path) == before


def test_killed_run_resumes_to_the_uninterrupted_result(tmp_path: Path) -> None:
    """SIGKILL a run midway, resume it, and compare with a run that was never interrupted."""
    ref = tmp_path / "ref"
    cfg = SelftestConfig(sleep=0.3)
    run_experiment("selftest", cfg, ref, backend="serial", progress=False)
    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "frugalrl.cli",
        "run",
        "selftest",
        "--set",
        "sleep=0.3",
        "--out",
        str(out),
        "--backend",
        "serial",
        "--no-progress",
    ]
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    deadline = time.time() + 60
    while time.time() < deadline and len(list((out / "units").glob("*.json"))) < 2:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    finished = len(list((out / "units").glob("*.json")))
    assert 2 <= finished < 6, "the run should have been killed midway"
    assert not (out / "results.json").exists()
    resumed = run_experiment("selftest", cfg, out, backend="serial", resume=True, progress=False)
    assert resumed.n_computed == 6 - finished
    assert _draws(out) == _draws(ref)


def test_bad_runner_arguments(tmp_path: Path) -> None:
    cfg = SelftestConfig()
    with pytest.raises(ConfigError, match="backend"):
        run_experiment("selftest", cfg, tmp_path, backend="gpu", progress=False)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="workers"):
        run_experiment("selftest", cfg, tmp_path, workers=0, progress=False)
    with pytest.raises(ConfigError, match="unknown experiment"):
        get_experiment("no-such-experiment")
    with pytest.raises(ConfigError, match="takes a SelftestConfig"):
        run_experiment("selftest", object(), tmp_path, progress=False)


def test_unwritable_output_folder_is_refused(tmp_path: Path) -> None:
    # A path below a regular file cannot be created, even by root.
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match=r"cannot write .*Not a directory"):
        run_experiment("selftest", SelftestConfig(), blocker / "out", progress=False)


def test_quick_preset_resolves() -> None:
    exp = get_experiment("selftest")
    cfg = resolve_config(exp.config_cls, preset=exp.quick)
    assert cfg.n_draws == 3
    assert np.isfinite(cfg.sleep)


def test_ray_backend_matches_serial(tmp_path: Path) -> None:
    try:
        import ray
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail("CI installs the ray extra; it must be importable")
        pytest.skip("ray is not installed")
    cfg = SelftestConfig()
    run_experiment("selftest", cfg, tmp_path / "serial", backend="serial", progress=False)
    try:
        run_experiment("selftest", cfg, tmp_path / "ray", backend="ray", workers=2, progress=False)
    finally:
        ray.shutdown()
    assert _draws(tmp_path / "serial") == _draws(tmp_path / "ray")


def test_unreachable_ray_address_is_a_clear_error(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    with pytest.raises(ConfigError, match="cannot connect to Ray"):
        run_experiment(
            "selftest",
            SelftestConfig(),
            tmp_path,
            backend="ray",
            ray_address="127.0.0.1:1",
            progress=False,
        )
