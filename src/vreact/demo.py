"""``vreact demo``: the full model, two baselines and the oracle on a few dozen test throws.

Prints a success table and writes, per agent, a video of a catch and of a miss
(third-person and ego view side by side; object path in yellow, drone path in blue, the
agent's forecast in red).
"""

from __future__ import annotations

import json

import numpy as np

from vreact.agents import AgentConfig, default_config, make_agent
from vreact.agents.long import LONG_AGENTS
from vreact.config import EnvConfig
from vreact.env import DroneCatchEnv
from vreact.errors import UsageError
from vreact.jobs import one_torch_thread
from vreact.report.replay import run_episode
from vreact.task.splits import run_counts
from vreact.task.throws import sample_throw

DEFAULT_AGENTS = "ours-full,ours-uniform,cpp-kf,oracle,ours-long,oracle-long"


def main(cfg: dict) -> list[dict]:
    """Run each agent on the same ``throws`` test throws (no video: fast), print the
    success table, then replay one catch and one miss per agent with video (the same
    seeds reproduce the same episode exactly)."""
    from vreact import checks
    from vreact.agents import AGENT_NAMES

    def get(key, default):
        v = cfg.get(key)
        return default if v is None else v  # 0 is a value (refused below), not the default

    throws, _, _, seed = run_counts("test", get("throws", 24), 1, 1, get("seed", 0), "--throws")
    agents = [a for a in str(get("agents", DEFAULT_AGENTS)).split(",") if a]
    unknown = [a for a in agents if a not in AGENT_NAMES]
    if unknown or not agents:
        raise UsageError(
            f"--agents {get('agents', DEFAULT_AGENTS)!r}: unknown agent(s) {unknown}; "
            f"use a comma list of {', '.join(AGENT_NAMES)}"
        )
    env_cfg = EnvConfig(split="test", image_size=get("image_size", 64))
    agent_cfg = AgentConfig(n_samples=get("n_samples", 1000), seed=seed)
    out = checks.out_dir(get("out", "runs/demo"), create=False)
    out.mkdir(parents=True, exist_ok=True)
    env = DroneCatchEnv(config=env_cfg, render_mode="rgb_array", render_size=(384, 288))
    tasks = [(i, sample_throw(np.random.default_rng([seed, i]), "test")) for i in range(throws)]
    records = []
    with one_torch_thread():  # as `vreact evaluate`'s workers: the same episodes anywhere
        for name in agents:
            # the long-horizon agents plan with their own defaults (not the paper's N, H)
            long = name in LONG_AGENTS
            agent = make_agent(
                name, default_config(name, seed=seed) if long else agent_cfg, env_cfg
            )
            mine = []
            for i, throw in tasks:
                rec = {"agent": name, "throw": i, **run_episode(env, agent, throw, seed + i, None)}
                mine.append(rec)
            # videos: the first catch and the first miss, replayed
            for want in (True, False):
                hit = next((r for r in mine if bool(r["caught"]) == want), None)
                if hit is None:
                    continue
                i, throw = tasks[hit["throw"]]
                tag = "catch" if want else "miss"
                path = out / f"{name}_{tag}_{i:02d}_{throw.category}.mp4"
                again = run_episode(env, agent, throw, seed + i, path)
                if bool(again["caught"]) != want:
                    raise RuntimeError(f"replay of {name} throw {i} did not reproduce the episode")
                hit["video"] = again["video"]
            for rec in mine:
                print(json.dumps(rec))
            records += mine
            agent.close()
    env.close()
    (out / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    print()
    print(f"| agent | caught | success ({throws} test throws, N = {agent_cfg.n_samples}) |")
    print("|---|---|---|")
    for name in agents:
        mine = [r for r in records if r["agent"] == name]
        k = sum(r["caught"] for r in mine)
        print(f"| {name} | {k}/{len(mine)} | {100 * k / len(mine):.0f}% |")
    print(f"\nvideos (a catch and a miss per agent) and episodes.jsonl in {out}")
    return records
