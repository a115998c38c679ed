"""Small helpers of the job engine and its jobs: a parent-death watchdog, progress bars,
JSON helpers, input checks, a one-thread torch block and a non-blocking file lock."""

from __future__ import annotations

import contextlib
import json
import math
import os
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from vreact.errors import UsageError

RESUME = "the finished work is kept: rerun the same command to resume"


class JobError(UsageError):
    """A job stopped for a reason outside its code (a worker killed, a cluster lost or
    unreachable). The message says what is kept and how to go on; the CLI prints it on one
    line and exits non-zero."""


def watch_parent(parent_pid: int, period: float, lock: threading.Lock | None = None) -> None:
    """Start a daemon thread that exits this (worker) process when its parent dies (e.g.
    ``kill -9``), which a pool cannot notice; with ``lock``, only once no write holding it
    is in progress."""

    def watch() -> None:
        while True:
            time.sleep(period)
            if os.getppid() != parent_pid:
                if lock is not None:
                    lock.acquire()  # wait for a write in progress to finish (never released)
                os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def take(it: Iterator, n: int) -> list:
    """Up to ``n`` next items of ``it``."""
    out = []
    for _ in range(n):
        try:
            out.append(next(it))
        except StopIteration:
            break
    return out


def jsonable(x: Any) -> Any:
    """Plain JSON types: numpy scalars and arrays unpacked, tuples as lists, NaN/inf -> None."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        return jsonable(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def write_json(path: Path, obj: Any) -> None:
    """Write atomically (temporary file, then rename)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=2) + "\n")
    os.replace(tmp, path)


def check_int(name: str, value: Any, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < lo:
        raise ValueError(f"{name} must be an integer >= {lo}, got {value!r}")
    return int(value)


@contextlib.contextmanager
def one_torch_thread():
    """Torch on one thread inside the block (the caller's setting is restored after): a
    multi-threaded sum adds in an order that depends on the thread count, so an episode or
    a training step would differ in the last bits, and then in outcome, between machines,
    ``OMP_NUM_THREADS`` settings, and in-process vs worker runs (workers use one thread)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


@contextlib.contextmanager
def progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit="ep", disable=not enabled or total == 0)
    try:
        yield bar
    finally:
        bar.close()


@contextlib.contextmanager
def exclusive_lock(path: Path, busy: str, mode: str = "a+b"):
    """``path`` opened with ``mode`` under an exclusive, non-blocking lock where the OS has
    one (POSIX ``flock``); another holder gives ``ValueError(busy)``. Yields the file."""
    with open(path, mode) as f:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            fcntl = None
        if fcntl is not None:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError as e:
                raise ValueError(busy) from e
        yield f


def read_json_dict(path: Path) -> dict | None:
    """The JSON object in ``path``, or None when it is missing, unreadable or not an object."""
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None
