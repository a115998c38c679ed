"""Agents: every method of the paper behind one interface (``vreact.agents.base.Agent``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from vreact.agents.base import Agent, AgentConfig
from vreact.config import EnvConfig

AGENT_NAMES: tuple[str, ...] = (
    "oracle",
    "still",
    "random",
    "ours-uniform",
    "cpp",
    "cpp-kf",
    "me-uniform",
    "ours-full",
    "modelfree",
    "oracle-long",
    "ours-long",
)
LEARNED = {
    "ours-uniform": "forecaster",
    "ours-full": "forecaster",
    "me-uniform": "forecaster",
    "cpp": "cpp",
    "cpp-kf": "cpp",
    "ours-long": "forecaster",
}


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


def default_config(name: str, **overrides) -> AgentConfig:
    """Agent ``name``'s AgentConfig: AgentConfig's defaults (the paper's planner), except for
    the long-horizon agents, whose val-chosen planner settings come from
    ``vreact.agents.long.LONG_DEFAULTS``; ``overrides`` (AgentConfig fields) win."""
    from vreact.agents.long import LONG_DEFAULTS

    return AgentConfig(**{**LONG_DEFAULTS.get(name, {}), **overrides})


_LONG = ("oracle-long", "ours-long")
# The AgentConfig fields (None: unset) that only some agents read -> those agents.
OPTION_OWNERS = {
    "iterations": _LONG,
    "time_weight": _LONG,
    "uncertainty_weight": _LONG,
    "fit_window": ("ours-long",),
    "long_head": ("ours-long",),
    "camera_aim": ("ours-long",),
    "forecaster": tuple(LEARNED),
    "sampler_run": ("ours-full",),
    "policy_samples": ("ours-full",),
    "model": ("modelfree",),
}


def check_options(name: str, agent_cfg: AgentConfig) -> None:
    """Refuse an option that agent ``name`` would ignore (e.g. a sampler run for the
    oracle, or any shipped agent's model for an agent from outside): it would sit in the
    records as if it had mattered."""
    for key, owners in OPTION_OWNERS.items():
        if getattr(agent_cfg, key) is not None and name not in owners:
            raise ValueError(
                f"{key} applies to {', '.join(owners)} only, not "
                f"{name}; drop --{key.replace('_', '-')}"
            )


def make_agent(
    name: str,
    agent_cfg: AgentConfig | None = None,
    env_cfg: EnvConfig | None = None,
    loaded: dict | None = None,
) -> Agent:
    """Build agent ``name`` for an env configured by ``env_cfg``. ``loaded``: a dict that
    keeps the networks this call loads and hands them to later calls given the same dict
    (agents built so share them: ``vreact.agents.batch.make_agents``)."""
    loaded = {} if loaded is None else loaded

    def load(key: tuple, fn):
        if key not in loaded:
            loaded[key] = fn()
        return loaded[key]

    agent_cfg = agent_cfg or default_config(name)
    env_cfg = env_cfg or EnvConfig()
    check_options(name, agent_cfg)
    from vreact.agents.interface import is_external, make_external

    if name not in AGENT_NAMES and is_external(name):  # pkg.module:factory, an entry point
        return make_external(name, agent_cfg, env_cfg)
    if name == "oracle-long":
        from vreact.agents.long import OracleLongAgent

        return OracleLongAgent(agent_cfg, env_cfg)
    if name == "still":
        from vreact.agents.simple import StillAgent

        return StillAgent()
    if name == "random":
        from vreact.agents.simple import RandomAgent

        return RandomAgent(seed=agent_cfg.seed)
    if name == "oracle":
        from vreact.agents.oracle import OracleAgent

        return OracleAgent(agent_cfg, env_cfg)
    if name == "modelfree":
        from vreact.agents.modelfree import ModelFreeAgent

        run = Path(agent_cfg.model) if agent_cfg.model else DEFAULT_RUNS["modelfree"]
        return ModelFreeAgent(agent_cfg, env_cfg, run)
    if name in LEARNED:
        from vreact.agents import learned
        from vreact.forecast.checkpoint import load_forecaster
        from vreact.forecast.inference import inference_form

        run = Path(agent_cfg.forecaster) if agent_cfg.forecaster else DEFAULT_RUNS[LEARNED[name]]
        net = load(
            ("forecaster", str(run)), lambda: inference_form(load_forecaster(run, device="cpu"))
        )
        wants_cpp = LEARNED[name] == "cpp"
        if wants_cpp != (net.cfg.heads == ("position",)):
            kind = (
                "a current-position predictor (heads: position)"
                if wants_cpp
                else "a full forecaster"
            )
            raise ValueError(f"agent {name} needs {kind}, but {run} has heads {net.cfg.heads}")
        if name == "ours-full":
            from vreact.plan.learned_sampler import load_sampler, trained_n_samples

            srun = Path(agent_cfg.sampler_run) if agent_cfg.sampler_run else DEFAULT_RUNS["sampler"]
            policy = load(
                ("sampler", str(srun), agent_cfg.device),
                lambda: load_sampler(srun, device=agent_cfg.device),
            )
            return learned.OursFullAgent(
                agent_cfg, env_cfg, net, policy, trained_n_samples=trained_n_samples(srun)
            )
        if name == "ours-long":
            from vreact.agents.long import LONG_DEFAULTS, OursLongAgent

            lh = agent_cfg.long_head or LONG_DEFAULTS["ours-long"]["long_head"]
            head = {"none": None, "shipped": DEFAULT_RUNS["long_head"]}.get(lh, Path(lh))
            return OursLongAgent(agent_cfg, env_cfg, net, head)
        cls = {
            "ours-uniform": learned.OursUniformAgent,
            "me-uniform": learned.MEUniformAgent,
            "cpp": learned.CPPAgent,
            "cpp-kf": learned.CPPKalmanAgent,
        }[name]
        if name == "cpp-kf" and (run / learned.KF_STATS).is_file():
            import json

            stats = json.loads((run / learned.KF_STATS).read_text())
            return cls(
                agent_cfg,
                env_cfg,
                net,
                process_std=float(stats["process_std"]),
                mean_displacement=stats["mean_displacement"],
                measurement_var=float(stats.get("measurement_var", learned.KF_MEASUREMENT_VAR)),
            )
        return cls(agent_cfg, env_cfg, net)
    raise ValueError(
        f"unknown agent {name!r}; allowed: {', '.join(AGENT_NAMES)}, or an agent of your own "
        "as package.module:factory (vreact.agents.interface)"
    )


__all__ = ["AGENT_NAMES", "Agent", "AgentConfig", "default_config", "make_agent"]
