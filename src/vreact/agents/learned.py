"""The forecaster-based agents of the paper, all planning with the same MPC.

- ``ours-uniform``: forecaster (o_t, v_t, a_t) + NME rollout + uniform sampler;
  ``ours-full``: the same composed with the learned action sampler (:func:`ours_full`).
- ``cpp``: current position predictor (a forecaster trained with the position head only);
  the MPC plans to that position at every step of the horizon.
- ``cpp-kf``: CPP followed by a constant-velocity Kalman filter (filterpy) over its position
  estimates; the filter's state is rolled out H steps.
- ``cpp-kf-ballistic``: CPP followed by a ballistic Kalman filter (gravity a known input,
  the CPP's measured noise, gated, visibility-skipped measurements), beside the paper's
  recipe (issue 31; :class:`CPPKFBallisticAgent`).
- ``me-uniform``: the motion-equation ablation: the object state is estimated once, at the
  first action, and rolled out with the motion equation with no further visual update.

The forecaster's state input is the dead-reckoned drone position, velocity, acceleration
and the camera pitch and yaw of the current frame (rad), as in the paper.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from vreact.agents.mpc_agent import ForecastingAgent
from vreact.agents.options import PlannerOptions
from vreact.config import EnvConfig
from vreact.env import GRAVITY, initial_camera_angles
from vreact.forecast.model import Forecaster
from vreact.forecast.nme import nme_rollout
from vreact.world.drone import PITCH_SCALE, YAW_SCALE

# Constant-velocity Kalman filter of the cpp-kf baseline (REFERENCE.md): measurement
# variance 3e-2 m^2; the process noise comes from the spread of per-step displacements in
# the training trajectories (see :func:`kf_process_std`).
KF_MEASUREMENT_VAR = 3e-2
KF_DEFAULT_PROCESS_STD = 0.05  # m per step, used when the run does not record one


KF_STATS = "kf.json"  # in the CPP run directory (see vreact.data.kf_stats)
# cpp-kf-ballistic: the spread of launch velocities its filter starts with (m/s), and the
# direction of gravity (drone-start frame, z up)
INITIAL_VELOCITY_STD = 3.0
GRAVITY_VEC = np.array([0.0, 0.0, -1.0])


def kf_stats(run) -> dict:
    """The training-throw statistics a CPP run records for its filters (:data:`KF_STATS`:
    mean per-step displacement, process std, measurement variance); {} without them."""
    import json
    from pathlib import Path

    path = Path(run) / KF_STATS
    return json.loads(path.read_text()) if path.is_file() else {}


def net_device(net: torch.nn.Module) -> torch.device:
    """The device ``net``'s weights are on (``--device``: cpu, or cuda for the forecaster's
    forwards)."""
    p = next(net.parameters(), None)
    return p.device if p is not None else torch.device("cpu")


def visibility(estimate: dict) -> float:
    """The forecaster's probability that the object is in view (its ``visible_logit``; 0.5
    for a network without the visibility output)."""
    return 1.0 / (1.0 + np.exp(-float(estimate.get("visible_logit", 0.0))))


class LearnedForecastAgent(ForecastingAgent):
    """A ForecastingAgent whose forecast comes from a trained forecaster."""

    def __init__(
        self,
        agent_cfg: PlannerOptions,
        env_cfg: EnvConfig,
        forecaster: Forecaster,
        sampler=None,
        name: str | None = None,
    ):
        super().__init__(agent_cfg, env_cfg, sampler, name=name)
        self.net = forecaster
        self.features = torch.zeros(256)
        if forecaster.cfg.image_size != env_cfg.image_size:
            raise ValueError(
                f"the forecaster was trained on {forecaster.cfg.image_size} px frames but the "
                f"env renders {env_cfg.image_size} px; pass --image-size "
                f"{forecaster.cfg.image_size} or use a matching forecaster"
            )
        self._errors: list[float] = []
        self._cam = initial_camera_angles()
        self._prefetched: dict[str, torch.Tensor] | None = None
        self.blind = False  # this step sees no frame yet (vreact.task.sensing)

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        super().reset(obs, info, seed)
        self._cam = initial_camera_angles() if self.env_cfg.camera_mode == "agent" else (0.0, 0.0)
        self._errors = []
        self._truth = np.asarray(info["object_position"])  # for logging errors only
        self._prefetched = None
        self._poses: dict[int, np.ndarray] = {}  # state vector per step (a delayed sensor)

    def state_vector(self, obs: dict) -> np.ndarray:
        """The forecaster's drone-state input for ``obs``'s newest frame: this step's
        dead-reckoned state and camera angles, or, where the frame was taken at an earlier
        step (``obs["frame_steps"]``, :mod:`vreact.task.sensing`), that step's."""
        if "frame_steps" in obs:
            taken = int(obs["frame_steps"][-1])
            if taken < self.step_index and self._poses:
                # before the first decision the drone held still: the first state
                return self._poses.get(taken, self._poses[min(self._poses)])
        return self._state_now(obs)

    def _state_now(self, obs: dict) -> np.ndarray:
        pos, vel = self.drone_state(obs)
        cam = obs["camera"] if "camera" in obs else self._cam  # oracle camera: observed angles
        return np.concatenate([pos, vel, self.dr.acc, cam]).astype(np.float32)

    def frame_delay(self, obs: dict) -> int:
        """Control steps between ``obs``'s newest frame and this decision (0 but under a
        delayed or slower sensor): the forecast is rolled that much further."""
        if "frame_steps" not in obs:
            return 0
        return max(self.step_index - int(obs["frame_steps"][-1]), 0)

    def prepare(self, obs: dict):
        self.blind = False
        if "frame_steps" in obs:  # remember this step's state for the frames taken now
            self._poses.setdefault(self.step_index, self._state_now(obs))
            self.blind = int(obs["frame_steps"][-1]) < 0  # no frame old enough to see yet
        return super().prepare(obs)

    def forecaster_inputs(self, obs: dict) -> tuple[torch.Tensor, torch.Tensor]:
        """The forecaster's input rows of this step: frames (1, 9, S, S), state (1, 11),
        on the network's device."""
        dev = net_device(self.net)
        frames = torch.as_tensor(obs["frames"])[None].to(dev)
        return frames, torch.as_tensor(self.state_vector(obs))[None].to(dev)

    def forward_request(self, obs: dict):
        """This step's forecaster forward as ``(network, input rows)``, or None when this
        step estimates nothing (a lockstep batch runs one forward for the agents sharing
        the network and hands each its row through :meth:`prefetch`)."""
        return (self.net, self.forecaster_inputs(obs)) if self.wants_estimate() else None

    def wants_estimate(self) -> bool:
        """Whether this step's :meth:`act` calls :meth:`estimate` (a lockstep batch runs the
        forecaster only for the episodes that do)."""
        return True

    def estimate(self, obs: dict) -> dict[str, np.ndarray]:
        out, self._prefetched = self._prefetched, None
        if out is None:
            with torch.inference_mode():
                out = self.net(*self.forecaster_inputs(obs))
        self.features = out["features"][0].cpu()  # the network's device: back to the host
        return {k: v[0].cpu().numpy().astype(np.float64) for k, v in out.items() if k != "features"}

    def prefetch(self, out: dict[str, torch.Tensor]) -> None:
        """The forecaster's output for this step's inputs, one row (``(1, ...)`` per key),
        computed in a batch: the next :meth:`estimate` uses it instead of a forward."""
        self._prefetched = out

    def plan_extras(self) -> dict:
        """A learned sampler's inputs besides the forecast: the forecaster's features and
        the drone's acceleration (a uniform sampler reads neither)."""
        extras = super().plan_extras()
        if hasattr(self.sampler, "policy"):
            extras.update(features=self.features, drone_acceleration=self.dr.acc)
        return extras

    def finish(self, pos, vel, fc, plan) -> np.ndarray:
        if self.blind:  # nothing seen yet (a latency longer than the warm-up): hold still
            plan = dataclasses.replace(plan, acceleration=np.zeros(3))
        action = super().finish(pos, vel, fc, plan)
        if self.blind:  # and keep the camera on the launcher
            pitch, yaw = initial_camera_angles()
            action[3:5] = np.clip([pitch / PITCH_SCALE, yaw / YAW_SCALE], -1.0, 1.0)
        if self.env_cfg.camera_mode == "agent":
            self._cam = (float(action[3]) * PITCH_SCALE, float(action[4]) * YAW_SCALE)
        return action

    def observe(self, info: dict) -> None:
        """Logging only: the true object position of the frame the next estimate sees."""
        self._truth = np.asarray(info["object_position"])

    def _log(self, position: np.ndarray) -> None:
        self._errors.append(float(np.linalg.norm(position - self._truth)))

    def episode_stats(self) -> dict:
        return {"forecast_position_l2": float(np.mean(self._errors))} if self._errors else {}


