"""Decision time of an agent: wall time of each ``act`` over every decision of a few real
episodes (the planner's work depends on the state), one process, one thread per op as
configured by the caller. Used by the ``decision-time`` cells of the beyond-the-paper
experiment and by ``benchmarks/agent_step.py``.

Times are measurements of this machine under its load at the time, not results: they are
recorded beside the episodes' records (``timing.json``), never in them, so the episodes stay
exactly reproducible."""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from vreact.jobs import write_json

MAX_STEPS_TIMED = 60  # decisions per episode at most (an episode has at most 50)


def decision_times(
    agent: str,
    *,
    episodes: int = 10,
    split: str = "val",
    image_size: int = 64,
    overrides: dict | None = None,
) -> dict:
    """Median and 90th percentile (ms) of one ``act`` of ``agent`` built with
    :func:`vreact.agents.default_config` and ``overrides`` (AgentConfig fields: horizon,
    n_samples, forecaster, long_head, ...), over every decision of ``episodes`` episodes of
    ``split`` (env seeds 1..episodes; one more episode first warms up, untimed)."""
    from vreact import checks
    from vreact.agents import default_config, make_agent
    from vreact.config import EnvConfig
    from vreact.env import DroneCatchEnv

    checks.count(episodes, "episodes", 1)
    env_cfg = EnvConfig(split=split, image_size=image_size)
    cfg = default_config(agent, **{k: v for k, v in (overrides or {}).items() if v is not None})
    env, ag = DroneCatchEnv(config=env_cfg), make_agent(agent, cfg, env_cfg)
    times: list[float] = []
    try:
        for ep in range(episodes + 1):  # the first episode warms up
            obs, info = env.reset(seed=ep)
            ag.reset(obs, info, seed=ep)
            for _ in range(MAX_STEPS_TIMED):
                t0 = time.perf_counter()
                action = ag.act(obs)
                if ep:
                    times.append(time.perf_counter() - t0)
                obs, _, term, trunc, _ = env.step(action)
                if term or trunc:
                    break
    finally:
        ag.close()
        env.close()
    plan_cfg = getattr(getattr(ag, "mpc", None), "cfg", None)
    return {
        "agent": agent,
        "split": split,
        "episodes": episodes,
        "horizon": cfg.horizon,
        "n_samples": cfg.n_samples,
        "iterations": getattr(plan_cfg, "iterations", None),  # CEM rounds (long agents)
        "decisions": len(times),
        "ms": statistics.median(times) * 1e3,
        "p90_ms": float(np.percentile(times, 90)) * 1e3,
    }


def main(cfg: dict) -> dict:
    """One decision-time measurement into ``cfg["out"]/timing.json``: cfg keys agent, out,
    episodes, split, image_size, and AgentConfig overrides (forecaster, long_head,
    sampler_run, horizon, n_samples)."""
    import torch

    cfg = dict(cfg)
    out = Path(cfg.pop("out"))
    agent = cfg.pop("agent")
    keep = {k: cfg.pop(k) for k in ("episodes", "split", "image_size") if k in cfg}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # one decision on one core, as in the benchmark
    try:
        result = decision_times(agent, overrides=cfg, **keep)
    finally:
        torch.set_num_threads(threads)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "timing.json", {**result, "threads": 1})
    return result
