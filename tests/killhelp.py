"""Run a ``vreact`` command in a subprocess and SIGKILL it at random points (kill tests)."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")
ENV = {**os.environ, "PYTHONPATH": SRC, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"}


def _mtime(path: Path) -> int:
    try:
        return path.stat().st_mtime_ns
    except FileNotFoundError:
        return 0


def run_to_end(argv: list[str]) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "vreact.cli", *argv],
        env=ENV,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr[-3000:]


def run_with_kills(argv: list[str], out: Path, watch: str, kills: int, seed: int) -> int:
    """Run ``vreact argv`` to the end, SIGKILLing it (its whole process group) ``kills``
    times: each time after it has committed a checkpoint (``watch`` changed) plus a random
    delay, so the kills land at random points of a step or of a checkpoint write. Returns
    the number of kills that hit a running process."""
    rng = random.Random(seed)
    done = 0
    for attempt in range(kills + 1):
        p = subprocess.Popen(
            [sys.executable, "-m", "vreact.cli", *argv],
            env=ENV,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        if attempt < kills:
            before, t0 = _mtime(out / watch), time.time()
            while p.poll() is None and _mtime(out / watch) == before and time.time() - t0 < 300:
                time.sleep(0.01)
            # skip 0-2 more commits, then kill somewhere in the next step
            for _ in range(rng.randint(0, 2)):
                before = _mtime(out / watch)
                while p.poll() is None and _mtime(out / watch) == before:
                    time.sleep(0.01)
            time.sleep(rng.uniform(0.0, 0.3))
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
                done += 1
                continue
        _, err = p.communicate(timeout=600)
        assert p.returncode == 0, err.decode()[-3000:]
        break
    return done
