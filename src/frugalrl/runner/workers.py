"""Pool workers that end with their parent.

A ``ProcessPoolExecutor`` worker outlives a parent killed by ``SIGKILL`` or ``SIGTERM`` (no Python
code runs in the parent then), and keeps the multiprocessing resource tracker alive with it. Each
worker of the local backend therefore runs :func:`init_worker` first:

- on Linux it asks the kernel to send it ``SIGKILL`` when its parent dies
  (``prctl(PR_SET_PDEATHSIG)``, through ``ctypes``), then checks that the parent is still the one
  that started it (the parent may have died before the request was made);
- everywhere, a daemon thread polls the parent's pid once a second and ends the worker when it
  changed (the fallback where ``prctl`` is not available).

Once the workers are gone, the resource tracker sees its pipe close and exits by itself.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

__all__ = ["init_worker", "set_parent_death_signal"]

_PR_SET_PDEATHSIG = 1


def set_parent_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask Linux to send ``sig`` to this process when its parent ends; returns whether it could
    (False on other systems)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        return int(libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int, interval: float) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)
        time.sleep(interval)


def init_worker(parent_pid: int, threads: int = 1, interval: float = 1.0) -> None:
    """Initializer of a local-backend worker: end with the process ``parent_pid`` that started
    it, and use ``threads`` torch/OpenMP threads."""
    set_parent_death_signal()
    if os.getppid() != parent_pid:  # the parent died before the death signal was armed
        os._exit(1)
    threading.Thread(
        target=_watch_parent, args=(parent_pid, interval), name="frugalrl-parent-watch", daemon=True
    ).start()
    os.environ["OMP_NUM_THREADS"] = str(threads)
