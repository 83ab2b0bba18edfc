"""A tampered run folder is never used on --resume (issue 19): a manifest whose config was edited
(its hash kept), a manifest version frugalrl does not know, a unit file edited on disk. And the
refusal of a changed config or experiment says what differs."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from frugalrl.cli import main
from frugalrl.errors import ConfigError, DataFormatError
from frugalrl.experiments import get_experiment, list_experiments, resolve_config
from frugalrl.experiments.config import config_hash, config_to_dict
from frugalrl.experiments.selftest import SelftestConfig
from frugalrl.runner import UnitFileWarning, run_experiment


def _run(out: Path, config: SelftestConfig | None = None, **kw: Any) -> Any:
    return run_experiment(
        "selftest", config or SelftestConfig(), out, backend="serial", progress=False, **kw
    )


def _means(out: Path) -> dict[str, float]:
    means: dict[str, float] = json.loads((out / "results.json").read_text())["results"][
        "unit_means"
    ]
    return means


def _edit_manifest(out: Path, **changes: Any) -> None:
    path = out / "manifest.json"
    doc = json.loads(path.read_text())
    for key, value in changes.items():
        if key == "config":
            doc["config"].update(value)
        else:
            doc[key] = value
    path.write_text(json.dumps(doc, indent=2))


def test_the_stored_hash_is_the_config_hash_of_every_experiment() -> None:
    """The hash recomputed from a stored config equals the one the run stored."""
    from frugalrl.runner.store import config_dict_hash

    for exp in list_experiments():
        for preset in (None, exp.quick):
            config: Any = resolve_config(exp.config_cls, preset=preset)
            stored = json.loads(json.dumps(config_to_dict(config)))  # as read from the manifest
            assert config_dict_hash(stored) == config_hash(config), exp.name


def test_an_edited_manifest_config_with_its_old_hash_is_refused(tmp_path: Path) -> None:
    _run(tmp_path)
    _edit_manifest(tmp_path, config={"n_draws": 9})
    for config in (SelftestConfig(), SelftestConfig(n_draws=9)):
        with pytest.raises(DataFormatError, match=r"manifest\.json was edited: its config hashes"):
            _run(tmp_path, config, resume=True)
    assert _run(tmp_path, force=True).n_computed == 6  # --force starts again


def test_a_manifest_of_an_unknown_version_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _run(tmp_path)
    before = (tmp_path / "manifest.json").read_text()
    for version in (99, "1", True, None):
        _edit_manifest(tmp_path, manifest_version=version)
        with pytest.raises(DataFormatError, match=r"manifest version .* does not know"):
            _run(tmp_path, resume=True)
    argv = ["run", "selftest", "--out", str(tmp_path), "--backend", "serial", "--no-progress"]
    assert main([*argv, "--resume"]) == 2
    err = capsys.readouterr().err
    assert "manifest version None" in err and err.count("\n") == 1
    (tmp_path / "manifest.json").write_text(before)
    assert _run(tmp_path, resume=True).n_computed == 0


def _unit_json(out: Path) -> Path:
    return sorted((out / "units").glob("*.json"))[0]


def test_units_store_sha256_digests_of_their_files(tmp_path: Path) -> None:
    _run(tmp_path)
    doc = json.loads(_unit_json(tmp_path).read_text())
    digests = doc["meta"]["sha256"]
    assert set(digests) == {"npz", "result"}
    assert all(re.fullmatch(r"[0-9a-f]{64}", d) for d in digests.values())
    assert doc["meta"]["seed"] in (0, 1, 2)  # the other metadata is kept


def test_a_unit_result_edited_on_disk_is_recomputed_with_a_warning(tmp_path: Path) -> None:
    _run(tmp_path)
    before = _means(tmp_path)
    victim = _unit_json(tmp_path)
    doc = json.loads(victim.read_text())
    doc["result"]["int_seed"] = 126  # a plausible value, like an error changed to 1.26e+02
    victim.write_text(json.dumps(doc, indent=2))
    with pytest.warns(UnitFileWarning, match="does not match the sha256 stored"):
        again = _run(tmp_path, resume=True)
    assert again.n_computed == 1
    assert _means(tmp_path) == before
    assert json.loads(victim.read_text())["result"]["int_seed"] != 126


def test_unit_arrays_edited_on_disk_are_recomputed_with_a_warning(tmp_path: Path) -> None:
    _run(tmp_path)
    before = _means(tmp_path)
    victim = sorted((tmp_path / "units").glob("*.npz"))[0]
    with np.load(victim) as npz:
        draws = np.array(npz["draws"])
    buf = io.BytesIO()
    np.savez_compressed(buf, draws=draws + 1.0)  # a valid file with other numbers
    victim.write_bytes(buf.getvalue())
    with pytest.warns(UnitFileWarning, match=r"\.npz does not match the sha256 stored"):
        again = _run(tmp_path, resume=True)
    assert again.n_computed == 1
    assert _means(tmp_path) == before


def test_a_unit_without_digests_or_of_another_key_is_recomputed(tmp_path: Path) -> None:
    _run(tmp_path)
    first, second = sorted((tmp_path / "units").glob("*.json"))[:2]
    doc = json.loads(first.read_text())
    del doc["meta"]["sha256"]
    first.write_text(json.dumps(doc))
    second.write_text(json.dumps({**json.loads(second.read_text()), "key": "setting=9/seed=9"}))
    with pytest.warns(UnitFileWarning) as record:
        again = _run(tmp_path, resume=True)
    assert again.n_computed == 2
    messages = " ".join(str(w.message) for w in record)
    assert "no sha256 digests" in messages and "names unit 'setting=9/seed=9'" in messages


def test_a_changed_config_names_both_hashes_and_the_fields(tmp_path: Path) -> None:
    _run(tmp_path)
    old, new = config_hash(SelftestConfig()), config_hash(SelftestConfig(n_draws=9, sleep=0.5))
    with pytest.raises(ConfigError) as info:
        _run(tmp_path, SelftestConfig(n_draws=9, sleep=0.5), resume=True)
    text = str(info.value)
    assert f"stored hash {old}" in text and f"this run's {new}" in text and old != new
    assert "n_draws 5 -> 9" in text and "sleep 0.0 -> 0.5" in text
    assert "n_settings" not in text  # only what differs


def test_another_experiment_is_named_not_two_equal_hashes(tmp_path: Path) -> None:
    """A manifest naming another experiment with this config used to print 'hash X != X'."""
    _run(tmp_path)
    _edit_manifest(tmp_path, experiment="lqg-basics")
    with pytest.raises(ConfigError) as info:
        _run(tmp_path, resume=True)
    text = str(info.value)
    assert "holds a run of experiment 'lqg-basics', not 'selftest'" in text
    hashes = re.findall(r"[0-9a-f]{16}", text)
    assert len(hashes) != 2 or hashes[0] != hashes[1]
    # A real run of another experiment into the folder gets the same message.
    _edit_manifest(tmp_path, experiment="selftest")
    exp = get_experiment("lqg-basics")
    with pytest.raises(ConfigError, match="experiment 'selftest', not 'lqg-basics'"):
        run_experiment(
            "lqg-basics",
            resolve_config(exp.config_cls, preset=exp.quick),
            tmp_path,
            backend="serial",
            progress=False,
            resume=True,
        )
