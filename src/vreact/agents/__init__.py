"""Agents: every method of the paper behind one interface (``vreact.agents.base.Agent``)."""

from __future__ import annotations

from vreact.agents.base import Agent, AgentConfig
from vreact.config import EnvConfig

AGENT_NAMES: tuple[str, ...] = ("oracle", "still", "random")


def make_agent(
    name: str, agent_cfg: AgentConfig | None = None, env_cfg: EnvConfig | None = None
) -> Agent:
    """Build agent ``name`` for an env configured by ``env_cfg``."""
    agent_cfg = agent_cfg or AgentConfig()
    env_cfg = env_cfg or EnvConfig()
    if name == "still":
        from vreact.agents.simple import StillAgent

        return StillAgent()
    if name == "random":
        from vreact.agents.simple import RandomAgent

        return RandomAgent(seed=agent_cfg.seed)
    if name == "oracle":
        from vreact.agents.oracle import OracleAgent

        return OracleAgent(agent_cfg, env_cfg)
    raise ValueError(f"unknown agent {name!r}; allowed: {', '.join(AGENT_NAMES)}")


__all__ = ["AGENT_NAMES", "Agent", "AgentConfig", "make_agent"]
