"""Shared machinery of the forecasting agents: forecast -> planner -> active camera.

A forecasting agent is composed of a forecast (its class's :meth:`ForecastingAgent.forecast`:
the object's positions at the next H steps), an action sampler and a planner, both chosen
by its config: the paper's MPC (:class:`vreact.plan.mpc.MPC`, with the uniform or a
learned sampler) for a :class:`~vreact.agents.options.PlannerOptions`, the long-horizon CEM
planner (:class:`vreact.plan.long_horizon.LongHorizonPlanner`) for a
:class:`~vreact.agents.options.LongPlannerOptions`. This class keeps the dead-reckoned
drone state (or reads proprioception when the env gives it), plans, and points the camera
at the forecast.
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np

from vreact.agents.base import Agent
from vreact.agents.long_defaults import LONG_DEFAULTS
from vreact.agents.options import LongPlannerOptions, PlannerOptions
from vreact.config import EnvConfig
from vreact.errors import UsageError
from vreact.plan.camera import active_camera_action
from vreact.plan.dynamics import DeadReckoning, DroneModel
from vreact.plan.long_horizon import LONG_COSTS, LongHorizonPlanner, LongPlanConfig
from vreact.plan.mpc import MPC, Plan
from vreact.plan.samplers import ActionSampler, make_sampler


class ForecastingAgent(Agent):
    # act() is prepare() -> the planner -> finish(), which a lockstep batch runs in halves
    # (vreact.agents.interface, Lockstep); a subclass that writes its own act() acts alone
    lockstep_halves = True

    def __init_subclass__(cls, **kw) -> None:
        super().__init_subclass__(**kw)
        if "act" in cls.__dict__:
            cls.lockstep_halves = False

    def __init__(
        self,
        agent_cfg: PlannerOptions,
        env_cfg: EnvConfig,
        sampler: ActionSampler | None = None,
        name: str | None = None,
    ):
        """``sampler``: the action sampler (None: the config's uniform or discrete one);
        ``name``: the agent's name where its class serves several agents."""
        if name is not None:
            self.name = name
        self.cfg, self.env_cfg = agent_cfg, env_cfg
        self.model = DroneModel.for_mobility(env_cfg.mobility, agent_cfg.position_model)
        self.sampler = sampler or make_sampler(
            agent_cfg.sampler, self.model.max_acceleration, agent_cfg.seed, agent_cfg.device
        )
        self.mpc = self.make_planner()
        self.dr = DeadReckoning(self.model)
        self.step_index = 0
        self.last_plan: Plan | None = None
        self.last_forecast: np.ndarray | None = None
        self._catchable: int | None = None  # leading forecast steps that can end in a catch

    @property
    def planner(self):
        """The planner :meth:`act` plans with (the lockstep batch plans between the halves)."""
        return self.mpc

    def make_planner(self):
        """The planner :meth:`act` calls (``plan(pos, vel, forecast, extras) -> Plan``),
        as the config asks: the long-horizon planner for long-planner options, else the
        paper's MPC with this agent's sampler."""
        c = self.cfg
        if isinstance(c, LongPlannerOptions):
            return LongHorizonPlanner(self.model, plan_config(self.name, c), c.seed, c.device)
        return MPC(self.model, self.sampler, c.n_samples, c.horizon, c.cost, c.height_offset)

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        if seed is not None:
            self.sampler.seed(seed)
        self.dr.reset()
        self.step_index = int(info.get("step", 0))
        self.last_plan = None
        self.last_forecast = None
        if isinstance(self.mpc, LongHorizonPlanner):  # forget the warm start; reseed
            self.mpc.reset(self.cfg.seed if seed is None else seed)

    def drone_state(self, obs: dict) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity): true with proprioception, dead-reckoned otherwise."""
        if "proprio" in obs:
            p = np.asarray(obs["proprio"], dtype=np.float64)
            return p[0:3], p[3:6]
        return self.dr.pos, self.dr.vel

    @abstractmethod
    def forecast(self, obs: dict) -> np.ndarray:
        """The object's positions at the next ``horizon`` steps, ``(H, 3)`` (drone-start frame)."""

    def plan_extras(self) -> dict:
        """What the planner and the sampler may read besides the forecast and the drone
        state: ``catchable`` (the long planner: leading forecast steps that can end in a
        catch) where the forecast set it; a learned sampler's inputs (agents/learned.py)."""
        return {} if self._catchable is None else {"catchable": self._catchable}

    def act(self, obs: dict) -> np.ndarray:
        pos, vel, fc, extras = self.prepare(obs)
        return self.finish(pos, vel, fc, self.mpc.plan(pos, vel, fc, extras))

    # act() in two halves around the planner, so a lockstep batch (agents/batch.py) can
    # plan B episodes between them
    def prepare(self, obs: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
        """(drone position, velocity, forecast (H, 3), planner extras) of this step."""
        pos, vel = self.drone_state(obs)
        fc = np.asarray(self.forecast(obs), dtype=np.float64).reshape(-1, 3)
        return pos, vel, fc, self.plan_extras()

    def finish(self, pos: np.ndarray, vel: np.ndarray, fc: np.ndarray, plan: Plan) -> np.ndarray:
        """The env action of ``plan``; advances the dead reckoning and the step count."""
        self.last_plan, self.last_forecast = plan, fc
        acc = self.model.clip(plan.acceleration)
        next_pos, _ = self.model.step(pos, vel, acc)
        self.dr.update(acc)
        self.step_index += 1
        cam = active_camera_action(fc[0], next_pos)
        action = np.concatenate([acc / self.model.max_acceleration, cam])
        return np.clip(action, -1.0, 1.0).astype(np.float32)


def plan_config(name: str, agent_cfg: LongPlannerOptions) -> LongPlanConfig:
    """The long-horizon planner's settings of agent ``name`` from ``agent_cfg`` (an option
    left None: the agent's val-chosen default, :data:`LONG_DEFAULTS`)."""
    if agent_cfg.cost not in LONG_COSTS:
        raise UsageError(
            f"{name} plans to the catch with cost {' / '.join(LONG_COSTS)}, not "
            f"{agent_cfg.cost!r} (the paper's MPC costs); pass --cost catch or build its "
            f"config with vreact.agents.default_config({name!r})"
        )
    d = LONG_DEFAULTS.get(name, LONG_DEFAULTS["oracle-long"])
    iters = d["iterations"] if agent_cfg.iterations is None else agent_cfg.iterations
    tw = d["time_weight"] if agent_cfg.time_weight is None else agent_cfg.time_weight
    uw = agent_cfg.uncertainty_weight
    uw = d.get("uncertainty_weight", 0.0) if uw is None else uw
    n = agent_cfg.n_samples
    fut, spread = getattr(agent_cfg, "futures", None), getattr(agent_cfg, "future_spread", None)
    return LongPlanConfig(
        futures=int(d.get("futures", 0) if fut is None else fut),
        future_spread=float(d.get("future_spread", 1.0) if spread is None else spread),
        horizon=agent_cfg.horizon,
        n_samples=n,
        iterations=iters,
        cost=agent_cfg.cost,
        time_weight=float(tw),
        uncertainty_weight=float(uw),
        n_elites=max(4, min(16, n // 8)),
        n_uniform=max(1, min(32, n // 8)),
    )
