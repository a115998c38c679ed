"""A whole training run (``vreact train forecaster`` / ``train modelfree``) on a backend:
``process`` runs it here; ``ray`` runs it as one Ray task (a :class:`vreact.jobs.graph.Step`)
on the cluster, asking for a CPU per torch thread and per process the run starts, and one
GPU under ``--device cuda``.

The task trains exactly as this process would: in this process's working directory (so
relative paths mean the same; on a cluster of several machines the run directory and the
data must be on a file system every node mounts at the same path) and on this process's
torch thread count (``OMP_NUM_THREADS`` sets it), since the weights depend on it: the same
seed and thread count give the same weights on both backends. The trainer's own checkpoint
and resume logic is unchanged; its warnings and its progress bar (a line every
:data:`BAR_EVERY_S`: Ray forwards a task's output line by line) come back to this
terminal, and the caller prints the returned summary.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import time
from collections.abc import Callable
from typing import Any

from vreact.jobs import check_backend

BAR_EVERY_S = 5.0  # s between the progress lines of a training on Ray


class _BarLines(io.TextIOBase):
    """The task's stderr: tqdm's carriage-return redraws become a line at most every
    :data:`BAR_EVERY_S` (and the bar's last state when it closes); the rest passes."""

    def __init__(self, stream) -> None:
        self.stream, self.bar, self.last = stream, "", 0.0

    def write(self, s: str) -> int:
        if "\r" not in s and not (self.bar and s == "\n"):
            return self.stream.write(s)
        self.bar = s.rsplit("\r", 1)[-1].rstrip() or self.bar
        if s == "\n" or time.monotonic() - self.last >= BAR_EVERY_S:
            self.stream.write(self.bar + "\n")
            self.stream.flush()
            self.bar, self.last = "", time.monotonic()
        return len(s)

    def flush(self) -> None:
        self.stream.flush()


def _pinned(fn: Callable, args: tuple, threads: int, cwd: str) -> Any:
    """The task's body: the caller's working directory and torch thread count."""
    import torch

    if not os.path.isdir(cwd):
        raise FileNotFoundError(
            f"{cwd} (the working directory of `vreact train`) does not exist on this Ray "
            "node: run it from a directory every node mounts, with --out there"
        )
    before = os.getcwd()
    os.chdir(cwd)
    torch.set_num_threads(threads)
    try:
        with contextlib.redirect_stderr(_BarLines(sys.stderr)):
            return fn(*args)
    finally:
        os.chdir(before)


def run_training(
    fn: Callable,
    args: tuple,
    backend: str = "process",
    ray_address: str | None = None,
    procs: int = 0,
    device: str | None = None,
) -> Any:
    """``fn(*args)`` here, or as one Ray task asking for a CPU per torch thread and per
    process it starts (``procs``: DataLoader workers, env processes), capped at the largest
    node's, and 1 GPU when ``device`` is cuda (``auto`` asks for none). An unknown
    backend, a missing Ray or an unreachable cluster is refused before ``fn`` writes
    anything."""
    check_backend(backend, ray_address, connect=True)
    if backend == "process":
        return fn(*args)
    import torch

    from vreact.jobs.graph import Step, run_steps

    threads = torch.get_num_threads()
    gpus = 1.0 if str(device or "").startswith("cuda") else 0.0
    step = Step("train", _pinned, (fn, args, threads, os.getcwd()), (), threads + procs, gpus)
    return run_steps([step], backend, ray_address)["train"]
