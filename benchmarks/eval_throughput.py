"""Steady-state env steps/s of ``vreact evaluate`` (the real episode loop: the worker that
``evaluate --workers 1 --batch-size B`` runs in-process, torch on one thread) for oracle,
ours-uniform and ours-full at N = 1000 and N = 100000 (H = 3, shipped checkpoints), and of
the env alone with the ``still`` agent (zero actions), in the same run, with the ratio of
each to the env alone at the same B. ``--batch-size`` B (default: evaluate's default) is
the lockstep batch (:mod:`vreact.eval.batch`); a comma list (``1,4,8,16``) sweeps it, each
B with its own env-alone row. Worker start-up (building the agents and the envs) is timed
separately, not in steps/s; the first B episodes (every slot's first) are warm-up. Each of
``--repeats`` repeats times, per B, the env alone, then every cell; a record gives the
medians over the repeats of steps/s and of the within-repeat ratio, and the per-repeat
values; the ``cpu_`` keys are the same per second of this process's CPU time, which other
jobs sharing the cores disturb much less than wall time (the target is on the wall-time
ratio).

``--profile``: instead, a cProfile of ``ours-full`` at N = 1000 and ``ours-uniform`` at
N = 100000 (1 worker, at each ``--batch-size``, ``--profile-episodes`` episodes), broken
down in ms per env step into render, physics, forecaster forward, MPC, sampler, Python
overhead (env, agent, harness), IPC (pickling a task and its record, as a process worker
does) and worker start-up (a fresh interpreter that imports vreact and builds the envs and
the agents, as a spawned worker does, amortised over one worker's share of a default
100-episode, 2-worker evaluate).

Usage: python benchmarks/eval_throughput.py [--episodes 64] [--repeats 3] [--warmup 2]
           [--batch-size 8 | 1,4,8,16] [--image-size 64] [--agents oracle,ours-uniform,ours-full]
           [--n-samples 1000,100000] [--device cpu | cuda] [--forward exact,invariant]
       python benchmarks/eval_throughput.py --profile [--profile-episodes 20] [--batch-size 1,8]
``--forward``: the learned agents' forecaster arithmetic (``exact``, torch's one-row calls;
``invariant``, :mod:`vreact.forecast.batch_invariant`); a comma list runs a cell per form,
and the headline ratio is the last form's.
Prints a table, then one JSON line (last line). Target (issues 16, 35): ours-full at
N = 1000 >= 0.6 of the env-alone steps/s in the same run.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pickle
import pstats
import statistics
import subprocess
import sys
import time

os.environ.setdefault("LP_NUM_THREADS", "1")  # one llvmpipe thread, as in env_throughput

import torch  # noqa: E402

from vreact.agents.registry import shared_config  # noqa: E402
from vreact.config import EnvConfig  # noqa: E402
from vreact.eval.batch import DEFAULT_BATCH_SIZE, chunk_tasks  # noqa: E402
from vreact.eval.evaluate import _runner, make_tasks  # noqa: E402
from vreact.jobs import one_torch_thread  # noqa: E402
from vreact.task.rules import N_PASSIVE_FRAMES  # noqa: E402

TARGET_RATIO = 0.6
PROFILE_CELLS = [("ours-full", 1000), ("ours-uniform", 100000)]


def env_steps(rec: dict) -> int:
    """Env steps (agent decisions) of an episode record: its step count less the passive
    frames rendered at reset."""
    return int(rec["steps"]) - (N_PASSIVE_FRAMES - 1)


def measure(
    agent: str,
    n: int,
    size: int,
    seed: int,
    episodes: int,
    warmup: int,
    batch: int = 1,
    device: str = "cpu",
    forward: str | None = None,
) -> dict:
    """Steady-state steps/s over ``episodes`` episodes after ``warmup`` discarded ones (at
    least ``batch``: every slot's env renders its first episode untimed), on the worker
    ``vreact evaluate --workers 1 --batch-size batch`` runs (its tasks chunked as there)."""
    if warmup < 1:
        raise SystemExit("--warmup must be >= 1 (the first episode pays one-off costs)")
    env_cfg = EnvConfig(split="test", image_size=size)
    agent_cfg = shared_config(
        agent, n_samples=n, horizon=3, seed=seed, device=device, forward=forward
    )
    warmup = max(warmup, batch)
    tasks = make_tasks(seed, warmup + episodes, 1, env_cfg)
    t0 = time.perf_counter()
    runner = _runner((agent, agent_cfg, env_cfg, batch))
    startup = time.perf_counter() - t0
    try:
        with one_torch_thread():  # as the in-process worker runs
            threads = torch.get_num_threads()
            if batch > 1:
                runner.run(tasks[:warmup])
            else:
                [runner.run(t) for t in tasks[:warmup]]
            t0, c0 = time.perf_counter(), time.process_time()
            if batch > 1:
                recs = [r for c in chunk_tasks(tasks[warmup:], batch, 1) for r in runner.run(c)]
            else:
                recs = [runner.run(t) for t in tasks[warmup:]]
            elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    finally:
        runner.close()
    steps = sum(env_steps(r) for r in recs)
    return {
        "agent": agent,
        "n_samples": n,
        "batch_size": batch,
        "episodes": episodes,
        "steps": steps,
        "steps_per_s": steps / elapsed,
        "cpu_steps_per_s": steps / cpu,  # per second of this process's CPU time
        "startup_s": startup,
        "torch_threads": threads,
        "device": device,
        "forward": getattr(agent_cfg, "forward", None),
    }


# ---------------------------------------------------------------------------- profile
# (file name, function name) of the parts of one step, cumulative time (cProfile)
PARTS = {
    "render": [("mujoco_world.py", "render_ego")],
    "physics": [("mujoco_world.py", "step")],
    # one row (B = 1) or the batched forward of act_batch (the prefetched estimate() after it)
    "forecaster": [("learned.py", "estimate"), ("batch.py", "batched_forward")],
    "sampler": [
        ("learned_sampler.py", "sample"),
        ("samplers.py", "sample"),
        ("learned_sampler.py", "prefetch_distributions"),
    ],
    "mpc_total": [("mpc.py", "plan_context"), ("learned_sampler.py", "prefetch_distributions")],
    "env_total": [("env.py", "step"), ("env.py", "reset")],
    "env_reset": [("env.py", "reset")],
    "agent_total": [("mpc_agent.py", "act"), ("batch.py", "act_batch")],
    "run_total": [("evaluate.py", "run"), ("batch.py", "run")],
}


def _cum(stats: pstats.Stats, keys: list[tuple[str, str]]) -> tuple[float, dict]:
    """Summed cumulative seconds of the functions ``keys`` (for an ``act`` that calls its
    parent's ``act``, the outer one only), and the top callees by own time."""
    found = {}
    for (path, _, name), (_, _, _, ct, _) in stats.stats.items():
        for file, fn in keys:
            if name == fn and os.path.basename(path) == file:
                found[(file, fn)] = found.get((file, fn), 0.0) + ct
    if keys == PARTS["agent_total"]:  # act_batch calls act for a batch of one
        return max(found.values(), default=0.0), found
    return sum(found.values()), found


def worker_startup_s(agent: str, n: int, size: int, batch: int = 1) -> float:
    """Wall seconds of a fresh interpreter importing vreact and building the envs and the
    agents (what a spawned worker does before its first task)."""
    code = (
        "from vreact.agents.registry import shared_config\n"
        "from vreact.config import EnvConfig\n"
        "from vreact.eval.evaluate import _runner\n"
        f"e = EnvConfig(split='test', image_size={size})\n"
        f"c = shared_config({agent!r}, n_samples={n}, horizon=3)\n"
        f"r = _runner(({agent!r}, c, e, {batch}))\n"
        "r.close()\n"
    )
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, env=os.environ.copy())
    return time.perf_counter() - t0


def ipc_s(rec: dict, task) -> float:
    """Seconds to pickle and unpickle one task and its record (a process worker's IPC)."""
    t0 = time.perf_counter()
    for _ in range(200):
        pickle.loads(pickle.dumps(task))
        pickle.loads(pickle.dumps(rec))
    return (time.perf_counter() - t0) / 200


def profile(agent: str, n: int, size: int, seed: int, episodes: int, batch: int = 1) -> dict:
    env_cfg = EnvConfig(split="test", image_size=size)
    agent_cfg = shared_config(agent, n_samples=n, horizon=3, seed=seed)
    tasks = make_tasks(seed, episodes + batch, 1, env_cfg)
    t0 = time.perf_counter()
    runner = _runner((agent, agent_cfg, env_cfg, batch))
    startup = time.perf_counter() - t0
    prof = cProfile.Profile()
    try:
        with one_torch_thread():
            if batch > 1:  # warm-up, not profiled: every slot's first episode
                first = runner.run(tasks[:batch])[0]
            else:
                first = runner.run(tasks[0])
            t0 = time.perf_counter()
            prof.enable()
            if batch > 1:
                recs = [r for c in chunk_tasks(tasks[batch:], batch, 1) for r in runner.run(c)]
            else:
                recs = [runner.run(t) for t in tasks[1:]]
            prof.disable()
            wall = time.perf_counter() - t0
    finally:
        runner.close()
    steps = sum(env_steps(r) for r in recs)
    stats = pstats.Stats(prof)
    sec = {k: _cum(stats, v)[0] for k, v in PARTS.items()}
    ms = {k: v / steps * 1e3 for k, v in sec.items()}
    mpc_own = ms["mpc_total"] - ms["sampler"]
    env_py = ms["env_total"] - ms["render"] - ms["physics"]
    agent_py = ms["agent_total"] - ms["forecaster"] - ms["mpc_total"]
    harness_py = ms["run_total"] - ms["env_total"] - ms["agent_total"]
    task = make_tasks(seed, 1, 1, EnvConfig(split="test", image_size=size))[0]
    w_start = worker_startup_s(agent, n, size, batch)
    per_worker_steps = 50 * steps / len(recs)  # 100 episodes on 2 workers
    breakdown = {
        "render": ms["render"],
        "physics": ms["physics"],
        "forecaster_forward": ms["forecaster"],
        "mpc": mpc_own,
        "sampler": ms["sampler"],
        "python_env": env_py,
        "python_agent": agent_py,
        "python_harness": harness_py + (wall * 1e3 / steps - ms["run_total"]),
        # a process worker pickles a task (a chunk of B tasks) and its record(s)
        "ipc": ipc_s(first, task) / (steps / len(recs)) * 1e3,
        "worker_startup": w_start / per_worker_steps * 1e3,
    }
    top = sorted(stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:12]
    return {
        "agent": agent,
        "n_samples": n,
        "batch_size": batch,
        "episodes": len(recs),
        "steps": steps,
        "profiled_ms_per_step": wall / steps * 1e3,
        "ms_per_step": breakdown,
        # shares of the profiled steady-state step (IPC and start-up are outside it)
        "share": {
            k: v / (wall / steps * 1e3)
            for k, v in breakdown.items()
            if k not in ("ipc", "worker_startup")
        },
        "env_reset_ms_per_step": ms["env_reset"],
        "startup_in_process_s": startup,
        "worker_startup_s": w_start,
        "top_own_time": [
            {"fn": f"{os.path.basename(p)}:{line}:{fn}", "ms_per_step": tt / steps * 1e3}
            for (p, line, fn), (_, _, tt, _, _) in top
        ],
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=64, help="timed episodes per cell, repeat")
    ap.add_argument("--repeats", type=int, default=3, help="runs of all cells; medians")
    ap.add_argument("--warmup", type=int, default=2, help="untimed episodes per cell first")
    ap.add_argument("--image-size", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--agents", default="oracle,ours-uniform,ours-full")
    ap.add_argument("--n-samples", default="1000,100000", help="N of every agent's cells")
    ap.add_argument(
        "--batch-size",
        default=str(DEFAULT_BATCH_SIZE),
        help="lockstep episodes per worker; a comma list sweeps (each B with its own env alone)",
    )
    ap.add_argument(
        "--device",
        default="cpu",
        help="the agents' forecaster and planner device (cpu, cuda): the env stays on the cpu",
    )
    ap.add_argument(
        "--forward",
        default="exact",
        help="the learned agents' forecaster arithmetic (exact, invariant; a comma list: "
        "a cell per form)",
    )
    ap.add_argument("--profile", action="store_true", help="the per-step breakdown instead")
    ap.add_argument("--profile-episodes", type=int, default=20)
    a = ap.parse_args()
    from vreact import checks
    from vreact.errors import UsageError

    try:
        checks.device(a.device, "--device")
    except UsageError as e:
        raise SystemExit(f"error: {e}") from None
    load_before = os.getloadavg()
    if a.profile:
        rows = [
            profile(g, n, a.image_size, a.seed, a.profile_episodes, int(b))
            for b in str(a.batch_size).split(",")
            for g, n in PROFILE_CELLS
        ]
        for r in rows:
            print(
                f"{r['agent']} N={r['n_samples']} B={r['batch_size']}: "
                f"{r['profiled_ms_per_step']:.2f} ms/step"
            )
            for k, v in r["ms_per_step"].items():
                share = f" ({100 * r['share'][k]:4.1f}%)" if k in r["share"] else " (amortised)"
                print(f"  {k:>18}: {v:7.3f} ms{share}")
        out = {"benchmark": "eval_throughput_profile", "results": rows}
    else:
        forwards = a.forward.split(",")
        cells = [
            (g, int(n), f)
            for g in a.agents.split(",")
            for n in a.n_samples.split(",")
            for f in (forwards if g not in ("still", "oracle") else forwards[:1])
        ]
        batches = [int(b) for b in str(a.batch_size).split(",")]
        # each repeat times, per batch size, the env alone and then every cell; the ratios
        # are taken within a repeat and their median reported, so a load change between
        # repeats cancels out
        reps = []
        for _ in range(a.repeats):
            rep = []
            for b in batches:
                m = [
                    measure(g, n, a.image_size, a.seed, a.episodes, a.warmup, b, a.device, f)
                    for g, n, f in [("still", 1000, None)] + cells
                ]
                for r in m:
                    r["ratio_to_env"] = r["steps_per_s"] / m[0]["steps_per_s"]
                    r["cpu_ratio_to_env"] = r["cpu_steps_per_s"] / m[0]["cpu_steps_per_s"]
                rep += m
            reps.append(rep)
        rows = []
        for cell in zip(*reps, strict=True):
            row = dict(cell[0])
            for key in ("steps_per_s", "ratio_to_env", "cpu_steps_per_s", "cpu_ratio_to_env"):
                row[key] = statistics.median(r[key] for r in cell)
            row["steps"] = sum(r["steps"] for r in cell)
            row["episodes"] = sum(r["episodes"] for r in cell)
            row["ratio_per_repeat"] = [r["ratio_to_env"] for r in cell]
            row["steps_per_s_per_repeat"] = [r["steps_per_s"] for r in cell]
            row["cpu_ratio_per_repeat"] = [r["cpu_ratio_to_env"] for r in cell]
            row["startup_s"] = statistics.median(r["startup_s"] for r in cell)
            rows.append(row)
        print(
            f"{'agent':>14}{'forward':>10}{'N':>8}{'B':>4}{'steps/s':>10}{'ratio':>8}"
            f"{'cpu ratio':>10}{'start-up s':>12}"
        )
        for r in rows:
            n = "-" if r["agent"] == "still" else r["n_samples"]
            print(
                f"{r['agent']:>14}{r['forward'] or '-':>10}{n:>8}{r['batch_size']:>4}"
                f"{r['steps_per_s']:>10.1f}"
                f"{r['ratio_to_env']:>8.3f}{r['cpu_ratio_to_env']:>10.3f}"
                f"{r['startup_s']:>12.2f}"
            )
        # the headline: the default batch size if it was run, else the largest one
        head = DEFAULT_BATCH_SIZE if DEFAULT_BATCH_SIZE in batches else max(batches)

        def headline(forward: str) -> list[dict]:
            return [
                r
                for r in rows
                if r["agent"] == "ours-full"
                and r["n_samples"] == 1000
                and r["batch_size"] == head
                and r["forward"] == forward
            ]

        # the headline cell: the fastest form that was run (the last of --forward)
        full = headline(forwards[-1])
        ratio = full[0]["ratio_to_env"] if full else None  # None: the cell was not run
        env = next(r for r in rows if r["agent"] == "still" and r["batch_size"] == head)
        out = {
            "benchmark": "eval_throughput",
            "device": a.device,
            "results": rows,
            "repeats": a.repeats,
            "batch_size": head,
            "batch_sizes": batches,
            "env_steps_per_s": env["steps_per_s"],
            "ours_full_1000_ratio": ratio,
            "ours_full_1000_cpu_ratio": full[0]["cpu_ratio_to_env"] if full else None,
            "ours_full_1000_forward": forwards[-1],
            "ours_full_1000_ratio_by_forward": {
                f: (headline(f)[0]["ratio_to_env"] if headline(f) else None) for f in forwards
            },
            "target_ratio": TARGET_RATIO,
            "meets_target": None if ratio is None else ratio >= TARGET_RATIO,
        }
    out.update(
        {
            "image_size": a.image_size,
            "horizon": 3,
            "torch_threads": rows[0].get("torch_threads", 1),
            "lp_num_threads": os.environ["LP_NUM_THREADS"],
            "load_avg": {"before": list(load_before), "after": list(os.getloadavg())},
        }
    )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
