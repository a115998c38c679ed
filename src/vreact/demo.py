"""``vreact demo``: the full model, two baselines and the oracle on a few dozen test throws.

Prints a success table and writes, per agent, a video of a catch and of a miss
(third-person and ego view side by side; object path in yellow, drone path in blue, the
agent's forecast in red).
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from vreact.agents import AgentConfig, default_config, make_agent
from vreact.agents.long import LONG_AGENTS
from vreact.config import EnvConfig, check_image_size
from vreact.configs import arg, from_dict
from vreact.env import DroneCatchEnv
from vreact.errors import UsageError
from vreact.jobs import one_torch_thread
from vreact.report.replay import run_episode
from vreact.task.splits import run_counts
from vreact.task.throws import sample_throw

DEFAULT_AGENTS = "ours-full,ours-uniform,cpp-kf,oracle,ours-long,oracle-long"


@dataclass(frozen=True)
class DemoConfig:
    """ours-full, ours-uniform, cpp-kf, the oracle and the long-horizon agents (ours-long,
    oracle-long) on a few dozen test throws: success table + videos of a catch and a miss"""

    out: str = arg("runs/demo")
    throws: int = arg(24)
    agents: str = arg(
        DEFAULT_AGENTS,
        "comma-separated agent names (the long-horizon agents use their own N and H)",
    )
    n_samples: int = arg(AgentConfig.n_samples)
    seed: int = arg(0)
    image_size: int | None = arg(
        None, "ego frame size (px; default: the learned agents' checkpoints', else 64)"
    )

    def __post_init__(self) -> None:
        from vreact.agents import AGENT_NAMES

        run_counts("test", self.throws, 1, 1, self.seed, "--throws")
        unknown = [a for a in self.agent_names() if a not in AGENT_NAMES]
        if unknown or not self.agent_names():
            raise UsageError(
                f"--agents {self.agents!r}: unknown agent(s) {unknown}; "
                f"use a comma list of {', '.join(AGENT_NAMES)}"
            )
        if self.image_size is not None:
            check_image_size(self.image_size)

    def agent_names(self) -> list[str]:
        return [a for a in str(self.agents).split(",") if a]


def main(cfg: dict | DemoConfig) -> list[dict]:
    """Run each agent on the same ``throws`` test throws (no video: fast), print the
    success table, then replay one catch and one miss per agent with video (the same
    seeds reproduce the same episode exactly). ``cfg``: :class:`DemoConfig` or a dict of
    its fields."""
    from vreact import checks
    from vreact.agents.models import image_size_for, model_runs

    c = from_dict(DemoConfig, cfg, "demo")  # validates the counts and names
    throws, seed, agents = c.throws, c.seed, c.agent_names()
    runs = {k: v for name in agents for k, v in model_runs(name).items()}
    image_size = image_size_for(c.image_size, runs)
    env_cfg = EnvConfig(split="test", **({} if image_size is None else {"image_size": image_size}))
    agent_cfg = AgentConfig(n_samples=c.n_samples, seed=seed)
    out = checks.out_dir(c.out, create=False)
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
