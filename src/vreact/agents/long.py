"""Agents that plan all the way to the catch (beyond the paper; issue 18).

- ``oracle-long``: the oracle's perfect forecast (the throw's free flight:
  :class:`vreact.agents.oracle.OracleAgent`, composed with the long-horizon planner
  :mod:`vreact.plan.long_horizon` by its config) for the whole remaining flight; the steps
  after the object first touches the floor are not catchable.
- ``ours-long``: pixels only: the shipped forecaster, its NME rollout over the long
  horizon corrected by the learned long head (:mod:`vreact.forecast.long_head`: drag,
  collisions, the estimate's own errors; ``--long-head none``: the ballistic rollout alone),
  the steps below the floor not catchable, the same planner; the head's per-step std can
  enter the planner's cost (``uncertainty_weight``).

Their defaults (:data:`LONG_DEFAULTS`, chosen on the val split: docs/models.md, "Long-horizon
planning") are the one place the long agents' settings come from:
:func:`vreact.agents.default_config` applies them, and every other PlannerOptions field keeps
its meaning (seed, device, position_model, forecaster, ...).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from vreact.agents.learned import LearnedForecastAgent, _rollout, visibility
from vreact.agents.options import PlannerOptions
from vreact.errors import UsageError
from vreact.plan.camera import active_camera_action
from vreact.plan.long_horizon import catchable_steps
from vreact.task.rules import MAX_STEPS
from vreact.world.drone import PITCH_SCALE, YAW_SCALE
from vreact.world.scene import CONTROL_TIMESTEP

LONG_AGENTS = ("oracle-long", "ours-long")
VELOCITY_PRIOR = 0.01  # s^2: weight of the forecaster's velocity in the ballistic fit
# the val-chosen settings, the defaults of the agents' configs (registered there)
from vreact.agents.long_defaults import LONG_DEFAULTS  # noqa: E402


def fit_ballistic(
    steps: np.ndarray,
    positions: np.ndarray,
    weights: np.ndarray,
    now: int,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    velocity_weight: float = VELOCITY_PRIOR,
    dt: float = CONTROL_TIMESTEP,
) -> tuple[np.ndarray, np.ndarray]:
    """(position, velocity) at step ``now`` of the constant-acceleration path that best fits
    the position estimates ``positions`` ``(W, 3)`` of steps ``steps`` (weighted least
    squares, ``weights`` ``(W,)``), with the forecaster's ``velocity`` as a prior of weight
    ``velocity_weight`` (s^2) and its ``acceleration`` held fixed. Units: m, m/s, s."""
    t = (np.asarray(steps, dtype=np.float64) - now) * dt  # <= 0
    w = np.asarray(weights, dtype=np.float64)
    z = np.asarray(positions) - 0.5 * t[:, None] ** 2 * np.asarray(acceleration)[None]
    a11, a12, a22 = w.sum(), (w * t).sum(), (w * t * t).sum() + velocity_weight
    b1 = (w[:, None] * z).sum(axis=0)
    b2 = (w[:, None] * t[:, None] * z).sum(axis=0) + velocity_weight * np.asarray(velocity)
    det = a11 * a22 - a12 * a12
    if a11 <= 0 or det <= 1e-12:
        return np.asarray(positions)[-1], np.asarray(velocity)
    return (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det


class OursLongAgent(LearnedForecastAgent):
    """``fit_window`` W > 1: the object state is the ballistic least-squares fit over the
    last W position estimates (weighted by the forecaster's visibility, a floor of 0.05),
    rolled out with the forecaster's acceleration; W <= 1: the forecaster's own state.
    ``long_head`` (not ``none``): the rollout of the forecaster's own state plus the head's
    predicted residual; its per-step std goes to the planner (``extras["sigma"]``)."""

    name = "ours-long"

    def __init__(
        self, agent_cfg: PlannerOptions, env_cfg, forecaster, head_run: Path | None = None
    ):
        """``head_run``: the long head's run directory (None: no head, the ballistic
        rollout); :func:`vreact.agents.make_agent` resolves ``agent_cfg.long_head`` to it."""
        super().__init__(agent_cfg, env_cfg, forecaster)
        w = agent_cfg.fit_window
        self.fit_window = int(LONG_DEFAULTS[self.name]["fit_window"] if w is None else w)
        self._history: list[tuple[int, np.ndarray, float]] = []
        self.head = None
        if head_run is not None:
            from vreact.forecast.long_head import load_long_head
            from vreact.plan.learned_sampler import forecaster_fingerprint

            if self.fit_window > 1:
                raise UsageError(
                    "ours-long corrects the forecaster's own rollout with its long head, "
                    "not a ballistic fit; pass --fit-window 0 or --long-head none"
                )
            self.head = load_long_head(head_run, forecaster_fingerprint(forecaster))
        self.record_inputs = False  # set by the long-head recorder (train/long_head.py)
        self.last_inputs: np.ndarray | None = None
        self.last_estimate: dict | None = None
        self._sigma: np.ndarray | None = None
        aim = agent_cfg.camera_aim
        self.camera_aim = LONG_DEFAULTS[self.name]["camera_aim"] if aim is None else aim
        self._ballistic_next: np.ndarray | None = None

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        super().reset(obs, info, seed)
        self._history = []
        self._sigma = None

    def remaining_steps(self) -> int:
        return max(MAX_STEPS - self.step_index, 1)

    def finish(self, pos: np.ndarray, vel: np.ndarray, fc: np.ndarray, plan) -> np.ndarray:
        action = super().finish(pos, vel, fc, plan)
        if (
            self.head is not None
            and self.camera_aim == "ballistic"
            and self.env_cfg.camera_mode == "agent"
            and not self.blind
        ):  # look where the ballistic rollout puts the object next, from the planned pose
            cam = active_camera_action(self._ballistic_next, self.last_plan.positions[0])
            action[3:5] = np.clip(cam, -1.0, 1.0)
            self._cam = (float(action[3]) * PITCH_SCALE, float(action[4]) * YAW_SCALE)
        return action

    def plan_extras(self) -> dict:
        return {**super().plan_extras(), "sigma": self._sigma}

    def forecast(self, obs: dict) -> np.ndarray:
        est = self.estimate(obs)
        # the estimate is of the newest frame's step, d steps ago under a delayed or slower
        # sensor (vreact.task.sensing): the rollout starts there and is read from now on
        d = self.frame_delay(obs)
        if d == 0:
            self._log(est["position"])
        self.last_estimate = est
        if self.head is not None or self.record_inputs:
            from vreact.forecast.long_head import head_inputs

            x = head_inputs(self.features.numpy(), est, self.state_vector(obs), self.step_index - d)
            self.last_inputs = x
        if self.head is not None:
            h = self.cfg.horizon
            n = h + d
            with torch.inference_mode():
                res, sig = self.head(torch.from_numpy(x)[None])
            res, sig = res[0].numpy().astype(np.float64), sig[0].numpy().astype(np.float64)
            if len(res) < n:  # past the head's horizon: its last correction held
                res = np.concatenate([res, np.repeat(res[-1:], n - len(res), axis=0)])
                sig = np.concatenate([sig, np.repeat(sig[-1:], n - len(sig))])
            base = _rollout(est, n)
            self._ballistic_next = base[d]
            fc = base + res[:n]
            if d:
                self._log(fc[d - 1])
            fc, self._sigma = fc[d:], sig[d:n]
            self._catchable = min(catchable_steps(fc), self.remaining_steps())
            return fc
        if self.fit_window > 1:
            vis = visibility(est)
            self._history.append((self.step_index - d, est["position"], max(vis, 0.05)))
            hist = self._history[-self.fit_window :]
            pos, vel = fit_ballistic(
                np.array([h[0] for h in hist]),
                np.array([h[1] for h in hist]),
                np.array([h[2] for h in hist]),
                self.step_index,
                est["velocity"],
                est["acceleration"],
            )
            est = {**est, "position": pos, "velocity": vel}
            if d:
                self._log(pos)
            d = 0  # the fit's state is of this step
        fc = _rollout(est, self.cfg.horizon + d)
        if d:
            self._log(fc[d - 1])
        fc = fc[d:]
        self._catchable = min(catchable_steps(fc), self.remaining_steps())
        return fc


class OursLongKFAgent(OursLongAgent):
    """``ours-long-kf`` (config and registration: :mod:`vreact.agents.zoo.ours_long_kf`):
    ours-long whose object state comes from a filter over every position estimate of the
    episode so far (issue 32, item 1), not from the latest window alone: ``state_filter``
    ``drag`` (:class:`vreact.agents.drag_filter.DragKF`: position, velocity, a drag rate
    inferred from the observed deceleration) or ``ballistic``
    (:class:`vreact.agents.learned.BallisticKF`). Estimates the forecaster sees out of view
    (visibility below ``min_visible``) are skipped, outliers gated. The forecast is the
    filter's rollout; with a long head, plus the head's correction (learned against the
    forecaster's own rollout)."""

    name = "ours-long-kf"

    def __init__(self, agent_cfg, env_cfg, forecaster, head_run: Path | None = None):
        super().__init__(agent_cfg, env_cfg, forecaster, head_run)
        self.kf = None
        self._gated_run = 0  # consecutive gated estimates (a bounce, when it lasts)
        self.restarts = 0

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        super().reset(obs, info, seed)
        self._gated_run, self.restarts = 0, 0
        c = self.cfg
        if c.state_filter == "drag":
            from vreact.agents.drag_filter import DragKF

            self.kf = DragKF(
                self.model.dt, c.accel_std, c.measurement_std, c.gate, c.drag_prior, c.drag_std
            )
        else:
            from vreact.agents.learned import BallisticKF

            self.kf = BallisticKF(self.model.dt, c.accel_std, c.measurement_std, c.gate)

    def forecast(self, obs: dict) -> np.ndarray:
        est = self.estimate(obs)
        self.last_estimate = est
        z, kf, h = est["position"], self.kf, self.cfg.horizon
        seen = visibility(est) >= self.cfg.min_visible
        if kf.x is None and seen:
            kf.start(z, est["velocity"])
        elif kf.x is not None:
            kf.predict()
            if seen:
                ok = kf.update(z)
                self._gated_run = 0 if ok else self._gated_run + 1
                n = self.cfg.reset_after
                if n and self._gated_run >= n:  # the object bounced: start again from here
                    kf.start(z, est["velocity"])
                    self._gated_run, self.restarts = 0, self.restarts + 1
        if kf.x is None:  # nothing seen yet: the forecaster's own rollout
            self._log(z)
            fc = _rollout(est, h)
        else:
            self._log(kf.x[:3])
            fc = kf.rollout(h)
        self._ballistic_next = fc[0]
        if self.head is not None:
            from vreact.forecast.long_head import head_inputs

            x = head_inputs(self.features.numpy(), est, self.state_vector(obs), self.step_index)
            with torch.inference_mode():
                res, sig = self.head(torch.from_numpy(x)[None])
            res, sig = res[0].numpy().astype(np.float64), sig[0].numpy().astype(np.float64)
            if len(res) < h:
                res = np.concatenate([res, np.repeat(res[-1:], h - len(res), axis=0)])
                sig = np.concatenate([sig, np.repeat(sig[-1:], h - len(sig))])
            fc = fc + res[:h]
            self._sigma = sig[:h]
        self._catchable = min(catchable_steps(fc), self.remaining_steps())
        return fc

    def episode_stats(self) -> dict:
        stats = super().episode_stats()
        if self.kf is None or self.kf.x is None:
            return stats
        out = {**stats, "kf_gated": int(self.kf.gated), "kf_restarts": self.restarts}
        if hasattr(self.kf, "drag"):
            out["kf_drag"] = self.kf.drag
        return out
