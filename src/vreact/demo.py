"""``vreact demo``: the full model, two baselines and the oracle on a few dozen test throws.

Prints a success table and writes, per agent, a video of a catch and of a miss
(third-person and ego view side by side; object path in yellow, drone path in blue, the
agent's forecast in red).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vreact.agents import AgentConfig, default_config, make_agent
from vreact.agents.long import LONG_AGENTS
from vreact.config import EnvConfig
from vreact.env import DroneCatchEnv
from vreact.errors import UsageError
from vreact.jobs import one_torch_thread
from vreact.report.video import side_by_side, write_video
from vreact.task.throws import sample_throw

OBJECT_RGBA = (1.0, 0.85, 0.1, 1.0)
DRONE_RGBA = (0.2, 0.5, 1.0, 1.0)
FORECAST_RGBA = (1.0, 0.15, 0.1, 1.0)


def run_episode(
    env: DroneCatchEnv,
    agent,
    throw,
    seed: int,
    video: Path | None,
    agent_seed: int | None = None,
    keep_frames: list | None = None,
) -> dict:
    """Play one episode (env seeded with ``seed``, the agent with ``agent_seed``, default
    the same); with ``video``, write it there; frames also go to ``keep_frames`` if given."""
    obs, info = env.reset(seed=seed, options={"throw": throw})
    agent.reset(obs, info, seed=seed if agent_seed is None else agent_seed)
    obj_path, drone_path, frames = [info["object_position"]], [info["drone_position"]], []
    done = False
    while not done:
        action = agent.act(obs)
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
        obj_path.append(info["object_position"])
        drone_path.append(info["drone_position"])
        if video is not None or keep_frames is not None:
            markers = [(p, 0.015, OBJECT_RGBA) for p in obj_path[::2]]
            markers += [(p, 0.02, DRONE_RGBA) for p in drone_path[::2]]
            forecast = getattr(agent, "last_forecast", None)
            if forecast is not None:
                markers += [(p, 0.03, FORECAST_RGBA) for p in forecast]
            third = env.world.render_third_person(*env.render_size, markers=markers)
            frames.append(side_by_side(third, obs["frames"][-3:].transpose(1, 2, 0)))
    d = np.linalg.norm(np.array(obj_path) - np.array(drone_path), axis=1)
    rec = {
        "scene": info["throw"]["scene"],
        "category": info["category"],
        "caught": info["caught"],
        "reason": info["termination_reason"],
        "steps": info["step"],
        "difficulty": info["difficulty"],
        "min_distance": float(d.min()),
    }
    if video is not None:
        rec["video"] = str(write_video(video, frames))
    if keep_frames is not None:
        keep_frames.extend(frames)
    return rec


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

    throws, _, _, seed = checks.run_counts(
        "test", get("throws", 24), 1, 1, get("seed", 0), "--throws"
    )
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
