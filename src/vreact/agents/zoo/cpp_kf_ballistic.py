"""``cpp-kf-ballistic``: the current position predictor (CPP) followed by a Kalman filter
done right, beside the paper's recipe (``cpp-kf``, :mod:`vreact.agents.learned`).

The filter's state is the object's position and velocity (m, m/s; the drone-start frame,
z up). Its motion model is ballistic: gravity (``vreact.env.GRAVITY``, 9.81 m/s^2 down) is
a known input, and what gravity does not explain (drag, bounces) is white acceleration
noise of ``accel_std`` (m/s^2). Its measurement is the CPP's position, with a noise of
``measurement_std`` (m per axis: the CPP's measured error, see the config). A measurement
is skipped when the CPP's visibility output says the object is out of view
(``min_visible``) and gated out when its innovation is an outlier (squared Mahalanobis
distance above ``gate``, chi-square with 3 degrees of freedom; 0: no gate). The forecast
is the filter's state rolled out ballistically over the H steps. The whole agent (config,
class, registration) is this one module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vreact.agents.options import ForecasterOptions
from vreact.agents.registry import AgentSpec, register_agent
from vreact.configs.base import arg

# The CPP's position error (records of this repository, main's cpp cells: mean 0.410 m in
# 3-D), per axis about 0.41 / sqrt(3) = 0.24 m
CPP_ERROR_STD = 0.24  # m, per axis
INITIAL_VELOCITY_STD = 3.0  # m/s: the spread of launch velocities the filter starts with
GRAVITY_VEC = np.array([0.0, 0.0, -1.0])  # the direction of gravity (drone-start frame, z up)


@dataclass(frozen=True)
class CPPKFBallisticConfig(ForecasterOptions):
    """cpp-kf-ballistic: the filter's noise settings (chosen on val: docs/models.md)."""

    accel_std: float = arg(3.0, "cpp-kf-ballistic: white acceleration noise around gravity (m/s^2)")
    measurement_std: float = arg(
        CPP_ERROR_STD, "cpp-kf-ballistic: the CPP's position noise per axis (m)"
    )
    gate: float = arg(
        11.34,
        "cpp-kf-ballistic: innovations with a squared Mahalanobis distance above this are "
        "outliers (11.34: chi-square 3 dof, p = 0.01; 0: no gate)",
    )
    min_visible: float = arg(
        0.5, "cpp-kf-ballistic: skip a measurement whose visibility is below this"
    )

    def __post_init__(self) -> None:
        from vreact import checks

        super().__post_init__()
        checks.number(self.accel_std, "accel_std", lo=0.0, unit="m/s^2")
        checks.number(self.measurement_std, "measurement_std", lo=0.0, lo_open=True, unit="m")
        checks.number(self.gate, "gate", lo=0.0)
        checks.number(self.min_visible, "min_visible", lo=0.0, hi=1.0)


class BallisticKF:
    """A constant-velocity filter with gravity as a known input, gated (numpy; units m, s)."""

    def __init__(self, dt: float, accel_std: float, measurement_std: float, gate: float):
        from vreact.env import GRAVITY

        self.dt, self.gate = dt, gate
        eye = np.eye(3)
        self.F = np.block([[eye, dt * eye], [np.zeros((3, 3)), eye]])
        self.u = np.concatenate([0.5 * dt * dt * GRAVITY_VEC * GRAVITY, dt * GRAVITY_VEC * GRAVITY])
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
        from vreact.env import GRAVITY

        t = self.dt * np.arange(1, horizon + 1)[:, None]
        return self.x[:3] + t * self.x[3:] + 0.5 * t * t * GRAVITY_VEC * GRAVITY


def build(cfg: CPPKFBallisticConfig, env_cfg, loaded=None):
    from vreact.agents import learned
    from vreact.agents.zoo.learned import forecaster_net

    net, run = forecaster_net("cpp-kf-ballistic", cfg, loaded)
    mean_displacement = (0.0, 0.0, 0.0)
    if (run / learned.KF_STATS).is_file():
        import json

        mean_displacement = json.loads((run / learned.KF_STATS).read_text())["mean_displacement"]
    return _agent_class()(cfg, env_cfg, net, mean_displacement)


_CLASS = None


def _agent_class():
    """The agent's class, made on first use (it derives from the learned agents' base,
    which imports torch: listing the agents must not)."""
    global _CLASS
    if _CLASS is not None:
        return _CLASS
    from vreact.agents.learned import LearnedForecastAgent

    class CPPKFBallisticAgent(LearnedForecastAgent):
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
            vis = 1.0 / (1.0 + np.exp(-float(est.get("visible_logit", 0.0))))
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

    _CLASS = CPPKFBallisticAgent
    return _CLASS


register_agent(
    AgentSpec(
        "cpp-kf-ballistic",
        "CPP + ballistic Kalman filter",
        CPPKFBallisticConfig,
        f"{__name__}:build",
        roles=("cpp",),
    )
)
