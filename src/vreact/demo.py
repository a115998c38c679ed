"""``vreact demo``: the full model, two baselines and the oracle on a few dozen test throws.

Prints a success table (also ``OUT/table.md``: all throws and by each throw's free-flight
difficulty, the same for every agent) and writes, per agent, a video of a catch and of a
miss at real time (50 fps, one frame per 50 Hz control step; third-person and ego view side
by side; object path in yellow, drone path in blue, the agent's forecast in red). Not a
test look (vreact.eval.looks): a fixed handful of throws for videos, never a choice.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vreact.agents import default_config, make_agent
from vreact.agents.options import LongPlannerOptions, PlannerOptions
from vreact.config import EnvConfig, check_image_size
from vreact.configs import arg, from_dict
from vreact.env import DroneCatchEnv
from vreact.errors import UsageError
from vreact.jobs import one_torch_thread
from vreact.jobs.rundir import LOCK_FILE
from vreact.jobs.util import exclusive_lock
from vreact.report.replay import run_episode
from vreact.report.video import VIDEO_FPS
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
    n_samples: int = arg(
        PlannerOptions.n_samples, "N of the agents with the paper's planner (the others: their own)"
    )
    seed: int = arg(0)
    image_size: int | None = arg(
        None, "ego frame size (px; default: the learned agents' checkpoints', else 64)"
    )

    def __post_init__(self) -> None:
        from vreact.agents import registry
        from vreact.agents.interface import is_external

        run_counts("test", self.throws, 1, 1, self.seed, "--throws")
        known = registry.names()
        unknown = [a for a in self.agent_names() if a not in known and not is_external(a)]
        if unknown or not self.agent_names():
            raise UsageError(
                f"--agents {self.agents!r}: unknown agent(s) {unknown}; "
                f"use a comma list of {', '.join(known)} or package.module:factory"
            )
        if self.image_size is not None:
            check_image_size(self.image_size)

    def agent_names(self) -> list[str]:
        return [a for a in str(self.agents).split(",") if a]


def agent_config(name: str, n_samples: int, seed: int):
    """The demo's config of agent ``name``: its own, with ``n_samples`` where it plans with
    the paper's planner (the long-horizon agents keep their own N and H)."""
    cfg = default_config(name, seed=seed)
    if isinstance(cfg, PlannerOptions) and not isinstance(cfg, LongPlannerOptions):
        cfg = cfg.replace(n_samples=n_samples)
    return cfg


def _play(c, out: Path, throws: int, seed: int, agents, env_cfg, n_samples: int) -> list[dict]:
    """Every agent on the same throws, then a catch and a miss per agent replayed with video;
    the records (each with its throw's free-flight difficulty, the same for every agent)."""
    from vreact.report.pack import ThrowFactsCache

    env = DroneCatchEnv(config=env_cfg, render_mode="rgb_array", render_size=(384, 288))
    tasks = [(i, sample_throw(np.random.default_rng([seed, i]), "test")) for i in range(throws)]
    facts = ThrowFactsCache()
    try:
        difficulty = {i: facts(t.to_dict(), env_cfg.launch_tau)[0] for i, t in tasks}
    finally:
        facts.close()
    records = []
    with one_torch_thread():  # as `vreact evaluate`'s workers: the same episodes anywhere
        for name in agents:
            agent = make_agent(name, agent_config(name, n_samples, seed), env_cfg)
            mine = []
            for i, throw in tasks:
                rec = {
                    "agent": name,
                    "throw": i,
                    "throw_difficulty": difficulty[i],
                    **run_episode(env, agent, throw, seed + i, None),
                }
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
    return records


def success_table(records: list[dict], agents, throws: int, n_samples: int) -> str:
    """The demo's Markdown table: per agent, caught of all throws and by each throw's
    free-flight difficulty (the same throws for every agent)."""
    diffs = ("easy", "medium", "difficult")
    lines = [
        f"| agent | caught | success ({throws} test throws, N = {n_samples}) | "
        + " | ".join(f"{d} (per throw)" for d in diffs)
        + " |",
        "|---|---|---|" + "---|" * len(diffs),
    ]
    for name in agents:
        mine = [r for r in records if r["agent"] == name]
        k = sum(bool(r["caught"]) for r in mine)
        by = []
        for d in diffs:
            sub = [r for r in mine if r["throw_difficulty"] == d]
            by.append(f"{sum(bool(r['caught']) for r in sub)}/{len(sub)}")
        lines.append(
            f"| {name} | {k}/{len(mine)} | {100 * k / len(mine):.0f}% | " + " | ".join(by) + " |"
        )
    return "\n".join(lines) + "\n"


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
    out = checks.out_dir(c.out, create=False)
    out.mkdir(parents=True, exist_ok=True)
    busy = f"another `vreact demo` is writing to {out}; wait for it or use another --out"
    with exclusive_lock(out / LOCK_FILE, busy, mode="a"):
        records = _play(c, out, throws, seed, agents, env_cfg, c.n_samples)
    table = success_table(records, agents, throws, c.n_samples)
    (out / "table.md").write_text(table)
    print()
    print(table, end="")
    print(
        f"\nvideos (a catch and a miss per agent, {VIDEO_FPS} fps: real time), table.md and "
        f"episodes.jsonl in {out}"
    )
    return records
