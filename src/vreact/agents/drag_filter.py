"""An extended Kalman filter of a thrown object with air drag: state position, velocity and
a linear drag rate ``k`` (m, m/s, 1/s; the drone-start frame, z up), motion
``a = g - k v`` with gravity (9.81 m/s^2 down) known, ``k`` inferred from the observed
deceleration (issue 32: "a drag coefficient inferred from the observed deceleration").

The world's objects slow with a linear drag of 0.05 /s (heavy ones) to 0.8 /s (newspaper;
``vreact objects``), and a ballistic filter (:class:`vreact.agents.learned.BallisticKF`)
must explain that as acceleration noise: over a 1 s flight a newspaper thrown at 6 m/s
falls short by about 2 m of where gravity alone would take it. Here ``k`` starts at the
prior ``drag_prior`` (std ``drag_std``) and follows the measurements; it is kept >= 0.
One control step is one exact step of the linearized motion (Euler on velocity, second
order on position), and :meth:`DragKF.rollout` integrates the same motion ahead.
"""

from __future__ import annotations

import numpy as np

from vreact.env import GRAVITY

GRAVITY_VEC = np.array([0.0, 0.0, -GRAVITY])  # m/s^2
INITIAL_VELOCITY_STD = 3.0  # m/s: the filter's first velocity is the forecaster's, this sure


class DragKF:
    """Position, velocity and drag rate of the object, gated (numpy; units m, s)."""

    def __init__(
        self,
        dt: float,
        accel_std: float,
        measurement_std: float,
        gate: float,
        drag_prior: float,
        drag_std: float,
        drag_walk: float = 0.01,
    ):
        """``accel_std`` (m/s^2): white acceleration noise the model does not explain
        (bounces, spin); ``measurement_std`` (m per axis); ``gate``: squared Mahalanobis
        distance above which a measurement is an outlier (0: none); ``drag_prior`` /
        ``drag_std`` (1/s): the drag rate's starting mean and std; ``drag_walk`` (1/s per
        step): its random walk."""
        self.dt, self.gate = dt, gate
        self.drag_prior, self.drag_std, self.drag_walk = drag_prior, drag_std, drag_walk
        eye = np.eye(3)
        g = np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]]) * accel_std**2
        self.Q = np.zeros((7, 7))
        self.Q[:6, :6] = np.kron(g, eye)
        self.Q[6, 6] = drag_walk**2
        self.R = measurement_std**2 * eye
        self.H = np.hstack([eye, np.zeros((3, 4))])
        self.x: np.ndarray | None = None
        self.P: np.ndarray | None = None
        self.gated = 0

    def start(self, z: np.ndarray, velocity: np.ndarray) -> None:
        self.x = np.concatenate([z, velocity, [self.drag_prior]]).astype(np.float64)
        self.P = np.diag([self.R[0, 0]] * 3 + [INITIAL_VELOCITY_STD**2] * 3 + [self.drag_std**2])

    @property
    def position(self) -> np.ndarray:
        return self.x[:3]

    @property
    def velocity(self) -> np.ndarray:
        return self.x[3:6]

    @property
    def drag(self) -> float:
        return float(self.x[6])

    def _step(self, x: np.ndarray) -> np.ndarray:
        dt, k = self.dt, max(float(x[6]), 0.0)
        p, v = x[:3], x[3:6]
        a = GRAVITY_VEC - k * v
        return np.concatenate([p + dt * v + 0.5 * dt * dt * a, v + dt * a, [k]])

    def _jacobian(self, x: np.ndarray) -> np.ndarray:
        dt, k, v = self.dt, max(float(x[6]), 0.0), x[3:6]
        eye = np.eye(3)
        F = np.eye(7)
        F[:3, 3:6] = dt * eye - 0.5 * dt * dt * k * eye
        F[:3, 6] = -0.5 * dt * dt * v
        F[3:6, 3:6] = eye - dt * k * eye
        F[3:6, 6] = -dt * v
        return F

    def predict(self) -> None:
        F = self._jacobian(self.x)
        self.x = self._step(self.x)
        self.P = F @ self.P @ F.T + self.Q

    def update(self, z: np.ndarray) -> bool:
        """Fold in measurement ``z``; False (and no change) when the gate rejects it."""
        y = z - self.H @ self.x
        S = self.H @ self.P @ self.H.T + self.R
        if self.gate > 0 and float(y @ np.linalg.solve(S, y)) > self.gate:
            self.gated += 1
            return False
        K = self.P @ self.H.T @ np.linalg.inv(S)
        self.x = self.x + K @ y
        self.x[6] = max(self.x[6], 0.0)
        self.P = (np.eye(7) - K @ self.H) @ self.P
        return True

    def rollout(self, horizon: int) -> np.ndarray:
        """Positions at the next ``horizon`` steps, ``(H, 3)``, under the filter's motion."""
        x, out = self.x.copy(), []
        for _ in range(horizon):
            x = self._step(x)
            out.append(x[:3])
        return np.array(out)
