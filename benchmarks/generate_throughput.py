"""Dataset generation throughput: episodes per minute and MB per episode with 1 and 2
workers, at the default image size (64 px), mixed policy, train split.

Usage: python benchmarks/generate_throughput.py [--episodes N] [--workers 1,2] [--size 64]
Each configuration records N fresh episodes into a temporary directory. Reported: the
wall time (starting the workers included: spawn, imports, env; the throw table, built once
before, is not), the startup (until the first episode is written), episodes/min over the
whole run and in the steady state (first to last episode written), and MB per episode
(shard bytes / episodes). The projection for 2,000 episodes adds the table, the startup and
2,000 episodes at the steady rate, for the best worker count.
Prints a table, then one JSON line (last line).
Target (the dataset issue): 2,000 training episodes in under 10 minutes on this 2-core
machine, i.e. >= 200 episodes/min with 2 workers.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("LP_NUM_THREADS", "1")  # one llvmpipe thread per worker

from vreact.data.generate import generate  # noqa: E402
from vreact.task.table import canonical_table  # noqa: E402

TARGET_EPISODES, TARGET_MINUTES = 2000, 10.0


def _watch(journal: Path, stamps: list, stop: threading.Event) -> None:
    """Record (time, episodes done) whenever the journal grows."""
    last = 0
    while not stop.is_set():
        try:
            n = journal.read_bytes().count(b"\n")
        except OSError:
            n = 0
        if n > last:
            stamps.append((time.perf_counter(), n))
            last = n
        time.sleep(0.05)


def bench(workers: int, episodes: int, size: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="vreact-gen-") as tmp:
        out = Path(tmp) / "ds"
        stamps: list = []
        stop = threading.Event()
        watcher = threading.Thread(target=_watch, args=(out / "episodes.jsonl", stamps, stop))
        t0 = time.perf_counter()
        watcher.start()
        try:
            s = generate(
                "train",
                episodes,
                "mixed",
                out=out,
                workers=workers,
                image_size=size,
                progress=False,
            )
        finally:
            stop.set()
            watcher.join()
        wall = time.perf_counter() - t0
    # steady state: from the first finished episode to the last (startup excluded)
    (t_a, n_a), (t_b, n_b) = stamps[0], stamps[-1]
    steady = 60 * (n_b - n_a) / (t_b - t_a) if t_b > t_a else None
    return {
        "workers": workers,
        "episodes": episodes,
        "wall_s": round(wall, 2),
        "startup_s": round(t_a - t0, 2),
        "episodes_per_min": round(60 * episodes / wall, 1),
        "steady_episodes_per_min": round(steady, 1) if steady else None,
        "mb_per_episode": round(s["mb_per_episode"], 4),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=120)
    ap.add_argument("--workers", default="1,2")
    ap.add_argument("--size", type=int, default=64)
    a = ap.parse_args()
    t0 = time.perf_counter()
    canonical_table()
    table_s = time.perf_counter() - t0
    rows = [bench(int(w), a.episodes, a.size) for w in a.workers.split(",")]
    print(
        f"{'workers':>8}{'episodes':>10}{'wall s':>9}{'start s':>9}{'ep/min':>9}"
        f"{'steady':>9}{'MB/ep':>9}"
    )
    for r in rows:
        print(
            f"{r['workers']:>8}{r['episodes']:>10}{r['wall_s']:>9.1f}{r['startup_s']:>9.1f}"
            f"{r['episodes_per_min']:>9.1f}{r['steady_episodes_per_min'] or 0:>9.1f}"
            f"{r['mb_per_episode']:>9.3f}"
        )

    def projected(r: dict) -> float:  # minutes for 2,000 episodes: table + startup + steady
        rate = r["steady_episodes_per_min"] or r["episodes_per_min"]
        return (table_s + r["startup_s"]) / 60 + TARGET_EPISODES / rate

    best = min(rows, key=projected)
    minutes = projected(best)
    print(
        json.dumps(
            {
                "benchmark": "generate_throughput",
                "image_size": a.size,
                "policy": "mixed",
                "cpus": os.cpu_count(),
                "throw_table_s": round(table_s, 2),
                "results": rows,
                "projected_minutes_2000": round(minutes, 2),
                "projected_with_workers": best["workers"],
                "projected_gb_2000": round(TARGET_EPISODES * best["mb_per_episode"] / 1024, 3),
                "target_minutes": TARGET_MINUTES,
                "meets_target": minutes < TARGET_MINUTES,
            }
        )
    )


if __name__ == "__main__":
    main()
