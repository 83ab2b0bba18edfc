"""frugalrl._io.read_bounded and the loaders built on it (issue 19, "unbounded reads").

A path that is not a regular file (a symlink to ``/dev/zero``, a FIFO, a folder) is refused
before a byte is read, a file over the limit is refused by its size, and every failure is a
one-line DataFormatError. The loaders of saved artefacts (model bundles, IRL results, DDPG
policies, JSON files) are checked in a child process with a memory cap and a timeout, so that
a loader reading ``/dev/zero`` to the end fails the test instead of exhausting the machine.
"""

from __future__ import annotations

import io
import json
import os
import resource
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from frugalrl import _io
from frugalrl._io import read_bounded, read_json
from frugalrl.errors import DataFormatError

pytestmark = pytest.mark.skipif(
    not (Path("/dev/zero").exists() and hasattr(os, "mkfifo")), reason="needs /dev/zero, FIFOs"
)


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert text.strip() and "\n" not in text, text
    return text


def test_reads_a_regular_file_and_follows_symlinks_to_one(tmp_path: Path) -> None:
    (tmp_path / "f").write_bytes(b"abc")
    (tmp_path / "link").symlink_to(tmp_path / "f")
    assert read_bounded(tmp_path / "f", max_bytes=3) == b"abc"
    assert read_bounded(tmp_path / "link", max_bytes=3) == b"abc"
    (tmp_path / "empty").write_bytes(b"")
    assert read_bounded(tmp_path / "empty", max_bytes=0) == b""


