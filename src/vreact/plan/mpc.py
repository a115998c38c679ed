"""Model-predictive control: sample N action sequences, roll them out, keep the cheapest.

Cost of a sequence = sum over the H steps of the distance (L1 or L2) between the predicted
drone position and the forecast object position lowered by ``height_offset`` (so the
basket, on top of the drone, meets the object). The first action of the cheapest sequence
is executed; the planner re-plans every step. Fully vectorized in torch (CPU or GPU).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from vreact.plan.dynamics import DroneModel
from vreact.plan.samplers import ActionSampler, PlanContext


@dataclass
class Plan:
    acceleration: np.ndarray  # (3,) m/s^2, the first action of the best sequence
    sequence: np.ndarray  # (H, 3) the best sequence
    positions: np.ndarray  # (H, 3) its predicted drone positions
    cost: float


class MPC:
    def __init__(
        self,
        model: DroneModel,
        sampler: ActionSampler,
        n_samples: int,
        horizon: int,
        cost: str = "l1",
        height_offset: float = 0.17,
    ):
        if n_samples < 1 or horizon < 1:
            raise ValueError(f"need n_samples >= 1 and horizon >= 1, got {n_samples}, {horizon}")
        if cost not in ("l1", "l2"):
            raise ValueError(f"unknown cost {cost!r}; allowed: l1, l2")
        self.model, self.sampler = model, sampler
        self.n_samples, self.horizon, self.cost = int(n_samples), int(horizon), cost
        self.height_offset = float(height_offset)
        self.device = sampler.device

    def _best(
        self, pos: torch.Tensor, vel: torch.Tensor, forecast: torch.Tensor, actions: torch.Tensor
    ) -> tuple[float, int]:
        """Roll all N sequences out at once and return (cost, index) of the cheapest.

        One pass over the H steps, each a handful of in-place vector operations over the
        ``3 x N`` layout (no loop over samples, no re-sampling or concatenation)."""
        dt, c = self.model.dt, self.model.c
        n = actions.shape[2]
        target = forecast.clone()
        target[:, 2] -= self.height_offset
        p = pos[:, None].expand(3, n).clone()  # position d_k
        v = vel[:, None].expand(3, n).clone()  # velocity v_k
        cost = torch.zeros(n, device=actions.device)
        tmp = torch.empty_like(p)
        for k in range(self.horizon):
            a = actions[k]
            p.add_(v, alpha=dt).add_(a, alpha=c * dt * dt)  # d_{k+1} = d_k + v_k dt + c a_k dt^2
            v.add_(a, alpha=dt)  # v_{k+1} = v_k + a_k dt
            torch.sub(p, target[k][:, None], out=tmp)
            if self.cost == "l1":
                cost.add_(tmp.abs_().sum(dim=0))
            else:
                cost.add_(torch.linalg.vector_norm(tmp, dim=0))
        best = int(torch.argmin(cost))
        return float(cost[best]), best

    def plan(
        self,
        drone_position: np.ndarray,
        drone_velocity: np.ndarray,
        forecast: np.ndarray,
        extras: dict | None = None,
    ) -> Plan:
        """``forecast``: the object's positions at the next H steps, ``(H, 3)`` (m)."""
        return self.plan_context(self.context(drone_position, drone_velocity, forecast, extras))

    def context(
        self,
        drone_position: np.ndarray,
        drone_velocity: np.ndarray,
        forecast: np.ndarray,
        extras: dict | None = None,
    ) -> PlanContext:
        """What :meth:`plan` plans from, as the sampler sees it (float32 tensors)."""
        f = np.asarray(forecast, dtype=np.float32).reshape(-1, 3)
        if f.shape[0] < self.horizon:
            f = np.concatenate([f, np.repeat(f[-1:], self.horizon - f.shape[0], axis=0)])
        pos = torch.as_tensor(np.asarray(drone_position, dtype=np.float32), device=self.device)
        vel = torch.as_tensor(np.asarray(drone_velocity, dtype=np.float32), device=self.device)
        fc = torch.as_tensor(f[: self.horizon], device=self.device)
        return PlanContext(pos, vel, fc, extras or {})

    def forward_request(self, ctx: PlanContext):
        """The network forward the planning of ``ctx`` needs, as ``(network, sampler)``:
        a learned sampler's policy (a lockstep batch runs it once for the planners that
        share it and hands each sampler its row, :func:`prefetch_distributions`); None for
        a sampler without a network."""
        policy = getattr(self.sampler, "policy", None)
        if policy is None or not callable(getattr(self.sampler, "prefetch", None)):
            return None
        return policy, self.sampler

    def plan_context(self, ctx: PlanContext) -> Plan:
        """:meth:`plan` from a :meth:`context`."""
        pos, vel, fc = ctx.drone_position, ctx.drone_velocity, ctx.forecast
        with torch.inference_mode():
            actions = self.sampler.sample(self.n_samples, self.horizon, ctx)  # (H, 3, N)
            cost, best = self._best(pos, vel, fc, actions)
            seq = actions[:, :, best].cpu().numpy().astype(np.float64)  # (H, 3)
            traj = self.model.rollout(pos, vel, actions[:, :, best][None])[0]  # (H, 3)
            return Plan(seq[0].copy(), seq, traj.cpu().numpy().astype(np.float64), cost)
