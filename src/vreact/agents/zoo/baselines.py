"""The bounds: ``oracle``, the MPC upper bound (the paper's planner fed the object's true
future, :mod:`vreact.agents.oracle`; privileged by design), and the sanity baselines:
``still`` never moves, ``random`` acts uniformly at random (:mod:`vreact.agents.simple`)."""

from __future__ import annotations

from vreact.agents.options import AgentOptions, PlannerOptions
from vreact.agents.registry import AgentSpec, register_agent


def build_oracle(cfg: PlannerOptions, env_cfg, loaded=None):
    from vreact.agents.oracle import OracleAgent

    return OracleAgent(cfg, env_cfg)


def build_still(cfg: AgentOptions, env_cfg, loaded=None):
    from vreact.agents.simple import StillAgent

    return StillAgent()


def build_random(cfg: AgentOptions, env_cfg, loaded=None):
    from vreact.agents.simple import RandomAgent

    return RandomAgent(seed=cfg.seed)


register_agent(
    AgentSpec(
        "oracle",
        "MPC upper bound (oracle)",
        PlannerOptions,
        f"{__name__}:build_oracle",
        privileged=True,
    )
)
register_agent(AgentSpec("still", "Still (never moves)", AgentOptions, f"{__name__}:build_still"))
register_agent(AgentSpec("random", "Random actions", AgentOptions, f"{__name__}:build_random"))
