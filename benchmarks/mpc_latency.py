"""Median time of one MPC planning decision for N = 10 .. 100000 at H = 3, vectorized vs a
straightforward per-horizon-step implementation (a Python loop over the horizon steps
that re-samples and re-concatenates tensors each step, as the paper's release did).

Usage: python benchmarks/mpc_latency.py [--repeats 50] [--horizon 3]
Prints a table, then one JSON line (last line). Target (issue 3): < 5 ms at N = 100000.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch

from vreact.plan.dynamics import DroneModel
from vreact.plan.mpc import MPC
from vreact.plan.samplers import UniformSampler


def naive_plan(model: DroneModel, n: int, horizon: int, pos, vel, forecast, offset: float, gen):
    """The per-horizon-step version: loop over H, sample each step's actions, concatenate."""
    p = torch.as_tensor(pos, dtype=torch.float32).expand(n, 3)
    v = torch.as_tensor(vel, dtype=torch.float32).expand(n, 3)
    actions, positions = [], []
    for k in range(horizon):
        a = (torch.rand((n, 1, 3), generator=gen) * 2 - 1) * model.max_acceleration
        actions = a if k == 0 else torch.cat([actions, a], dim=1)
        p = p + v * model.dt + model.c * a[:, 0] * model.dt**2
        v = v + a[:, 0] * model.dt
        positions = p[:, None] if k == 0 else torch.cat([positions, p[:, None]], dim=1)
    target = torch.as_tensor(forecast, dtype=torch.float32).clone()
    target[:, 2] -= offset
    cost = (positions - target).abs().sum(dim=(1, 2))
    return actions[int(torch.argmin(cost)), 0]


def timeit(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=50)
    ap.add_argument("--horizon", type=int, default=3)
    a = ap.parse_args()
    model = DroneModel()
    pos, vel = np.zeros(3), np.array([1.0, 0.2, 0.5])
    forecast = np.array([[1.0 - 0.05 * k, 0.1, 0.6 - 0.01 * k] for k in range(a.horizon)])
    rows = []
    for n in (10, 100, 1000, 10000, 100000):
        mpc = MPC(model, UniformSampler(model.max_acceleration, seed=0), n, a.horizon)
        gen = torch.Generator().manual_seed(0)
        fast = timeit(lambda mpc=mpc: mpc.plan(pos, vel, forecast), a.repeats)
        slow = timeit(
            lambda n=n, gen=gen: naive_plan(model, n, a.horizon, pos, vel, forecast, 0.25, gen),
            a.repeats,
        )
        rows.append(
            {"n_samples": n, "vectorized_ms": fast, "per_step_loop_ms": slow, "ratio": slow / fast}
        )
    print(f"torch threads: {torch.get_num_threads()}")
    print(f"{'N':>8}{'vectorized ms':>15}{'loop ms':>10}{'ratio':>8}")
    for r in rows:
        print(
            f"{r['n_samples']:>8}{r['vectorized_ms']:>15.3f}{r['per_step_loop_ms']:>10.3f}{r['ratio']:>8.2f}"
        )
    top = rows[-1]
    print(
        json.dumps(
            {
                "benchmark": "mpc_latency",
                "horizon": a.horizon,
                "torch_threads": torch.get_num_threads(),
                "results": rows,
                "n100000_ms": top["vectorized_ms"],
                "target_ms": 5.0,
                "meets_target": top["vectorized_ms"] < 5.0,
            }
        )
    )


if __name__ == "__main__":
    main()
