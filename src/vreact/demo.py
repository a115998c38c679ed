"""``vreact demo``: throw a few objects in a test room at a drone that holds still, and write
a video per throw (third-person and ego view side by side) plus one line per throw.

(The planner issue upgrades this to the oracle catching them.)
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vreact.env import DroneCatchEnv
from vreact.report.video import side_by_side, write_video


def main(cfg: dict) -> list[dict]:
    out = Path(cfg.get("out", "runs/demo"))
    throws = int(cfg.get("throws", 4))
    seed = int(cfg.get("seed", 0))
    image_size = int(cfg.get("image_size", 64))
    out.mkdir(parents=True, exist_ok=True)
    env = DroneCatchEnv(
        split="test", image_size=image_size, render_mode="rgb_array", render_size=(384, 288)
    )
    lines = []
    for i in range(throws):
        obs, info = env.reset(seed=seed + i)
        frames = [side_by_side(env.render(), obs["frames"][-3:].transpose(1, 2, 0))]
        done = False
        trail = [info["object_position"]]
        while not done:
            obs, r, term, trunc, info = env.step(np.zeros(5, dtype=np.float32))
            trail.append(info["object_position"])
            markers = [(p, 0.015, (1.0, 0.9, 0.1, 1.0)) for p in trail[::2]]
            third = env.world.render_third_person(*env.render_size, markers=markers)
            frames.append(side_by_side(third, obs["frames"][-3:].transpose(1, 2, 0)))
            done = term or trunc
        video = write_video(out / f"throw_{i:02d}_{info['category']}.mp4", frames)
        line = {
            "throw": i,
            "scene": info["throw"]["scene"],
            "category": info["category"],
            "caught": info["caught"],
            "reason": info["termination_reason"],
            "steps": info["step"],
            "collisions": info["collisions"],
            "difficulty": info["difficulty"],
            "video": str(video),
        }
        print(json.dumps(line))
        lines.append(line)
    env.close()
    (out / "throws.jsonl").write_text("".join(json.dumps(x) + "\n" for x in lines))
    print(f"wrote {len(lines)} videos and {out / 'throws.jsonl'}")
    return lines
