"""The agent interface, and agents brought from outside the project.

**An agent** is an object with these methods (the shipped agents implement them through
:class:`vreact.agents.base.Agent`)::

    reset(obs, info, seed=None) -> None   # a new episode; obs as the env's reset returns it
    act(obs) -> action                    # 5 numbers in [-1, 1]: acceleration x, y, z (x 25
                                          #   m/s^2 x mobility), camera pitch (x pi/2), yaw (x pi)
    close() -> None                       # release what it holds
    observe(info) -> None                 # optional: the facts of the step just taken

``obs`` is the env's observation (``frames``: the last 3 ego RGB frames, channels first,
uint8; ``proprio`` where the env has proprioception on).

**Lockstep (optional).** Lockstep evaluation (``--batch-size B``,
:class:`vreact.agents.batch.BatchedAgent`) steps B episodes together. It calls each
agent's ``act`` in turn, except where an agent offers these optional methods, which let one
network forward serve the whole batch::

    forward_request(obs) -> (network, input rows) | None  # a forward this step needs
    prefetch(output row) -> None          # that forward's row, computed in the batch
    lockstep_halves = True                # act(obs) is finish(*prepare(obs)[:3], plan):
    prepare(obs) -> (position, velocity, forecast, extras)
    planner                               # .context(*prepared), .plan_context(context),
                                          #   optional .forward_request(context)
    finish(position, velocity, forecast, plan) -> action

Rows are computed by an exact batched forward (:func:`vreact.forecast.batch_exact`), so
the records do not depend on B. The shipped forecasting agents implement them; a subclass
that writes its own ``act`` acts alone (``lockstep_halves`` turns False by itself).

**An agent from outside** is named by a factory path, ``package.module:factory``, or by the
name of an entry point of the group :data:`ENTRY_POINT_GROUP` (``vreact.agents``) of an
installed package, wherever a command takes ``--agent`` (evaluate, experiment cells, demo,
compare, benchmark). The factory is called as ``factory(env_config, seed)`` (``env_config``:
the env's settings as a dict, e.g. ``image_size``, ``mobility``, ``camera_mode``) and
returns an agent. It gets only what a real agent may see: the observation, and of the env's
``info`` only :data:`PUBLIC_INFO` (the step count and the drone's own state: what a drone
knows from its IMU and gimbal), never the object's state, the throw, its category, the
collisions or the outcome. The shipped learned agents read privileged facts only as
training targets, and the oracles by design (they are marked privileged wherever they are
compared). Each action is checked: 5 finite numbers, or a clear error naming the agent, and
nothing of the episode is recorded."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from importlib import metadata

import numpy as np

from vreact.agents.base import Agent
from vreact.errors import UsageError

ENTRY_POINT_GROUP = "vreact.agents"
# the env's info keys an agent from outside sees: the step count and the drone's own state
PUBLIC_INFO = (
    "step",
    "drone_position",
    "drone_velocity",
    "drone_acceleration",
    "camera_pitch",
    "camera_yaw",
)
ACTION_SIZE = 5


def public(info: dict) -> dict:
    """The facts of ``info`` an agent from outside may see (:data:`PUBLIC_INFO`)."""
    return {k: info[k] for k in PUBLIC_INFO if k in info}


def entry_points() -> dict[str, metadata.EntryPoint]:
    """The agents installed packages register ({name: entry point})."""
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def is_external(name: str) -> bool:
    """Whether ``name`` names an agent from outside: a factory path or an entry point."""
    return isinstance(name, str) and (":" in name or name in entry_points())


def load_factory(name: str) -> Callable:
    """The factory ``name`` names; a clear error naming it when it cannot be imported."""
    eps = entry_points()
    if name in eps:
        try:
            return eps[name].load()
        except Exception as e:  # noqa: BLE001 - a broken plug-in is the user's to fix
            raise UsageError(
                f"agent {name!r}: its entry point ({eps[name].value}) does not load "
                f"({type(e).__name__}: {e}); reinstall the package that registers it"
            ) from None
    module, _, attr = name.partition(":")
    if not module or not attr:
        raise UsageError(f"agent {name!r}: a factory path is package.module:factory")
    try:
        mod = importlib.import_module(module)
    except Exception as e:  # noqa: BLE001
        raise UsageError(
            f"agent {name!r}: module {module!r} does not import ({type(e).__name__}: {e}); "
            "install it, or put its folder on PYTHONPATH"
        ) from None
    fn = getattr(mod, attr, None)
    if not callable(fn):
        raise UsageError(f"agent {name!r}: {module} has no callable {attr!r}")
    return fn


class ExternalAgent(Agent):
    """An agent from outside behind the checks of the interface (see the module
    docstring): public facts in, checked actions out."""

    def __init__(self, name: str, inner, env_cfg) -> None:
        missing = [m for m in ("reset", "act") if not callable(getattr(inner, m, None))]
        if missing:
            raise UsageError(
                f"agent {name!r}: its factory returned {type(inner).__name__}, which has no "
                f"{' / '.join(missing)}; return an object with reset(obs, info, seed) and "
                "act(obs) (vreact.agents.interface)"
            )
        self.name, self.inner = name, inner

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        self.inner.reset(obs, public(info), seed=seed)

    def observe(self, info: dict) -> None:
        if callable(getattr(self.inner, "observe", None)):
            self.inner.observe(public(info))

    def act(self, obs: dict) -> np.ndarray:
        a = self.inner.act(obs)
        try:
            arr = np.asarray(a, dtype=np.float32).reshape(-1)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.shape != (ACTION_SIZE,):
            shape = None if arr is None else tuple(np.shape(a))
            raise UsageError(
                f"agent {self.name!r} returned an action of shape {shape} ({type(a).__name__}); "
                f"act(obs) must return {ACTION_SIZE} numbers in [-1, 1]"
            )
        if not np.isfinite(arr).all():
            raise UsageError(
                f"agent {self.name!r} returned a non-finite action {arr.tolist()}; act(obs) "
                f"must return {ACTION_SIZE} finite numbers in [-1, 1]"
            )
        return np.clip(arr, -1.0, 1.0)

    def close(self) -> None:
        if callable(getattr(self.inner, "close", None)):
            self.inner.close()


def make_external(name: str, agent_cfg, env_cfg) -> ExternalAgent:
    """Build the agent from outside ``name`` for ``env_cfg`` (seed: ``agent_cfg.seed``)."""
    import dataclasses

    factory = load_factory(name)
    env = dataclasses.asdict(env_cfg)
    try:
        inner = factory(env, int(agent_cfg.seed))
    except UsageError:
        raise
    except Exception as e:  # noqa: BLE001
        raise UsageError(f"agent {name!r}: its factory failed ({type(e).__name__}: {e})") from None
    if inner is None:
        raise UsageError(f"agent {name!r}: its factory returned None, not an agent")
    return ExternalAgent(name, inner, env_cfg)