@pytest.mark.parametrize("kind", ["dev_zero", "fifo", "folder"])
def test_non_regular_files_are_refused_before_reading(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "x"
    if kind == "dev_zero":
        path.symlink_to("/dev/zero")
        word = "character device"
    elif kind == "fifo":
        os.mkfifo(path)  # opening it for reading would block: it must not be opened at all
        word = "FIFO"
    else:
        path.mkdir()
        word = "folder"
    with pytest.raises(DataFormatError, match=word) as info:
        read_bounded(path, max_bytes=10**12, what="weights file")
    assert _one_line(info.value).startswith(f"weights file {path} cannot be read: it is")
    with pytest.raises(DataFormatError, match=word):
        read_json(path, what="manifest")


def test_files_over_the_limit_are_refused_by_their_size(tmp_path: Path) -> None:
    path = tmp_path / "big"
    path.write_bytes(b"x" * 1001)
    assert read_bounded(path, max_bytes=1001) == b"x" * 1001
    with pytest.raises(DataFormatError, match="1001 bytes, more than the 1000 bytes limit"):
        read_bounded(path, max_bytes=1000)
    path.write_text(json.dumps({"a": "x" * 100}))
    with pytest.raises(DataFormatError, match="cannot be read as JSON: it is 109 bytes"):
        read_json(path, max_bytes=100)


def test_a_file_growing_while_read_is_cut_at_the_limit() -> None:
    """_read_at_most never returns more than the limit, whatever the size hint said."""
    fh = io.BytesIO(b"y" * (5 * 2**20))
    out = _io._read_at_most(fh, 2**20 + 7, 10)
    assert len(out) == 2**20 + 7
    assert _io._read_at_most(io.BytesIO(b"ab"), 10, 3) == b"ab"


def test_missing_and_unreadable_files_are_one_line_errors(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="No such file") as info:
        read_bounded(tmp_path / "missing", max_bytes=10, what="bundle metadata")
    _one_line(info.value)
    if os.geteuid() != 0:  # root reads anything
        locked = tmp_path / "locked"
        locked.write_bytes(b"x")
        locked.chmod(0)
        with pytest.raises(DataFormatError, match="Permission denied"):
            read_bounded(locked, max_bytes=10)
    with pytest.raises(ValueError, match="max_bytes"):
        read_bounded(tmp_path / "missing", max_bytes=-1)


# -- every loader, against /dev/zero and FIFOs, in a capped child process --------------------------


def _artefacts(root: Path) -> None:
    """Valid saved artefacts, whose data files the child replaces by /dev/zero or a FIFO."""
    import torch

    from frugalrl.data.types import Triplets
    from frugalrl.irl.result import FORMAT_NAME, FORMAT_VERSION
    from frugalrl.models import (
        PredictorSpec,
        TransitionModel,
        TripletDims,
        fit_predictor,
        save_predictor,
    )
    from frugalrl.transfer import save_mapping, save_transition_model
    from frugalrl.transfer.mapping import Mapping
    from frugalrl.transfer.models import TripletAutoencoder

    rng = np.random.default_rng(0)
    s = rng.uniform(-1, 1, (50, 2))
    a = rng.uniform(-1, 1, (50, 1))
    save_predictor(
        root / "predictor", fit_predictor(PredictorSpec("linear"), Triplets(s, a, s), seed=0)
    )
    save_transition_model(root / "transition", TransitionModel(2, 1))
    auto = TripletAutoencoder(TripletDims(3, 1), TripletDims(2, 1), generator=torch.Generator())
    save_mapping(root / "mapping", Mapping(auto))
    keys = ("theta", "gamma", "eta", "value", "multiplier", "inner_status", "converged")
    keys += ("stop_reason", "n_iterations", "settings", "reward_features", "validation")
    meta = dict.fromkeys(keys, None)
    meta.update(format=FORMAT_NAME, version=FORMAT_VERSION, npz_sha256="0" * 64)
    (root / "irl.json").write_text(json.dumps(meta))


_CHILD = textwrap.dedent(
    """
    import os, shutil, sys, time
    from pathlib import Path
    from frugalrl._io import read_json
    from frugalrl.errors import DataFormatError
    from frugalrl.irl import IRLResult
    from frugalrl.rl.ddpg import load_ddpg_policy
    from frugalrl.transfer import load_mapping, load_transition_model
    from frugalrl.models import ModelEnv, ModelVecEnv, load_predictor

    root = Path(sys.argv[1])

    def replace(path, how):
        if path.is_dir():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()
        if how == "zero":
            path.symlink_to("/dev/zero")
        else:
            os.mkfifo(path)

    cases = []
    for how in ("zero", "fifo"):
        for name, fn in (
            ("predictor", load_predictor),
            ("transition", load_transition_model),
            ("mapping", load_mapping),
            ("predictor", ModelEnv.load),
            ("predictor", ModelVecEnv.load),
        ):
            for part in ("weights.pt", "meta.json"):
                cases.append((f"{fn.__qualname__}/{part}/{how}", root / name, part, how, fn))
        cases.append((f"IRLResult.load/npz/{how}", root / "irl", "irl.npz", how, IRLResult.load))
        cases.append((f"IRLResult.load/json/{how}", root / "irl", "irl.json", how, IRLResult.load))
        cases.append((f"load_ddpg_policy/{how}", root / "policy.pt", None, how, load_ddpg_policy))
        cases.append((f"read_json/{how}", root / "doc.json", None, how, read_json))
    for label, target, part, how, fn in cases:
        work = root / "work" / label.replace("/", "_")
        if target.is_dir():
            shutil.copytree(target, work)
            replace(work / part, how)
            arg = work
        elif part is not None:  # the IRL pair: prefix of two files
            work.mkdir(parents=True)
            for f in target.parent.glob(target.name + ".*"):
                shutil.copy(f, work / f.name)
            replace(work / part, how)
            arg = work / target.name
        else:
            work.mkdir(parents=True)
            arg = work / target.name
            replace(arg, how)
        start = time.monotonic()
        try:
            fn(arg)
            print(f"{label}\\tLOADED")
        except DataFormatError as exc:
            took = time.monotonic() - start
            print(f"{label}\\t{took:.3f}\\t{exc}")
    """
)


def test_every_loader_refuses_dev_zero_and_fifos_without_reading(tmp_path: Path) -> None:
    """Before issue 19, ``load_predictor`` on a bundle whose weights.pt is a symlink to
    /dev/zero read until memory ran out (18.8 GB), and a FIFO blocked forever. Each loader must
    now refuse such a file at once with a one-line DataFormatError naming what it is."""
    _artefacts(tmp_path)
    limit = 3 * 2**30  # the imports need < 1 GiB of address space; /dev/zero would need all

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=cap,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    lines = [ln.split("\t") for ln in proc.stdout.splitlines() if "\t" in ln]
    assert len(lines) == 2 * (5 * 2 + 4)
    for label, *rest in lines:
        assert rest[0] != "LOADED", label
        took, message = float(rest[0]), rest[1]
        kind = "character device" if label.endswith("zero") else "FIFO"
        assert kind in message and "not a regular file" in message, (label, message)
        assert took < 5.0, (label, took)
