"""Median time of one full agent step (forecaster forward on 3 frames + MPC) on this CPU,
for each backbone and output frame (``ray``: the cpu preset's heatmap heads; ``world``: the
paper's regression), at N = 1000 and N = 100000 (H = 3).

Usage: python benchmarks/agent_step.py [--repeats 50] [--image-size 64]
Prints a table, then one JSON line (last line). Target (issue 5): < 10 ms for the cpu
preset (small CNN, ray heads, 64 px) at N = 1000, so the agent runs faster than the 50 Hz control.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch

from vreact.agents.base import AgentConfig
from vreact.agents.learned import OursUniformAgent
from vreact.config import EnvConfig
from vreact.forecast.model import Forecaster, ForecasterConfig


def bench(backbone: str, frame: str, size: int, n: int, repeats: int) -> float:
    env_cfg = EnvConfig(image_size=size)
    net = Forecaster(ForecasterConfig(backbone=backbone, image_size=size, frame=frame)).eval()
    agent = OursUniformAgent(AgentConfig(n_samples=n), env_cfg, net)
    rng = np.random.default_rng(0)
    obs = {"frames": rng.integers(0, 255, (9, size, size), dtype=np.uint8)}
    agent.reset(obs, {"step": 2, "object_position": np.zeros(3)})
    agent.act(obs)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        agent.act(obs)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--image-size", type=int, default=64)
    a = ap.parse_args()
    rows = [
        {"backbone": b, "frame": f, "n_samples": n, "ms": bench(b, f, a.image_size, n, a.repeats)}
        for b in ("small_cnn", "mobilenet_v2")
        for f in ("ray", "world")  # ray: the cpu preset's heads; world: the paper's
        for n in (1000, 100000)
    ]
    print(f"torch threads: {torch.get_num_threads()}, image {a.image_size} px")
    for r in rows:
        print(f"{r['backbone']:>14} {r['frame']:>5} N={r['n_samples']:>6}: {r['ms']:7.2f} ms")
    cpu = next(
        r
        for r in rows
        if r["backbone"] == "small_cnn" and r["frame"] == "ray" and r["n_samples"] == 1000
    )
    print(
        json.dumps(
            {
                "benchmark": "agent_step",
                "image_size": a.image_size,
                "torch_threads": torch.get_num_threads(),
                "results": rows,
                "cpu_preset_ms": cpu["ms"],
                "target_ms": 10.0,
                "meets_target": cpu["ms"] < 10.0,
            }
        )
    )


if __name__ == "__main__":
    main()
