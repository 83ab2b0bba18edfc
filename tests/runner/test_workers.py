"""Local-pool workers (and the multiprocessing resource tracker) end with their parent, even
when the parent is killed with SIGKILL or SIGTERM and runs no clean-up code.

(A worker killed while it is still importing ends once its imports finish and its initializer
sees the parent gone; the tests kill the parent after the initializers ran.)"""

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


def _threads(pid: int) -> int:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    return next((int(x.split()[1]) for x in status.splitlines() if x.startswith("Threads:")), 0)


def _wait_for_workers(parent: int, timeout: float = 90) -> list[int]:
    """The pool workers of ``parent`` once each has run its initializer (which starts the
    parent-watch thread: 2 threads), or what is there after ``timeout``."""
    deadline = time.time() + timeout
    workers: list[int] = []
    while time.time() < deadline:
        workers = [p for p in _children(parent) if "spawn_main" in _cmdline(p)]
        if len(workers) >= 2 and all(_threads(p) >= 2 for p in workers):
            break
        time.sleep(0.1)
    return workers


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
        workers = _wait_for_workers(proc.pid)
        assert len(workers) >= 2, "the pool did not start"
        # While it runs, the folder is locked against a second run, --force or not.
        with pytest.raises(OutputError, match="in use by another frugalrl run"):
            run_experiment(
                "selftest", SelftestConfig(), out, backend="serial", force=True, progress=False
            )
        children = _children(proc.pid)  # the workers and the resource tracker
        proc.send_signal(sig)
        proc.wait(timeout=30)
        deadline = time.time() + 15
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


@pytest.mark.slow
def test_ctrl_c_stops_the_pool_at_once(tmp_path: Path) -> None:
    """SIGINT (Ctrl-C) of a local run exits within seconds (not after the queued units) and
    ends the workers."""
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
            str(tmp_path / "run"),
            "--backend",
            "local",
            "--workers",
            "2",
            "--no-progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    children: list[int] = []
    try:
        _wait_for_workers(proc.pid)
        children = _children(proc.pid)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
        assert proc.returncode == 130 and "interrupted" in err
        deadline = time.time() + 10
        while time.time() < deadline and any(_alive(p) for p in children):
            time.sleep(0.1)
        assert not [p for p in children if _alive(p)]
    finally:
        if proc.poll() is None:
            proc.kill()
        for p in children:
            if _alive(p):
                os.kill(p, signal.SIGKILL)
