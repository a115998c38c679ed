"""The agent registry: every agent of the project, each registered once, next to its code.

An agent is registered with :func:`register_agent` in a module of the package
:mod:`vreact.agents.zoo` (one module per agent family; the registry imports them all the
first time it is asked, so adding an agent is adding its module there)::

    @dataclass(frozen=True)
    class MyConfig(PlannerOptions):          # only the options this agent reads
        gain: float = arg(1.0, "my agent: the servo gain")

    register_agent(AgentSpec(
        name="my-agent", label="My agent", config=MyConfig,
        build="vreact.agents.zoo.my_agent:build",   # build(cfg, env_cfg, loaded) -> Agent
        roles=("forecaster",),                      # the model runs it loads, if any
    ))

Everything that names agents derives from here: :func:`vreact.agents.make_agent` and
:func:`vreact.agents.default_config`, ``vreact evaluate``'s options (the union of the
agents' config fields, each refused for an agent whose config lacks it), the experiments'
labels and model roles, the demo and the benchmark. The zoo modules import torch and the
world only inside their build functions, so listing agents (and building the command line)
loads neither.

Agents from outside the project (a factory path or an entry point,
:mod:`vreact.agents.interface`) are not registered here: they take :class:`AgentOptions`.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from vreact.agents.options import MODEL_OPTIONS, AgentOptions

ZOO = "vreact.agents.zoo"
# The model roles (``vreact.agents.DEFAULT_RUNS``) an agent may load.
ROLES = ("forecaster", "cpp", "sampler", "modelfree", "long_head")


@dataclass(frozen=True)
class AgentSpec:
    """One registered agent.

    ``name``: what ``--agent`` takes; ``label``: its name in tables and plots; ``config``:
    its config dataclass (a subclass of :class:`AgentOptions` with only the options it
    reads, their defaults its defaults); ``build``: ``"module:function"``, called as
    ``function(cfg, env_cfg, loaded)`` to build the agent (``loaded``: a dict that shares
    loaded networks between the agents of one lockstep batch); ``roles``: the model runs
    it loads, in order (:data:`ROLES`; its ``forecaster`` option names the first of
    ``forecaster`` / ``cpp``); ``privileged``: it reads the ground truth by design (the
    oracles), marked so wherever it is compared.
    """

    name: str
    label: str
    config: type
    build: str
    roles: tuple[str, ...] = ()
    privileged: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.config, type) and issubclass(self.config, AgentOptions)):
            raise TypeError(f"agent {self.name!r}: config must subclass AgentOptions")
        if not dataclasses.is_dataclass(self.config):
            raise TypeError(f"agent {self.name!r}: config must be a dataclass")
        bad = [r for r in self.roles if r not in ROLES]
        if bad:
            raise ValueError(f"agent {self.name!r}: unknown roles {bad}; allowed: {ROLES}")
        if ":" not in self.build:
            raise ValueError(f"agent {self.name!r}: build must be 'module:function'")

    @property
    def options(self) -> tuple[str, ...]:
        """The names of its options (its config's fields)."""
        return tuple(f.name for f in dataclasses.fields(self.config))

    def role_of(self, option: str) -> str | None:
        """The model role a model option (``forecaster``, ``sampler_run``, ``model``,
        ``long_head``) loads for this agent."""
        if option == "forecaster":
            return next((r for r in self.roles if r in ("forecaster", "cpp")), None)
        role = MODEL_OPTIONS.get(option)
        return role if role in self.roles else None

    def builder(self) -> Callable:
        module, _, fn = self.build.partition(":")
        return getattr(importlib.import_module(module), fn)


_SPECS: dict[str, AgentSpec] = {}
_loaded = False


def register_agent(spec: AgentSpec) -> AgentSpec:
    """Add ``spec`` to the registry (a second agent of the same name is refused, unless it
    is the same spec registered again, as a re-imported module does)."""
    old = _SPECS.get(spec.name)
    if old is not None and old != spec:
        raise ValueError(f"agent {spec.name!r} is registered twice ({old.build}, {spec.build})")
    _SPECS[spec.name] = spec
    return spec


def _load() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    zoo = importlib.import_module(ZOO)
    for info in sorted(pkgutil.iter_modules(zoo.__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{ZOO}.{info.name}")


def specs() -> dict[str, AgentSpec]:
    """Every registered agent, {name: spec}, in the zoo's order."""
    _load()
    return dict(_SPECS)


def names() -> tuple[str, ...]:
    return tuple(specs())


def get(name: str) -> AgentSpec:
    """The spec of agent ``name``; a ValueError listing the agents for an unknown one."""
    s = specs()
    if name not in s:
        raise ValueError(
            f"unknown agent {name!r}; allowed: {', '.join(s)}, or an agent of your own as "
            "package.module:factory (vreact.agents.interface)"
        )
    return s[name]


def labels() -> dict[str, str]:
    return {n: s.label for n, s in specs().items()}


def roles() -> dict[str, tuple[str, ...]]:
    return {n: s.roles for n, s in specs().items()}


def option_owners() -> dict[str, tuple[str, ...]]:
    """{option: the agents whose config has it}, options in first-registered order."""
    owners: dict[str, list[str]] = {}
    for n, s in specs().items():
        for o in s.options:
            owners.setdefault(o, []).append(n)
    return {o: tuple(ns) for o, ns in owners.items()}


def option_fields() -> dict[str, dataclasses.Field]:
    """{option: its field} (the first agent's that has it: its help and choices)."""
    out: dict[str, dataclasses.Field] = {}
    for s in specs().values():
        for f in dataclasses.fields(s.config):
            out.setdefault(f.name, f)
    return out


def refuse_foreign(name: str, options: dict[str, Any], config: type | None = None) -> None:
    """Refuse an option agent ``name`` would ignore (e.g. a sampler run for the oracle):
    it would sit in the records as if it had mattered."""
    have = {f.name for f in dataclasses.fields(config or get(name).config)}
    owners = option_owners()
    for key in options:
        if key not in have:
            who = owners.get(key)
            where = f"{', '.join(who)} only" if who else "no agent"
            raise ValueError(
                f"{key} applies to {where}, not {name}; drop --{key.replace('_', '-')}"
            )


def config_for(name: str, **overrides: Any) -> AgentOptions:
    """Agent ``name``'s config: its defaults, ``overrides`` winning; an option it does not
    have is refused by name (:func:`refuse_foreign`)."""
    cls = get(name).config
    refuse_foreign(name, overrides, cls)
    return cls(**overrides)


def from_record(name: str, recorded: dict) -> AgentOptions:
    """The config of a run's ``config.json`` ``agent_config`` (``recorded``) for agent
    ``name``. Runs recorded before the registry hold one shared set of fields for every
    agent; the fields this agent's config lacks were never read by it and are dropped,
    except a model run or option that was set (refused by name, as the evaluation would).
    A field of :data:`~vreact.agents.options.LEGACY_WHEN_ABSENT` that the record lacks
    takes the value it had before the field existed (``forward``: torch's own arithmetic)."""
    from vreact.agents.options import LEGACY_WHEN_ABSENT

    cls = get(name).config
    have = {f.name for f in dataclasses.fields(cls)}
    # a field whose default changed since: its absence means the value records had then
    legacy = {k: v for k, v in LEGACY_WHEN_ABSENT.items() if k in have and k not in recorded}
    return cls(**own_fields(cls, recorded, name, dropped=_LEGACY_SHARED), **legacy)


def own_fields(cls: type, recorded: dict, name: str, dropped: tuple = ()) -> dict:
    """The entries of ``recorded`` (a config recorded with one shared set of fields) that
    config class ``cls`` has. A field it lacks is dropped where it was unset (None) or is
    one of ``dropped`` (fields every agent recorded, read or not); one that was set is
    refused by name (:func:`refuse_foreign`, for agent ``name``)."""
    have = {f.name for f in dataclasses.fields(cls)}
    set_foreign = {
        k: v for k, v in recorded.items() if k not in have and k not in dropped and v is not None
    }
    refuse_foreign(name, set_foreign, cls)
    return {k: v for k, v in recorded.items() if k in have}


def normalized_record(name: str, recorded: dict) -> dict:
    """``recorded`` as this code records the same config (:func:`from_record`, then
    ``record()``): how a run started before the registry is compared on resume."""
    return from_record(name, recorded).record()


# The fields every agent's config.json held before the registry (one shared AgentConfig),
# whatever the agent read: for an agent without them they are dropped as recorded.
_LEGACY_SHARED = ("n_samples", "horizon", "cost", "height_offset", "sampler", "position_model")
_LEGACY_SHARED += ("seed", "device")


__all__ = [
    "ROLES",
    "AgentSpec",
    "config_for",
    "from_record",
    "get",
    "labels",
    "names",
    "normalized_record",
    "option_fields",
    "option_owners",
    "options_of",
    "own_fields",
    "refuse_foreign",
    "register_agent",
    "roles",
    "shared",
    "shared_config",
    "specs",
]


def shared(loaded: dict | None, key: tuple, fn: Callable[[], Any]) -> Any:
    """``fn()``, kept in ``loaded`` under ``key`` and reused by later calls given the same
    dict (the agents of one lockstep batch share their networks so)."""
    if loaded is None:
        return fn()
    if key not in loaded:
        loaded[key] = fn()
    return loaded[key]


def shared_config(name: str, **settings: Any) -> AgentOptions:
    """Agent ``name``'s config with those of ``settings`` it has; the others are dropped.
    For loops that give several agents one set of settings (an experiment's cells, a
    benchmark's N): a single agent's options go through :func:`config_for`, which refuses
    an option the agent does not have."""
    have = options_of(name)
    own = {k: v for k, v in settings.items() if k in have}
    return config_for(name, **own) if name in names() else AgentOptions(**own)


def options_of(name: str) -> tuple[str, ...]:
    """The options agent ``name`` has: its config's fields, or :class:`AgentOptions`'s for
    an agent from outside (a factory path or an entry point)."""
    if name in names():
        return get(name).options
    return tuple(f.name for f in dataclasses.fields(AgentOptions))
