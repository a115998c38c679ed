"""``modelfree``: the model-free baseline (A2C/A3C or PPO from pixels, trained by
``vreact train modelfree``) acting with its deterministic policy (the Gaussian's mean,
clipped to [-1, 1]) from the 3 stacked ego frames only."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from vreact.agents.base import Agent
from vreact.agents.options import AgentOptions
from vreact.config import EnvConfig


class ModelFreeAgent(Agent):
    """Acts from ``obs["frames"]`` alone with the policy saved in ``run_dir``."""

    name = "modelfree"

    def __init__(self, agent_cfg: AgentOptions, env_cfg: EnvConfig, run_dir: str | Path):
        from vreact.modelfree.policy import load_policy

        self.agent_cfg, self.env_cfg, self.run_dir = agent_cfg, env_cfg, Path(run_dir)
        # load_policy refuses a policy trained at another image size than the env's
        self.policy, self.cfg = load_policy(self.run_dir, env_cfg, device=agent_cfg.device)
        self._shape = (9, env_cfg.image_size, env_cfg.image_size)

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        pass  # the policy is feed-forward: no state between steps

    def act(self, obs: dict) -> np.ndarray:
        frames = np.asarray(obs["frames"])
        if frames.shape != self._shape or frames.dtype != np.uint8:
            raise ValueError(
                f"modelfree agent expects uint8 frames of shape {self._shape}, got "
                f"{frames.dtype} {frames.shape}"
            )
        with torch.no_grad():
            action, _ = self.policy.predict({"frames": frames}, deterministic=True)
        return np.clip(np.asarray(action, dtype=np.float32).reshape(5), -1.0, 1.0)
