"""Agents: every method of the paper behind one interface (:mod:`vreact.agents.interface`),
each registered with its own config next to its code (:mod:`vreact.agents.registry`,
:mod:`vreact.agents.zoo`); :func:`make_agent` builds any of them by name."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from vreact.agents.base import Agent
from vreact.agents.options import AgentOptions
from vreact.config import EnvConfig


def shipped_checkpoints() -> Path:
    """The folder of the shipped cpu-preset checkpoints (checkpoints/README.md says how they
    were made): package data ``vreact/checkpoints`` in an installed wheel (setup.py maps the
    repository's ``checkpoints/`` there), else ``checkpoints/`` of the source checkout."""
    packaged = resources.files("vreact").joinpath("checkpoints")
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parents[3] / "checkpoints"


CHECKPOINTS = shipped_checkpoints()
DEFAULT_RUNS = {
    "forecaster": CHECKPOINTS / "forecaster_cpu",
    "cpp": CHECKPOINTS / "cpp_cpu",
    "sampler": CHECKPOINTS / "sampler_cpu",
    "modelfree": CHECKPOINTS / "modelfree_cpu",
    "long_head": CHECKPOINTS / "long_head_cpu",
}


def default_config(name: str, **overrides) -> AgentOptions:
    """Agent ``name``'s config (its registered config class, :mod:`vreact.agents.registry`):
    its defaults (the paper's planner; the long-horizon agents' val-chosen settings),
    ``overrides`` winning; an option the agent does not have is refused by name. An agent
    from outside (a factory path or an entry point) takes :class:`AgentOptions`."""
    from vreact.agents import registry
    from vreact.agents.interface import is_external

    if name not in registry.names() and is_external(name):
        registry.refuse_foreign(name, overrides, AgentOptions)
        return AgentOptions(**overrides)
    return registry.config_for(name, **overrides)


def check_options(name: str, agent_cfg: AgentOptions) -> None:
    """Refuse a config that is not agent ``name``'s own (e.g. the oracle's planner config
    for ours-full, or a shipped agent's for an agent from outside): its options would sit
    in the records as if they had mattered, or be missing."""
    from vreact.agents import registry
    from vreact.agents.interface import is_external

    if name not in registry.names() and is_external(name):
        want: type = AgentOptions
    else:
        want = registry.get(name).config
    if type(agent_cfg) is not want:
        raise ValueError(
            f"agent {name} takes a {want.__name__}, not a {type(agent_cfg).__name__}; build "
            f"it with vreact.agents.default_config({name!r}, ...)"
        )


def make_agent(
    name: str,
    agent_cfg: AgentOptions | None = None,
    env_cfg: EnvConfig | None = None,
    loaded: dict | None = None,
) -> Agent:
    """Build agent ``name`` (a registered agent, a factory path ``pkg.module:factory`` or
    an entry point of ``vreact.agents``) for an env configured by ``env_cfg``. ``loaded``:
    a dict that keeps the networks this call loads and hands them to later calls given the
    same dict (agents built so share them: ``vreact.agents.batch.make_agents``)."""
    from vreact.agents import registry
    from vreact.agents.interface import is_external, make_external

    agent_cfg = agent_cfg if agent_cfg is not None else default_config(name)
    env_cfg = env_cfg or EnvConfig()
    if name not in registry.names() and is_external(name):
        check_options(name, agent_cfg)
        return make_external(name, agent_cfg, env_cfg)
    spec = registry.get(name)  # unknown names fail here, listing the agents
    check_options(name, agent_cfg)
    return spec.builder()(agent_cfg, env_cfg, loaded)


def __getattr__(attr: str):
    # derived from the registry on each access (agents registered later included)
    if attr == "AGENT_NAMES":
        from vreact.agents import registry

        return registry.names()
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")


__all__ = ["AGENT_NAMES", "Agent", "AgentOptions", "default_config", "make_agent"]
