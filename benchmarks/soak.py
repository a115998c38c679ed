"""Soak test: resident memory (RSS) over many env steps and many evaluated episodes.

Part 1 steps one ``DroneCatchEnv`` with random actions (resetting at each episode end) for
``--steps`` steps; part 2 runs ``vreact.eval.evaluate`` in-process over ``--episodes``
episodes (one env, one agent, as a worker does). RSS is sampled every ``--every`` steps
(episodes: every ``--every // 50``). Growth is measured after a warm-up (the first
``--warmup`` share: caches filling, allocator pools) and reported per 10,000 steps
(episodes: per 10,000 env steps they took). Target: < 10 MB per 10,000 steps.

    PYTHONPATH=src python benchmarks/soak.py [--steps 20000] [--episodes 2000]

The last line is one JSON object.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

TARGET_MB_PER_10K = 10.0


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def growth(samples: list[tuple[int, float]], warmup: float) -> dict:
    """RSS at warm-up end and at the end, and the growth per 10,000 steps after warm-up
    (least-squares slope, robust to the allocator's steps)."""
    steps = np.array([s for s, _ in samples], dtype=float)
    rss = np.array([r for _, r in samples])
    keep = steps >= warmup * steps[-1]
    slope = float(np.polyfit(steps[keep], rss[keep], 1)[0]) if keep.sum() >= 2 else 0.0
    return {
        "rss_start_mb": round(float(rss[0]), 1),
        "rss_after_warmup_mb": round(float(rss[keep][0]), 1),
        "rss_end_mb": round(float(rss[-1]), 1),
        "growth_mb_per_10k_steps": round(slope * 1e4, 2),
    }


def soak_env(steps: int, every: int, image_size: int, seed: int) -> tuple[dict, list]:
    from vreact.env import DroneCatchEnv

    env = DroneCatchEnv(image_size=image_size)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    samples, episodes, t0 = [(0, rss_mb())], 0, time.time()
    for i in range(1, steps + 1):
        a = rng.uniform(-1, 1, 5).astype(np.float32)
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            episodes += 1
            env.reset(seed=seed + episodes)
        if i % every == 0:
            samples.append((i, rss_mb()))
    env.close()
    return {"steps": steps, "episodes": episodes, "seconds": round(time.time() - t0, 1)}, samples


def soak_eval(episodes: int, every: int, agent: str, image_size: int, seed: int):
    from vreact.agents.registry import shared_config
    from vreact.config import EnvConfig
    from vreact.eval.evaluate import EpisodeRunner, make_tasks

    env_cfg = EnvConfig(split="test", image_size=image_size)
    runner = EpisodeRunner(agent, shared_config(agent, n_samples=100, seed=seed), env_cfg)
    tasks = make_tasks(seed, episodes, 1, env_cfg)
    samples, steps, t0 = [(0, rss_mb())], 0, time.time()
    chunk = max(1, every // 50)
    for k, task in enumerate(tasks, 1):
        rec = runner.run(task)
        steps += int(rec.get("steps", 0))
        if k % chunk == 0:
            samples.append((steps, rss_mb()))
    runner.close()
    info = {"episodes": episodes, "agent": agent, "steps": steps}
    return {**info, "seconds": round(time.time() - t0, 1)}, samples


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=20_000, help="env steps of part 1")
    ap.add_argument("--episodes", type=int, default=2_000, help="evaluated episodes, part 2")
    ap.add_argument("--agent", default="oracle", help="agent of part 2 (N = 100)")
    ap.add_argument("--image-size", type=int, default=64)
    ap.add_argument("--every", type=int, default=500, help="env steps between RSS samples")
    ap.add_argument("--warmup", type=float, default=0.2, help="share of each part ignored")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    with tempfile.TemporaryDirectory():
        res: dict = {"benchmark": "soak", "target_mb_per_10k_steps": TARGET_MB_PER_10K}
        if a.steps > 0:
            info, samples = soak_env(a.steps, a.every, a.image_size, a.seed)
            res["env"] = {**info, **growth(samples, a.warmup)}
            res["env"]["rss_trace_mb"] = [round(r, 1) for _, r in samples]
            print(json.dumps({"part": "env", **res["env"]}), flush=True)
        gc.collect()
        if a.episodes > 0:
            info, samples = soak_eval(a.episodes, a.every, a.agent, a.image_size, a.seed)
            res["eval"] = {**info, **growth(samples, a.warmup)}
            res["eval"]["rss_trace_mb"] = [round(r, 1) for _, r in samples]
            print(json.dumps({"part": "eval", **res["eval"]}), flush=True)
    parts = [res[k]["growth_mb_per_10k_steps"] for k in ("env", "eval") if k in res]
    res["flat"] = bool(parts) and max(parts) < TARGET_MB_PER_10K
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
