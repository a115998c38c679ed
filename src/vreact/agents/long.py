"""Agents that plan all the way to the catch (beyond the paper; issue 18).

- ``oracle-long``: the oracle's perfect forecast (the throw's free flight, as
  :mod:`vreact.agents.oracle`) for the whole remaining flight, with the long-horizon
  planner (:mod:`vreact.plan.long_horizon`); the steps after the object first touches the
  floor are not catchable.
- ``ours-long``: pixels only: the shipped forecaster, its NME rollout over the long
  horizon (ballistic; the steps below the floor are not catchable), the same planner.

Their defaults (:data:`LONG_DEFAULTS`, chosen on the val split: docs/models.md, "Long-horizon
planning") are the one place the long agents' settings come from:
:func:`vreact.agents.default_config` applies them, and every other AgentConfig field keeps
its meaning (seed, device, position_model, forecaster, ...).
"""

from __future__ import annotations

import numpy as np

from vreact.agents.base import AgentConfig
from vreact.agents.learned import OursUniformAgent
from vreact.agents.oracle import OracleAgent, free_flight
from vreact.errors import UsageError
from vreact.plan.long_horizon import LONG_COSTS, LongHorizonPlanner, LongPlanConfig, catchable_steps
from vreact.task.rules import MAX_STEPS
from vreact.world.launcher import Throw

LONG_AGENTS = ("oracle-long", "ours-long")
# AgentConfig fields: horizon H (steps), n_samples per CEM iteration, CEM iterations, cost,
# time_weight (cost per s until the catch)
LONG_DEFAULTS: dict[str, dict] = {
    "oracle-long": {
        "horizon": 48,
        "n_samples": 256,
        "iterations": 3,
        "cost": "catch",
        "time_weight": 1.0,
    },
    "ours-long": {
        "horizon": 48,
        "n_samples": 256,
        "iterations": 3,
        "cost": "catch",
        "time_weight": 1.0,
    },
}


def plan_config(name: str, agent_cfg: AgentConfig) -> LongPlanConfig:
    """The planner settings of long agent ``name`` from ``agent_cfg`` (``iterations`` None:
    the agent's default)."""
    if agent_cfg.cost not in LONG_COSTS:
        raise UsageError(
            f"{name} plans to the catch with cost {' / '.join(LONG_COSTS)}, not "
            f"{agent_cfg.cost!r} (the paper's MPC costs); pass --cost catch or build its "
            f"config with vreact.agents.default_config({name!r})"
        )
    d = LONG_DEFAULTS[name]
    iters = d["iterations"] if agent_cfg.iterations is None else agent_cfg.iterations
    tw = d["time_weight"] if agent_cfg.time_weight is None else agent_cfg.time_weight
    n = agent_cfg.n_samples
    return LongPlanConfig(
        horizon=agent_cfg.horizon,
        n_samples=n,
        iterations=iters,
        cost=agent_cfg.cost,
        time_weight=float(tw),
        n_elites=max(4, min(16, n // 8)),
        n_uniform=max(1, min(32, n // 8)),
    )


class _LongMixin:
    """Swaps the paper's MPC for the long-horizon planner (a ForecastingAgent mixin)."""

    _catchable: int | None = None

    def make_planner(self) -> LongHorizonPlanner:
        cfg = plan_config(self.name, self.cfg)
        return LongHorizonPlanner(self.model, cfg, self.cfg.seed, self.cfg.device)

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        super().reset(obs, info, seed)
        self.mpc.reset(self.cfg.seed if seed is None else seed)

    def remaining_steps(self) -> int:
        return max(MAX_STEPS - self.step_index, 1)

    def plan_extras(self) -> dict:
        return {"catchable": self._catchable}


class OracleLongAgent(_LongMixin, OracleAgent):
    name = "oracle-long"

    def __init__(self, agent_cfg: AgentConfig, env_cfg):
        super().__init__(agent_cfg, env_cfg)
        self._landing: dict[Throw, int] = {}
        self.landing = MAX_STEPS + 1

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        throw = Throw.from_dict(info["throw"])
        if throw not in self._cache:
            if len(self._cache) > 256:
                self._cache.clear()
                self._landing.clear()
            self._cache[throw], self._landing[throw] = free_flight(self._world, throw)
        self.landing = self._landing.get(throw, MAX_STEPS + 1)
        super().reset(obs, info, seed)

    def forecast(self, obs: dict) -> np.ndarray:
        k = self.step_index
        self._catchable = min(self.landing, MAX_STEPS) - k
        return super().forecast(obs)


class OursLongAgent(_LongMixin, OursUniformAgent):
    name = "ours-long"

    def __init__(self, agent_cfg: AgentConfig, env_cfg, forecaster):
        super().__init__(agent_cfg, env_cfg, forecaster)

    def forecast(self, obs: dict) -> np.ndarray:
        fc = super().forecast(obs)
        self._catchable = min(catchable_steps(fc), self.remaining_steps())
        return fc
