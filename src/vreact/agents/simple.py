"""Sanity agents: ``still`` never moves, ``random`` acts uniformly at random."""

from __future__ import annotations

import numpy as np

from vreact.agents.base import Agent


class StillAgent(Agent):
    """Holds still with the camera straight ahead: success should be ~0%."""

    name = "still"

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        pass

    def act(self, obs: dict) -> np.ndarray:
        return np.zeros(5, dtype=np.float32)


class RandomAgent(Agent):
    """Uniform random accelerations and camera angles."""

    name = "random"

    def __init__(self, seed: int = 0):
        self._rng = np.random.default_rng(seed)

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        if seed is not None:
            self._rng = np.random.default_rng(seed)

    def act(self, obs: dict) -> np.ndarray:
        return self._rng.uniform(-1.0, 1.0, 5).astype(np.float32)
