"""``modelfree``: the model-free baseline (A2C/A3C or PPO from pixels, ``vreact train
modelfree``; :mod:`vreact.agents.modelfree`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vreact.agents.options import AgentOptions
from vreact.agents.registry import AgentSpec, register_agent
from vreact.configs.base import arg


@dataclass(frozen=True)
class ModelFreeAgentConfig(AgentOptions):
    """modelfree: ``model``, the policy's run directory (None: the shipped one)."""

    model: str | None = arg(
        None, "model-free policy run directory (modelfree; default: checkpoints/)"
    )


def build_modelfree(cfg: ModelFreeAgentConfig, env_cfg, loaded=None):
    from vreact.agents import DEFAULT_RUNS
    from vreact.agents.modelfree import ModelFreeAgent

    run = Path(cfg.model) if cfg.model else DEFAULT_RUNS["modelfree"]
    return ModelFreeAgent(cfg, env_cfg, run)


register_agent(
    AgentSpec(
        "modelfree",
        "Model-free",
        ModelFreeAgentConfig,
        f"{__name__}:build_modelfree",
        roles=("modelfree",),
    )
)
