"""Median time of one full agent step (forecaster forward on 3 frames + MPC) on this CPU,
for each backbone and output frame (``ray``: the cpu preset's heatmap heads; ``world``: the
paper's regression), at N = 1000 and N = 100000 (H = 3); then the long-horizon agents
(``oracle-long``, ``ours-long`` with the shipped forecaster) at their defaults, timed over
every decision of a few real val episodes (the planner's work depends on the state).

Usage: python benchmarks/agent_step.py [--repeats 50] [--image-size 64] [--long-episodes 10]
Prints a table, then one JSON line (last line). Targets: < 10 ms for the cpu preset (small
CNN, ray heads, 64 px) at N = 1000 (issue 5), and < 10 ms for one decision of each long
agent at its defaults (issue 18), so the agent runs faster than the 50 Hz control.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch

from vreact.agents.learned import OursUniformAgent
from vreact.agents.options import ForecasterOptions
from vreact.config import EnvConfig
from vreact.forecast.inference import inference_form
from vreact.forecast.model import Forecaster, ForecasterConfig


def bench(backbone: str, frame: str, size: int, n: int, repeats: int) -> float:
    env_cfg = EnvConfig(image_size=size)
    net = Forecaster(ForecasterConfig(backbone=backbone, image_size=size, frame=frame)).eval()
    net = inference_form(net)  # what make_agent gives every agent
    agent = OursUniformAgent(ForecasterOptions(n_samples=n), env_cfg, net)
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


def bench_long(name: str, size: int, episodes: int) -> dict:
    from vreact.eval.timing import decision_times

    return decision_times(name, episodes=episodes, image_size=size)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--image-size", type=int, default=64)
    ap.add_argument("--long-episodes", type=int, default=10)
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
    long_rows = [bench_long(n, a.image_size, a.long_episodes) for n in ("oracle-long", "ours-long")]
    for r in long_rows:
        print(
            f"{r['agent']:>14} H={r['horizon']} N={r['n_samples']} x{r['iterations'] + 1}: "
            f"{r['ms']:7.2f} ms (p90 {r['p90_ms']:.2f}, {r['decisions']} decisions)"
        )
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
                "long": long_rows,
                "long_meets_target": all(r["ms"] < 10.0 for r in long_rows),
            }
        )
    )


if __name__ == "__main__":
    main()
