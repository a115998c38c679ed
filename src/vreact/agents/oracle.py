"""The MPC upper bound: a perfect forecast plus the uniform sampler.

The perfect forecast is the object's true future: the same throw rolled out once, offline,
in a private copy of the world with the drone out of the way (its geoms do not collide),
recorded at every control step and cached per throw.
"""

from __future__ import annotations

import numpy as np

from vreact.agents.mpc_agent import ForecastingAgent
from vreact.agents.options import PlannerOptions
from vreact.config import EnvConfig
from vreact.task.freeflight import free_flight as task_free_flight
from vreact.task.rules import MAX_STEPS
from vreact.task.throws import Throw
from vreact.world.mujoco_world import MujocoWorld


def free_trajectory(world: MujocoWorld, throw: Throw, steps: int = MAX_STEPS) -> np.ndarray:
    """Object positions (drone-start frame) at control steps 0..steps with no drone in the
    room, ``(steps + 1, 3)``."""
    return free_flight(world, throw, steps)[0]


def free_flight(world: MujocoWorld, throw: Throw, steps: int = MAX_STEPS) -> tuple[np.ndarray, int]:
    """:func:`free_trajectory` and the control step in which the object first touches the
    floor (``steps + 1`` if it does not within ``steps``): the task's
    :func:`vreact.task.freeflight.free_flight`."""
    flight = task_free_flight(world, throw, steps)
    return flight.trajectory, flight.landing


class OracleAgent(ForecastingAgent):
    """The throw's free flight as the forecast, with the planner of its config: the paper's
    MPC (``oracle``) or the long-horizon planner (``oracle-long``, which also knows the
    step the object lands: the steps after it are not catchable)."""

    name = "oracle"

    def __init__(self, agent_cfg: PlannerOptions, env_cfg: EnvConfig, name: str | None = None):
        super().__init__(agent_cfg, env_cfg, name=name)
        self._world = MujocoWorld(launch_tau=env_cfg.launch_tau)
        self._cache: dict[Throw, tuple[np.ndarray, int]] = {}
        self.trajectory: np.ndarray | None = None
        self.landing = MAX_STEPS + 1

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        throw = Throw.from_dict(info["throw"])
        if throw not in self._cache:
            if len(self._cache) > 256:
                self._cache.clear()
            self._cache[throw] = free_flight(self._world, throw)
        self.trajectory, self.landing = self._cache[throw]
        super().reset(obs, info, seed)

    def forecast(self, obs: dict) -> np.ndarray:
        assert self.trajectory is not None, "call reset() first"
        k = self.step_index
        self._catchable = min(self.landing, MAX_STEPS) - k
        idx = np.clip(np.arange(k + 1, k + 1 + self.cfg.horizon), 0, len(self.trajectory) - 1)
        return self.trajectory[idx]

    def close(self) -> None:
        self._world.close()
