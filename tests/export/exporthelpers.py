"""Helpers of the export tests (fixtures in conftest.py)."""

from __future__ import annotations

EPISODES, IMAGE = 3, 32


def replay_latest_frames(attrs: dict, actions) -> list:
    """Re-run an episode from its recorded seed, throw and actions: the latest ego frame
    (H, W, 3) of every observation, the reset's first."""
    from vreact.env import DroneCatchEnv
    from vreact.task.throws import Throw

    env = DroneCatchEnv(split=attrs["split"], image_size=IMAGE)
    try:
        obs, _ = env.reset(
            seed=int(attrs["env_seed"]), options={"throw": Throw.from_dict(attrs["throw"])}
        )
        latest = [obs["frames"][6:9].transpose(1, 2, 0)]
        for a in actions:
            obs, *_ = env.step(a)
            latest.append(obs["frames"][6:9].transpose(1, 2, 0))
        return latest
    finally:
        env.close()
