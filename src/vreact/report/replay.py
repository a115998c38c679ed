"""Play one episode, optionally rendering it (third-person and ego view side by side; object
path in yellow, drone path in blue, the agent's forecast in red): what ``vreact demo``
records and what the report's strips replay."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vreact.env import DroneCatchEnv
from vreact.report.video import side_by_side, write_video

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
        "termination_reason": info["termination_reason"],
        "steps": info["step"],
        "difficulty": info["difficulty"],
        "min_distance": float(d.min()),
    }
    if video is not None:
        rec["video"] = str(write_video(video, frames))
    if keep_frames is not None:
        keep_frames.extend(frames)
    return rec
