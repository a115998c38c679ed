"""One evaluation episode's task and record (shared by the one-at-a-time and the lockstep
runners: ``vreact.eval.evaluate.EpisodeRunner``, ``vreact.eval.batch.BatchRunner``)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from vreact.jobs import jsonable


@dataclass(frozen=True)
class EpisodeTask:
    """Everything one worker needs to run (repeat, episode)."""

    repeat: int
    episode: int
    throw: dict
    env_seed: int
    agent_seed: int


def _distance(info: dict) -> float:
    d = np.asarray(info["drone_position"]) - np.asarray(info["object_position"])
    return float(np.linalg.norm(d))


def episode_record(
    task: EpisodeTask, info: dict, min_distance: float, total_reward: float, agent
) -> dict:
    """The episodes.jsonl record of a finished episode (``info``: the env's last info)."""
    record = {
        "repeat": task.repeat,
        "episode": task.episode,
        "env_seed": task.env_seed,
        "agent_seed": task.agent_seed,
        "throw": info["throw"],
        "scene": info["throw"]["scene"],
        "category": info["category"],
        "difficulty": info["difficulty"],
        "collisions": info["collisions"],
        "caught": bool(info["caught"]),
        "steps": info["step"],
        "termination_reason": info["termination_reason"],
        "min_distance": min_distance,
        "total_reward": total_reward,
    }
    for key, value in (agent.episode_stats() or {}).items():
        record[key if key not in record else f"agent_{key}"] = value
    # exactly what episodes.jsonl will hold, so in-memory and reloaded summaries agree
    return json.loads(json.dumps(jsonable(record)))