def _rollout(state: dict[str, np.ndarray], horizon: int) -> np.ndarray:
    t = {
        k: torch.as_tensor(state.get(k, np.zeros(3)))[None]
        for k in ("position", "velocity", "acceleration")
    }
    return nme_rollout(t["position"], t["velocity"], t["acceleration"], horizon)[0].numpy()


class OursUniformAgent(LearnedForecastAgent):
    name = "ours-uniform"

    def forecast(self, obs: dict) -> np.ndarray:
        est = self.estimate(obs)
        d = self.frame_delay(obs)  # the estimate is of the newest frame's step
        if d == 0:
            self._log(est["position"])
            return _rollout(est, self.cfg.horizon)
        future = _rollout(est, d + self.cfg.horizon)
        self._log(future[d - 1])
        return future[d:]


def ours_full(
    agent_cfg: PlannerOptions,
    env_cfg: EnvConfig,
    forecaster: Forecaster,
    policy,
    trained_n_samples: int | None = None,
) -> OursUniformAgent:
    """``ours-full``, the full model: the forecaster + NME agent composed with the learned
    action sampler (actor-critic) ``policy``. ``trained_n_samples``: the N the sampler was
    trained with, the cap on its share of the N sequences when ``agent_cfg.policy_samples``
    is None (None: no cap)."""
    from vreact.plan.learned_sampler import LearnedSampler, forecaster_fingerprint

    check_sampler(policy.cfg, forecaster_fingerprint(forecaster), agent_cfg, env_cfg)
    cap = getattr(agent_cfg, "policy_samples", None)
    cap = trained_n_samples if cap is None else (cap or None)
    sampler = LearnedSampler(policy, agent_cfg.seed, agent_cfg.device, policy_samples=cap)
    return OursUniformAgent(agent_cfg, env_cfg, forecaster, sampler=sampler, name="ours-full")


