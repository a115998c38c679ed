"""Visual servoing from the ego frames only: find what moved between the last two frames,
turn the camera towards it and fly where the camera looks, harder the lower the object is
seen (a falling object). Sees only the observation and the drone's own state."""

import numpy as np

GAIN_CAMERA = 0.6  # of the half field of view per step
GAIN_MOVE = 0.8  # share of the maximum acceleration
MIN_CHANGE = 30  # summed RGB difference (0-765) that counts as motion


class ServoAgent:
    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.pitch = self.yaw = 0.0

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        self.pitch = float(info.get("camera_pitch", 0.0))
        self.yaw = float(info.get("camera_yaw", 0.0))

    def observe(self, info: dict) -> None:
        self.pitch = float(info.get("camera_pitch", self.pitch))
        self.yaw = float(info.get("camera_yaw", self.yaw))

    def act(self, obs: dict) -> np.ndarray:
        f = obs["frames"].astype(np.int16)  # (9, H, W): three RGB frames, newest last
        diff = np.abs(f[6:9] - f[3:6]).sum(axis=0)
        action = np.zeros(5, dtype=np.float32)
        action[3], action[4] = self.pitch / (np.pi / 2), self.yaw / np.pi
        if diff.max() < MIN_CHANGE:
            return action  # nothing moved: hold
        y, x = np.unravel_index(int(diff.argmax()), diff.shape)
        h, w = diff.shape
        u, v = (x - w / 2) / (w / 2), (y - h / 2) / (h / 2)  # in [-1, 1], right / down
        yaw = self.yaw - GAIN_CAMERA * u * np.pi / 4
        pitch = self.pitch - GAIN_CAMERA * v * np.pi / 8
        action[3] = np.clip(pitch / (np.pi / 2), -1, 1)
        action[4] = np.clip(yaw / np.pi, -1, 1)
        ahead = np.array([np.cos(yaw), np.sin(yaw)])
        action[:2] = GAIN_MOVE * max(v, 0.0) * ahead  # the lower it is seen, the faster
        return action

    def close(self) -> None:
        pass


def make_agent(env_config: dict, seed: int) -> ServoAgent:
    """The factory vreact calls: the env's settings (a dict) and the episode seed."""
    return ServoAgent(seed)
