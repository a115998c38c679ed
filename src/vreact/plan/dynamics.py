"""The planner's model of the drone: point mass, commanded acceleration, speed cap.

``d_{k+1} = d_k + v_k dt + c a_k dt^2``, ``v_{k+1} = v_k + a_k dt``. With ``c = 0`` this is
the paper's model (``position_model="euler"``); the default ``"exact"`` uses
``c = (n + 1) / (2 n)`` for the ``n = 10`` semi-implicit physics substeps the environment
integrates per control step, so dead reckoning matches the simulator exactly in free flight.
Units: m, m/s, m/s^2, s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from vreact.world.drone import MAX_ACCELERATION, MAX_SPEED
from vreact.world.scene import CONTROL_TIMESTEP, N_SUBSTEPS


@dataclass(frozen=True)
class DroneModel:
    dt: float = CONTROL_TIMESTEP  # s
    max_acceleration: float = MAX_ACCELERATION  # m/s^2 per axis (times mobility)
    max_speed: float = MAX_SPEED  # m/s
    position_model: str = "exact"

    @classmethod
    def for_mobility(cls, mobility: float, position_model: str = "exact") -> DroneModel:
        return cls(max_acceleration=MAX_ACCELERATION * mobility, position_model=position_model)

    @property
    def c(self) -> float:
        """Weight of ``a dt^2`` in the position update."""
        return (N_SUBSTEPS + 1) / (2 * N_SUBSTEPS) if self.position_model == "exact" else 0.0

    def clip(self, acc: np.ndarray) -> np.ndarray:
        return np.clip(acc, -self.max_acceleration, self.max_acceleration)

    def step(
        self, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """One control step (numpy); the acceleration is clipped, the speed capped."""
        a = self.clip(np.asarray(acc, dtype=np.float64))
        new_pos = pos + vel * self.dt + self.c * a * self.dt**2
        new_vel = vel + a * self.dt
        speed = float(np.linalg.norm(new_vel))
        if speed > self.max_speed:
            new_vel = new_vel * (self.max_speed / speed)
        return new_pos, new_vel

    def rollout(self, pos: torch.Tensor, vel: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Positions after each of the H steps, ``(N, H, 3)``, for ``actions`` ``(N, H, 3)``
        from ``pos``/``vel`` ``(3,)``; closed form with cumulative sums (no Python loop).

        The speed cap is not applied inside the horizon (it binds only after ~0.9 s of full
        diagonal throttle, beyond any horizon the planner uses).
        """
        acc_sum = torch.cumsum(actions, dim=1)  # A_k = sum_{j<=k} a_j
        vel_before = vel + self.dt * (acc_sum - actions)  # v_k for k = 0..H-1
        return pos + self.dt * torch.cumsum(vel_before, dim=1) + (self.c * self.dt**2) * acc_sum


class DeadReckoning:
    """The agent's estimate of its own state, integrated from its own commands."""

    def __init__(self, model: DroneModel):
        self.model = model
        self.reset()

    def reset(self, pos: np.ndarray | None = None, vel: np.ndarray | None = None) -> None:
        self.pos = np.zeros(3) if pos is None else np.asarray(pos, dtype=np.float64).copy()
        self.vel = np.zeros(3) if vel is None else np.asarray(vel, dtype=np.float64).copy()
        self.acc = np.zeros(3)

    def update(self, acc: np.ndarray) -> None:
        self.acc = self.model.clip(np.asarray(acc, dtype=np.float64))
        self.pos, self.vel = self.model.step(self.pos, self.vel, self.acc)
