"""Env steps/s and ms per rendered ego frame on one core, at 64, 96, 128 and 300 px.

Usage: python benchmarks/env_throughput.py [--steps N] [--sizes 64,96,128,300]
Prints a human-readable table, then one JSON line (last line) with the medians.
Target (issue 2): >= 500 env steps/s at the default size (64 px) on this CPU.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

os.environ.setdefault("LP_NUM_THREADS", "1")  # "on one core": one llvmpipe thread

import numpy as np  # noqa: E402

from vreact.env import DroneCatchEnv  # noqa: E402


def bench_size(size: int, steps: int, repeats: int) -> dict:
    env = DroneCatchEnv(split="test", image_size=size)
    rng = np.random.default_rng(0)
    # warm-up: compile every test scene and build its placement grid once (one-off costs
    # of ~0.1 s per scene that a long run amortises)
    for seed in range(40):
        env.reset(seed=1000 + seed)
    rates, frame_ms = [], []
    for rep in range(repeats):
        env.reset(seed=rep)
        n, t0 = 0, time.perf_counter()
        while n < steps:
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 5).astype(np.float32))
            n += 1
            if term or trunc:
                env.reset()
        rates.append(n / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for _ in range(100):
            env.world.render_ego(0.1, 0.2, size)
        frame_ms.append((time.perf_counter() - t0) / 100 * 1e3)
    env.close()
    return {
        "size": size,
        "steps_per_s": statistics.median(rates),
        "ms_per_frame": statistics.median(frame_ms),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", default="64,96,128,300")
    a = ap.parse_args()
    rows = [bench_size(int(s), a.steps, a.repeats) for s in a.sizes.split(",")]
    print(f"{'px':>5}{'steps/s':>10}{'ms/frame':>10}")
    for r in rows:
        print(f"{r['size']:>5}{r['steps_per_s']:>10.0f}{r['ms_per_frame']:>10.2f}")
    default = next((r for r in rows if r["size"] == 64), rows[0])
    print(
        json.dumps(
            {
                "benchmark": "env_throughput",
                "lp_num_threads": os.environ["LP_NUM_THREADS"],
                "results": rows,
                "default_size": 64,
                "default_steps_per_s": default["steps_per_s"],
                "target_steps_per_s": 500,
                "meets_target": default["steps_per_s"] >= 500,
            }
        )
    )


if __name__ == "__main__":
    main()