def check_sampler(scfg, forecaster_id: str, agent_cfg: PlannerOptions, env_cfg: EnvConfig) -> None:
    """Refuse a sampler trained against another forecaster, horizon or action limits."""
    from vreact.plan.dynamics import DroneModel

    max_acc = DroneModel.for_mobility(env_cfg.mobility).max_acceleration
    if scfg.forecaster_id and scfg.forecaster_id != forecaster_id:
        raise ValueError(
            f"the sampler was trained against forecaster {scfg.forecaster_id}, but the agent "
            f"uses forecaster {forecaster_id}; pass the forecaster it was trained with "
            "(--forecaster) or retrain it (vreact train sampler --forecaster RUN)"
        )
    if abs(scfg.max_acceleration - max_acc) > 1e-6:
        raise ValueError(
            f"the sampler was trained with action limits of {scfg.max_acceleration} m/s^2, "
            f"but the env allows {max_acc} m/s^2 (mobility {env_cfg.mobility}); retrain it "
            "for this mobility (vreact train sampler --mobility M)"
        )
    if scfg.horizon != agent_cfg.horizon:
        raise ValueError(
            f"the sampler reads forecasts of H = {scfg.horizon} steps, but the planner uses "
            f"H = {agent_cfg.horizon}; pass --horizon {scfg.horizon} or retrain it"
        )


class CPPAgent(LearnedForecastAgent):
    name = "cpp"

    def forecast(self, obs: dict) -> np.ndarray:
        est = self.estimate(obs)
        self._log(est["position"])
        return np.repeat(est["position"][None], self.cfg.horizon, axis=0)


class CPPKalmanAgent(LearnedForecastAgent):
    name = "cpp-kf"

    def __init__(
        self,
        agent_cfg,
        env_cfg,
        forecaster,
        process_std: float = KF_DEFAULT_PROCESS_STD,
        mean_displacement=(0.0, 0.0, 0.0),
        measurement_var: float = KF_MEASUREMENT_VAR,
    ):
        super().__init__(agent_cfg, env_cfg, forecaster)
        self.process_std = float(process_std)
        self.measurement_var = float(measurement_var)
        # the filter starts at the average training velocity (mean per-step displacement / dt)
        self.initial_velocity = np.asarray(mean_displacement, dtype=np.float64) / self.model.dt

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        super().reset(obs, info, seed)
        self.kf = None

    def _make_filter(self, z: np.ndarray):
        from filterpy.common import Q_discrete_white_noise
        from filterpy.kalman import KalmanFilter

        dt = self.model.dt
        kf = KalmanFilter(dim_x=6, dim_z=3)
        kf.F = np.eye(6)
        kf.F[:3, 3:] = dt * np.eye(3)
        kf.H = np.hstack([np.eye(3), np.zeros((3, 3))])
        kf.R = self.measurement_var * np.eye(3)
        # white-noise acceleration model, scaled so the position noise per step has the
        # std of the training displacements (the release's process variance)
        q = Q_discrete_white_noise(dim=2, dt=dt, var=4 * self.process_std**2 / dt**4)
        kf.Q = np.kron(q, np.eye(3))  # state [x, y, z, vx, vy, vz]
        kf.x = np.concatenate([z, self.initial_velocity])
        kf.P = np.diag([self.measurement_var] * 3 + [9.0] * 3)
        return kf

    def forecast(self, obs: dict) -> np.ndarray:
        z = self.estimate(obs)["position"]
        if self.kf is None:
            self.kf = self._make_filter(z)
        else:
            self.kf.predict()
            self.kf.update(z)
        self._log(self.kf.x[:3])
        pos, vel = self.kf.x[:3], self.kf.x[3:]
        return _rollout({"position": pos, "velocity": vel}, self.cfg.horizon)


