"""Local-pool workers (and the multiprocessing resource tracker) end with their parent, even
when the parent is killed with SIGKILL or SIGTERM and runs no clean-up code."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from frugalrl.errors import OutputError
from frugalrl.experiments.selftest import SelftestConfig
from frugalrl.runner import run_experiment

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")  # a zombie has ended


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _kill_run_and_check_workers(tmp_path: Path, sig: int) -> None:
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "frugalrl.cli",
            "run",
            "selftest",
            "--set",
            "sleep=60",
            "--out",
            str(out),
            "--backend",
            "local",
            "--workers",
            "2",
            "--no-progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    children: list[int] = []
    try:
        deadline = time.time() + 90
        workers: list[int] = []
        while time.time() < deadline:
            workers = [p for p in _children(proc.pid) if "spawn_main" in _cmdline(p)]
            if len(workers) >= 2:
                break
            time.sleep(0.1)
        assert len(workers) >= 2, "the pool did not start"
        # While it runs, the folder is locked against a second run, --force or not.
        with pytest.raises(OutputError, match="in use by another frugalrl run"):
            run_experiment(
                "selftest", SelftestConfig(), out, backend="serial", force=True, progress=False
            )
        children = _children(proc.pid)  # the workers and the resource tracker
        proc.send_signal(sig)
        proc.wait(timeout=30)
        deadline = time.time() + 10
        while time.time() < deadline and any(_alive(p) for p in children):
            time.sleep(0.1)
        left = {p: _cmdline(p) for p in children if _alive(p)}
        assert not left, f"still alive after the parent died: {left}"
    finally:
        if proc.poll() is None:
            proc.kill()
        for p in children:  # never leave a failed test's processes behind
            if _alive(p):
                os.kill(p, signal.SIGKILL)


def test_sigkill_of_the_parent_ends_the_workers(tmp_path: Path) -> None:
    _kill_run_and_check_workers(tmp_path, signal.SIGKILL)


@pytest.mark.slow
def test_sigterm_of_the_parent_ends_the_workers(tmp_path: Path) -> None:
    _kill_run_and_check_workers(tmp_path, signal.SIGTERM)
