"""Episodes per second of ``vreact evaluate`` with 1 and 2 workers on both backends
(``process``, ``ray`` on a local instance), in one run, on the same episodes.

Usage: python benchmarks/scaling.py [--agent ours-uniform] [--episodes 8] [--n-samples 1000]

Each configuration evaluates the same ``--episodes`` val throws (a speed run is no test look:
test throws feed only the page's cells) into a fresh directory;
the wall time includes starting its workers (spawned processes, or Ray workers on a Ray
session that is started once, before, and timed apart as ``ray_start_s``). Per
configuration it reports episodes/s, env steps/s and the CPU-seconds per step
(wall x workers / steps), and checks that every configuration wrote the same records.
The 1-minute load average before and after is printed too: on a shared machine other
jobs take the second core.
Prints a table, then one JSON line (last line). docs/scaling.md turns these figures into
the time of the full reproduction on a 64-core Ray cluster.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from vreact.agents.registry import shared_config
from vreact.config import EnvConfig
from vreact.eval import evaluate as ev
from vreact.jobs import ray_backend


def run(agent: str, n: int, episodes: int, size: int, backend: str, workers: int, root: Path):
    out = root / f"{backend}_{workers}"
    t0 = time.perf_counter()
    ev.evaluate(
        agent,
        shared_config(agent, n_samples=n),
        EnvConfig(split="val", image_size=size),
        episodes=episodes,
        workers=workers,
        backend=backend,
        out=out,
        progress=False,
    )
    wall = time.perf_counter() - t0
    lines = sorted((out / ev.EPISODES_FILE).read_text().splitlines())
    steps = sum(json.loads(x)["steps"] for x in lines)
    return {
        "backend": backend,
        "workers": workers,
        "wall_s": round(wall, 2),
        "episodes_per_s": round(episodes / wall, 3),
        "steps_per_s": round(steps / wall, 1),
        "cpu_s_per_step": round(wall * workers / steps, 4),
        "steps": steps,
    }, lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--agent", default="ours-uniform")
    p.add_argument("--episodes", type=int, default=8)
    p.add_argument("--n-samples", type=int, default=1000)
    p.add_argument("--image-size", type=int, default=64)
    a = p.parse_args()
    rows, records = [], {}
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        for workers in (1, 2):
            row, lines = run(
                a.agent, a.n_samples, a.episodes, a.image_size, "process", workers, root
            )
            rows.append(row)
            records[("process", workers)] = lines
        t0 = time.perf_counter()
        ray_backend.session(None)
        ray_start = time.perf_counter() - t0
        for workers in (1, 2):
            row, lines = run(a.agent, a.n_samples, a.episodes, a.image_size, "ray", workers, root)
            rows.append(row)
            records[("ray", workers)] = lines
        ray_backend.shutdown()
    same = len({tuple(v) for v in records.values()}) == 1
    by = {(r["backend"], r["workers"]): r for r in rows}
    print(f"{'backend':<8}{'workers':>8}{'wall s':>9}{'ep/s':>8}{'steps/s':>9}{'cpu s/step':>12}")
    for r in rows:
        print(
            f"{r['backend']:<8}{r['workers']:>8}{r['wall_s']:>9.1f}{r['episodes_per_s']:>8.3f}"
            f"{r['steps_per_s']:>9.1f}{r['cpu_s_per_step']:>12.4f}"
        )
    result = {
        "benchmark": "scaling",
        "agent": a.agent,
        "n_samples": a.n_samples,
        "image_size": a.image_size,
        "episodes": a.episodes,
        "cpus": os.cpu_count(),
        # other jobs on the machine make 2 workers look worse than they are
        "load_avg_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "ray_start_s": round(ray_start, 2),
        "same_records": same,
        "rows": rows,
        "speedup_2_workers": {
            b: round(by[(b, 2)]["episodes_per_s"] / by[(b, 1)]["episodes_per_s"], 2)
            for b in ("process", "ray")
        },
        "ray_vs_process_2_workers": round(
            by[("ray", 2)]["episodes_per_s"] / by[("process", 2)]["episodes_per_s"], 2
        ),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