class MEUniformAgent(LearnedForecastAgent):
    name = "me-uniform"

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        super().reset(obs, info, seed)
        self._initial: dict | None = None
        self._t0 = 0

    def wants_estimate(self) -> bool:
        return self._initial is None

    def forecast(self, obs: dict) -> np.ndarray:
        if self._initial is None:
            self._initial, self._t0 = self.estimate(obs), self.step_index
        k = self.step_index - self._t0
        future = _rollout(self._initial, k + self.cfg.horizon)
        self._log(future[k - 1] if k > 0 else self._initial["position"])
        return future[k : k + self.cfg.horizon]


class BallisticKF:
    """A constant-velocity filter with gravity as a known input, gated (numpy; units m, s)."""

    def __init__(self, dt: float, accel_std: float, measurement_std: float, gate: float):
        self.dt, self.gate = dt, gate
        eye = np.eye(3)
        self.F = np.block([[eye, dt * eye], [np.zeros((3, 3)), eye]])
        self.g = GRAVITY_VEC * GRAVITY  # m/s^2
        self.u = np.concatenate([0.5 * dt * dt * self.g, dt * self.g])
        g = np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]]) * accel_std**2
        self.Q = np.kron(g, eye)  # white acceleration noise, per axis
        self.R = measurement_std**2 * eye
        self.H = np.hstack([eye, np.zeros((3, 3))])
        self.x: np.ndarray | None = None
        self.P: np.ndarray | None = None
        self.gated = 0  # measurements rejected as outliers

    def start(self, z: np.ndarray, velocity: np.ndarray) -> None:
        self.x = np.concatenate([z, velocity]).astype(np.float64)
        self.P = np.diag([self.R[0, 0]] * 3 + [INITIAL_VELOCITY_STD**2] * 3)

    def predict(self) -> None:
        self.x = self.F @ self.x + self.u
        self.P = self.F @ self.P @ self.F.T + self.Q

    def update(self, z: np.ndarray) -> bool:
        """Fold in measurement ``z``; False (and no change) when the gate rejects it."""
        y = z - self.H @ self.x
        S = self.H @ self.P @ self.H.T + self.R
        if self.gate > 0 and float(y @ np.linalg.solve(S, y)) > self.gate:
            self.gated += 1
            return False
        K = self.P @ self.H.T @ np.linalg.inv(S)
        self.x = self.x + K @ y
        self.P = (np.eye(6) - K @ self.H) @ self.P
        return True

    def rollout(self, horizon: int) -> np.ndarray:
        """Positions at the next ``horizon`` steps, ``(H, 3)``: ballistic from the state."""
        t = self.dt * np.arange(1, horizon + 1)[:, None]
        return self.x[:3] + t * self.x[3:] + 0.5 * t * t * self.g


class CPPKFBallisticAgent(LearnedForecastAgent):
    """``cpp-kf-ballistic`` (config and registration: :mod:`vreact.agents.zoo.cpp_kf_ballistic`):
    the CPP's estimates through :class:`BallisticKF`, skipped while the object is out of
    view (``min_visible``), gated (``gate``); the filter's state rolled out ballistically."""

    name = "cpp-kf-ballistic"

    def __init__(self, cfg, env_cfg, forecaster, mean_displacement=(0.0, 0.0, 0.0)):
        super().__init__(cfg, env_cfg, forecaster)
        # the filter starts at the average training velocity (per-step displacement / dt)
        self.initial_velocity = np.asarray(mean_displacement, dtype=np.float64) / self.model.dt
        self.kf: BallisticKF | None = None  # made at each reset

    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None:
        super().reset(obs, info, seed)
        c = self.cfg
        self.kf = BallisticKF(self.model.dt, c.accel_std, c.measurement_std, c.gate)

    def forecast(self, obs: dict) -> np.ndarray:
        est = self.estimate(obs)
        z = est["position"]
        vis = visibility(est)
        kf = self.kf
        if kf.x is None:
            if vis < self.cfg.min_visible:  # nothing seen yet: the CPP's own estimate
                self._log(z)
                return np.repeat(z[None], self.cfg.horizon, axis=0)
            kf.start(z, self.initial_velocity)
        else:
            kf.predict()
            if vis >= self.cfg.min_visible:
                kf.update(z)
        self._log(kf.x[:3])
        return kf.rollout(self.cfg.horizon)

    def episode_stats(self) -> dict:
        stats = super().episode_stats()
        return stats if self.kf is None else {**stats, "kf_gated": int(self.kf.gated)}
