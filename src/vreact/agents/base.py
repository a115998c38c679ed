"""The base class of the shipped agents (the interface itself: :mod:`vreact.agents.interface`;
their configs: :mod:`vreact.agents.options`)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Agent(ABC):
    """``reset(obs, info)`` at the start of an episode (``info`` is the env's reset info:
    an agent may use only what the method is allowed to know, e.g. the oracle reads the
    throw), then ``act(obs) -> action`` once per step: a float32 array of 5 entries in
    [-1, 1] (acceleration x3, camera pitch, yaw), as ``DroneCatchEnv`` takes it."""

    name: str = "agent"

    @abstractmethod
    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None: ...

    @abstractmethod
    def act(self, obs: dict) -> np.ndarray: ...

    def observe(self, info: dict) -> None:  # noqa: B027 - optional hook
        """Called by the evaluation harness after every step with the env's info, for
        logging only (e.g. forecast errors against the truth); never used to act."""

    def episode_stats(self) -> dict:
        """Per-episode extras for the evaluation log (e.g. forecast errors); {} by default."""
        return {}

    def close(self) -> None:  # noqa: B027 - optional hook
        pass
