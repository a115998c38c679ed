"""Long-horizon planning to the catch (beyond the paper): CEM over intercept proposals.

The paper's MPC (:mod:`vreact.plan.mpc`) scores N uniform sequences of H = 3 steps by the
summed distance to the forecast. This planner looks up to the rest of the flight (an
episode has at most 50 control steps) and searches where a catch is:

- **Intercept proposals.** For every step k of the horizon, the constant acceleration that
  brings the basket under the forecast object at step k (closed form of the drone model),
  clipped to the drone's limits, then zero acceleration after k.
- **Warm start.** The previous decision's best sequence shifted by one step (its last
  action repeated), plus Gaussian perturbations of it.
- **Uniform** sequences over the action box (a small share).
- **CEM.** ``iterations`` rounds: the ``n_elites`` cheapest sequences so far set a
  per-(step, axis) Gaussian; ``n_samples`` new sequences are drawn from it (clamped to the
  box); the best sequence seen is kept.

Costs (``cost``), over the *catchable* steps only (``valid``: before the object lands):

- ``catch``: min over time of the basket-box distance ``max(|dx| / 0.14, |dy| / 0.14,
  |dz| / 0.10)`` between the object and the centre of the basket's catch volume
  (``task/rules.py``, ``world/drone.py``); below 1 the object is inside the volume. The
  minimum over time is what a catch is: the object in the basket at any one step.
- ``min``: min over time of the L2 distance to the basket centre.
- ``sum``: mean over the catchable steps of that distance (the paper's cost, long H).
- ``terminal``: that distance at the last catchable step.

Every cost adds ``time_weight`` times the time (s) of its best step (``catch``, ``min``)
to prefer early catches when the forecast degrades with time (0 by default), and
``uncertainty_weight`` times the forecast's predicted std (m) at that step when the
forecast has one (``extras["sigma"]``: ours-long with its long head). With ``futures`` k
(``catch``, ``min``, a forecast with a std) a sequence is scored against k + 1 futures, the
forecast and k copies moved by ``future_spread`` stds along +-x, +-y, +-z at every step,
and its cost is the mean of theirs: the plan that catches the most of where the object may
go, not only where it most likely goes.

Rollouts are one matrix product: with ``W[k, j] = dt^2 (k - j + c)`` for ``j <= k``, the
drone positions after each step are ``p0 + (k + 1) dt v0 + W @ a`` (the exact model of
:class:`vreact.plan.dynamics.DroneModel`; the 40 m/s speed cap is not modelled, it binds
only after ~0.9 s of full diagonal throttle). Fully vectorized in torch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from vreact.plan.dynamics import DroneModel
from vreact.plan.mpc import Plan
from vreact.world.drone import BASKET_HEIGHT, BASKET_INNER_HALF, DRONE_HALF, START_HEIGHT

LONG_COSTS = ("catch", "min", "sum", "terminal")
BASKET_CENTRE = DRONE_HALF[2] + BASKET_HEIGHT / 2  # m above the drone centre (0.17)
BOX_HALF = (BASKET_INNER_HALF, BASKET_INNER_HALF, BASKET_HEIGHT / 2)  # m, catch volume half size
FLOOR_Z = -START_HEIGHT  # m, the floor in the drone-start frame
MIN_DRONE_Z = FLOOR_Z + DRONE_HALF[2] + 0.02  # m: lowest drone centre the planner aims at
# unit offsets of the futures scored beside the forecast (LongPlanConfig.futures), in order
FUTURE_OFFSETS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
FUTURES = (0, 4, 6)  # allowed counts: the horizontal four, or all six


@dataclass(frozen=True)
class LongPlanConfig:
    """Settings of :class:`LongHorizonPlanner` (units: steps, sequences, s, fractions)."""

    horizon: int = 50  # control steps planned (the rest of the flight is at most 47)
    n_samples: int = 256  # sequences drawn per CEM iteration
    iterations: int = 3  # CEM iterations after the proposals
    n_elites: int = 16  # sequences that set the next Gaussian
    cost: str = "catch"
    n_uniform: int = 32  # uniform sequences among the first round's candidates
    init_std: float = 0.25  # std of the warm-start perturbations, fraction of a_max
    min_std: float = 0.02  # floor of the CEM std, fraction of a_max
    time_weight: float = 0.0  # cost per second of the best step (catch, min)
    uncertainty_weight: float = 0.0  # cost per m of the forecast's std at a step (catch, min)
    # futures scored beside the forecast (catch, min; with a std): the forecast moved by
    # future_spread stds along +x, -x, +y, -y, +z, -z (the first ``futures`` of them)
    futures: int = 0
    future_spread: float = 1.0  # stds (of the forecast at each step) each future is off

    def __post_init__(self) -> None:
        for name in ("horizon", "n_samples", "n_elites"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        for name in ("iterations", "n_uniform"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
        if self.cost not in LONG_COSTS:
            raise ValueError(
                f"unknown long-horizon cost {self.cost!r}; allowed: {', '.join(LONG_COSTS)}"
            )
        f = self.futures
        if isinstance(f, bool) or not isinstance(f, int) or f not in FUTURES:
            raise ValueError(
                f"futures must be one of {', '.join(map(str, FUTURES))} (none, the four "
                f"horizontal offsets, or all six), got {self.futures!r}"
            )
        if isinstance(self.future_spread, bool):
            raise ValueError(
                f"future_spread must be a finite number >= 0, got {self.future_spread!r}"
            )
        for name in ("init_std", "min_std", "time_weight", "uncertainty_weight", "future_spread"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")


def catchable_steps(forecast: np.ndarray, floor_z: float = FLOOR_Z, margin: float = 0.05) -> int:
    """How many leading steps of ``forecast`` ``(H, 3)`` are above the floor (by ``margin`` m,
    the smallest object's half size): after the object reaches the floor the episode ends."""
    low = np.flatnonzero(np.asarray(forecast)[:, 2] < floor_z + margin)
    return int(low[0]) if len(low) else len(forecast)


class LongHorizonPlanner:
    """Plans ``cfg.horizon`` steps to the catch; :meth:`plan` once per control step."""

    def __init__(
        self,
        model: DroneModel,
        cfg: LongPlanConfig | None = None,
        seed: int = 0,
        device: str = "cpu",
        basket_offset: float = BASKET_CENTRE,
    ):
        self.model, self.cfg = model, cfg or LongPlanConfig()
        self.device = torch.device(device)
        self.basket_offset = float(basket_offset)
        self.generator = torch.Generator(device=self.device)
        self.a_max = float(model.max_acceleration)
        h, dt, c = self.cfg.horizon, model.dt, model.c
        k = torch.arange(h, dtype=torch.float32, device=self.device)
        diff = k[:, None] - k[None, :]
        self.W = torch.where(diff >= 0, dt * dt * (diff + c), torch.zeros(()))  # (H, H)
        self.steps = k + 1  # steps after now of each row
        # constant acceleration a over steps 0..k-1 moves the drone by gain_k * a at step k
        self.gain = dt * dt * (self.steps * (self.steps - 1) / 2 + c * self.steps)  # (H,)
        self.box = torch.tensor(BOX_HALF, dtype=torch.float32, device=self.device)
        # per-call constants, computed once (the same float operations as inline)
        self._vel_steps = self.model.dt * self.steps[:, None]  # (H, 1) s: time of each step
        self._time_cost = self.cfg.time_weight * self.model.dt * self.steps  # (H,)
        ar = torch.arange(h, device=self.device)
        self._on = (ar[None, :] <= ar[:, None]).float()[:, :, None]  # (proposal k, step j, 1)
        self._offsets = torch.tensor(FUTURE_OFFSETS, dtype=torch.float32, device=self.device)
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        """Forget the warm start; reseed when ``seed`` is given."""
        if seed is not None:
            self.generator.manual_seed(int(seed) % (2**63))
        self.previous: torch.Tensor | None = None  # (H, 3) last best sequence

    # ------------------------------------------------------------------ pieces
    def rollout(self, pos: torch.Tensor, vel: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Drone positions after each step, ``(N, H, 3)``, for ``actions`` ``(N, H, 3)``."""
        base = pos + self._vel_steps * vel  # (H, 3)
        # W @ a of every sequence as one (H, H) @ (H, 3N) product (what einsum does, cheaper)
        n, h = actions.shape[0], actions.shape[1]
        moved = self.W @ actions.transpose(0, 1).reshape(h, -1)
        return base + moved.view(h, n, 3).transpose(0, 1)

    def intercepts(
        self, pos: torch.Tensor, vel: torch.Tensor, target: torch.Tensor
    ) -> torch.Tensor:
        """``(H, H, 3)``: proposal k holds the constant acceleration that puts the drone on
        ``target[k]`` after k + 1 steps (clipped to the box), then zero."""
        need = target - pos - self._vel_steps * vel  # (H, 3)
        acc = (need / self.gain[:, None]).clamp(-self.a_max, self.a_max)  # (H, 3)
        return self._on * acc[:, None, :]  # (proposal k, step j): acc where j <= k

    def warm_start(self) -> torch.Tensor | None:
        """The previous best sequence shifted by one step (last action repeated)."""
        if self.previous is None:
            return None
        return torch.cat([self.previous[1:], self.previous[-1:]])

    def costs(
        self,
        positions: torch.Tensor,
        target: torch.Tensor,
        valid: torch.Tensor,
        sigma: torch.Tensor | None = None,
        futures: bool = True,
    ):
        """Cost of each sequence ``(N,)`` from its positions ``(N, H, 3)``; ``sigma``
        ``(H,)``: the forecast's std per step (m), weighted by ``uncertainty_weight`` and
        spreading the ``cfg.futures`` futures (``futures=False``: ``target`` alone)."""
        cost = self.cfg.cost
        k = self.cfg.futures if futures else 0
        if k and sigma is not None and cost in ("catch", "min"):
            # the forecast and its k moved copies, each scored alone; the mean of their costs
            off = self._offsets[:k, None, :] * (self.cfg.future_spread * sigma)[None, :, None]
            moved = target[None] + off
            moved[..., 2] = moved[..., 2].clamp(min=MIN_DRONE_Z)  # as plan() clamps the target
            futures = torch.cat([target[None], moved])  # (1 + k, H, 3)
            per = [self.costs(positions, f, valid, sigma, futures=False) for f in futures]
            return torch.stack(per).mean(dim=0)
        rel = target[None] - positions  # (N, H, 3)
        if cost == "catch":
            d = (rel.abs() / self.box).amax(dim=2)
        else:
            d = torch.linalg.vector_norm(rel, dim=2)
        if cost == "sum":
            return (d * valid).sum(dim=1) / valid.sum()
        if cost == "terminal":
            last = int(torch.nonzero(valid)[-1])
            return d[:, last]
        d = d + self._time_cost
        if sigma is not None and self.cfg.uncertainty_weight:
            d = d + self.cfg.uncertainty_weight * sigma
        return torch.where(valid[None] > 0, d, torch.full_like(d, float("inf"))).amin(dim=1)

    def _clamp(self, a: torch.Tensor) -> torch.Tensor:
        return a.clamp_(-self.a_max, self.a_max)

    # ------------------------------------------------------------------ plan
    def plan(
        self,
        drone_position: np.ndarray,
        drone_velocity: np.ndarray,
        forecast: np.ndarray,
        extras: dict | None = None,
    ) -> Plan:
        """``forecast``: object positions at the next steps, ``(H', 3)`` (m; padded with its
        last row or cut to the horizon). ``extras["catchable"]``: how many leading steps can
        still end in a catch (default: those above the floor, :func:`catchable_steps`);
        ``extras["sigma"]``: the forecast's std per step (m, ``(H',)``), if it has one."""
        cfg, h = self.cfg, self.cfg.horizon
        f = np.asarray(forecast, dtype=np.float32).reshape(-1, 3)
        n_valid = (extras or {}).get("catchable")
        n_valid = catchable_steps(f) if n_valid is None else int(n_valid)
        if f.shape[0] < h:
            f = np.concatenate([f, np.repeat(f[-1:], h - f.shape[0], axis=0)])
        n_valid = min(max(n_valid, 0), h, len(forecast))
        with torch.inference_mode():
            dev = self.device
            pos = torch.as_tensor(np.asarray(drone_position, dtype=np.float32), device=dev)
            vel = torch.as_tensor(np.asarray(drone_velocity, dtype=np.float32), device=dev)
            target = torch.as_tensor(f[:h], device=dev).clone()
            target[:, 2] = (target[:, 2] - self.basket_offset).clamp(min=MIN_DRONE_Z)
            valid = torch.zeros(h, device=dev)
            valid[: max(n_valid, 1)] = 1.0  # nothing catchable: aim at the next step
            sigma = (extras or {}).get("sigma")
            if sigma is not None:
                sg = np.asarray(sigma, dtype=np.float32).reshape(-1)[:h]
                sg = np.concatenate([sg, np.repeat(sg[-1:], h - len(sg))]) if len(sg) < h else sg
                sigma = torch.as_tensor(sg, device=dev)
            cands = [self.intercepts(pos, vel, target)]
            warm = self.warm_start()
            if warm is not None:
                noise = torch.randn((cfg.n_samples, h, 3), generator=self.generator, device=dev) * (
                    cfg.init_std * self.a_max
                )
                cands += [warm[None], self._clamp(warm[None] + noise)]
            if cfg.n_uniform:
                u = torch.rand((cfg.n_uniform, h, 3), generator=self.generator, device=dev)
                cands.append(u * (2 * self.a_max) - self.a_max)
            pop = torch.cat(cands)
            cost = self.costs(self.rollout(pos, vel, pop), target, valid, sigma)
            for _ in range(cfg.iterations):
                order = torch.argsort(cost)[: cfg.n_elites]
                elites, elite_cost = pop[order], cost[order]
                mean = elites.mean(dim=0)
                std = elites.std(dim=0, unbiased=False).clamp(min=cfg.min_std * self.a_max)
                z = torch.randn((cfg.n_samples, h, 3), generator=self.generator, device=dev)
                new = self._clamp(mean + std * z)
                new_cost = self.costs(self.rollout(pos, vel, new), target, valid, sigma)
                pop, cost = torch.cat([elites, new]), torch.cat([elite_cost, new_cost])
            best = int(torch.argmin(cost))
            seq = pop[best]
            self.previous = seq.clone()
            traj = self.rollout(pos, vel, seq[None])[0]
            seq_np = seq.cpu().numpy().astype(np.float64)
            return Plan(
                seq_np[0].copy(), seq_np, traj.cpu().numpy().astype(np.float64), float(cost[best])
            )
