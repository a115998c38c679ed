"""Action samplers: where the MPC's N candidate sequences come from.

A sampler returns accelerations in m/s^2 inside the action box, laid out component-major,
``(H, 3, N)``: step, axis, sample (contiguous along the N samples, which makes the MPC's
rollout a few large vector operations). The MPC only calls :meth:`ActionSampler.sample`,
so a learned sampler (a policy conditioned on the forecast and the drone state, given in
``context``) plugs in without touching the MPC.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import torch

N_LEVELS = 21  # the release's discrete sampler: 21 velocity changes per axis per step


@dataclass
class PlanContext:
    """What a sampler may condition on (drone-start frame, m, m/s)."""

    drone_position: torch.Tensor
    drone_velocity: torch.Tensor
    forecast: torch.Tensor  # (H, 3) object positions
    extras: dict = field(default_factory=dict)  # e.g. the forecaster's features r_t


class ActionSampler(ABC):
    def __init__(self, max_acceleration: float, seed: int = 0, device: str = "cpu"):
        self.max_acceleration = float(max_acceleration)
        self.device = torch.device(device)
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(int(seed))

    def seed(self, seed: int) -> None:
        self.generator.manual_seed(int(seed) % (2**63))

    @abstractmethod
    def sample(self, n: int, horizon: int, context: PlanContext) -> torch.Tensor:
        """``(horizon, 3, n)`` accelerations (m/s^2)."""


class UniformSampler(ActionSampler):
    """Each acceleration component uniform in [-a_max, a_max]."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self._buf: torch.Tensor | None = None

    def sample(self, n: int, horizon: int, context: PlanContext) -> torch.Tensor:
        if self._buf is None or self._buf.shape != (horizon, 3, n):
            self._buf = torch.empty((horizon, 3, n), device=self.device)
        self._buf.uniform_(-self.max_acceleration, self.max_acceleration, generator=self.generator)
        return self._buf


class DiscreteSampler(ActionSampler):
    """The release's variant: each component one of 21 evenly spaced levels in the box
    (velocity changes of -0.5 .. 0.5 m/s per 0.02 s step at full mobility)."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.levels = torch.linspace(
            -self.max_acceleration, self.max_acceleration, N_LEVELS, device=self.device
        )

    def sample(self, n: int, horizon: int, context: PlanContext) -> torch.Tensor:
        idx = torch.randint(
            0, N_LEVELS, (horizon, 3, n), generator=self.generator, device=self.device
        )
        return self.levels[idx]


def make_sampler(
    name: str, max_acceleration: float, seed: int = 0, device: str = "cpu"
) -> ActionSampler:
    if name == "uniform":
        return UniformSampler(max_acceleration, seed, device)
    if name == "discrete":
        return DiscreteSampler(max_acceleration, seed, device)
    raise ValueError(f"unknown sampler {name!r}; allowed: uniform, discrete")
