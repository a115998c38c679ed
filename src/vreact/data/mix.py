"""Behavior policies that fly the drone while the dataset is recorded.

The forecaster is trained on these frames but runs, at test time, on the frames the drone
sees when *it* acts (its camera aimed at its own, imperfect, forecast). So the default
``mixed`` policy does not only fly the perfect planner. Per episode it draws one mode
(with the episode's policy seed):

- ``oracle_noisy`` (60%): the oracle planner (MPC on the true future, active camera on
  it) with temporally correlated Gaussian noise added to its normalized action: AR(1)
  noise ``n_t = 0.8 n_{t-1} + 0.6 e_t`` (stationary std = the scale), scale 0.3 on the
  three accelerations (7.5 m/s^2) and 0.1 on the two camera angles (9 deg of pitch, 18 deg
  of yaw), like a biased forecast rather than per-frame jitter. The planner is told the
  perturbed command (its dead-reckoned state is the recorded one), so it keeps chasing.
- ``oracle`` (20%): the oracle planner as is: the viewpoints of a drone that catches.
- optionally (``camera_offset_deg``, ``vreact generate --camera-offset-deg``), in these
  three modes the camera is turned away from the planner's aim by an AR(1) angular offset
  (pitch and yaw, same std in degrees), so the object appears anywhere in the image, not
  only near its centre: a forecaster trained on centred objects learns that the object
  is where the camera looks, which in closed loop (the camera aimed at the forecast)
  never corrects the forecast's own bearing error.
- ``still_tracking`` (20%): the drone holds still and the camera follows the object's
  true next position with AR(1) noise of scale 0.2: the passive viewpoints (the first
  three frames of every episode, a drone that reacts late or not at all). A camera at
  random angles instead would mostly look away from the object and teach nothing.

The other policies are single modes: ``oracle`` (always the oracle planner), ``still``
(never moves, camera straight ahead), ``random`` (uniform random accelerations and camera
angles). The mode is an attribute of every recorded episode.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

POLICIES: tuple[str, ...] = ("oracle", "still", "random", "mixed", "learner")
MODES: tuple[str, ...] = ("oracle", "oracle_noisy", "still_tracking", "still", "random", "learner")


@dataclass(frozen=True)
class MixConfig:
    """The ``mixed`` policy: mode probabilities and noise scales (normalized action units:
    acceleration x 25 m/s^2, pitch x pi/2 rad, yaw x pi rad)."""

    p_oracle_noisy: float = 0.6
    p_oracle: float = 0.2
    p_still_tracking: float = 0.2
    action_noise: float = 0.3  # stationary std of the acceleration noise
    camera_noise: float = 0.1  # stationary std of the camera noise (oracle_noisy)
    still_camera_noise: float = 0.2  # stationary std of the camera noise (still_tracking)
    noise_correlation: float = 0.8  # AR(1) coefficient per control step
    # stationary std (degrees) of an AR(1) angular offset of the camera from where the
    # planner points it, in pitch and in yaw (as an angle, not a heading), for the
    # oracle, oracle_noisy and still_tracking modes: puts the object anywhere in the
    # image, so a forecaster cannot assume it sits where the camera looks
    camera_offset_deg: float = 0.0

    def __post_init__(self) -> None:
        probs = (self.p_oracle_noisy, self.p_oracle, self.p_still_tracking)
        if any(not np.isfinite(p) or p < 0 for p in probs) or not np.isclose(sum(probs), 1.0):
            raise ValueError(f"mode probabilities must be >= 0 and sum to 1, got {probs}")
        for name in ("action_noise", "camera_noise", "still_camera_noise", "camera_offset_deg"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"{name} must be a finite std >= 0, got {v!r}")
        if not 0 <= self.noise_correlation < 1:
            raise ValueError(f"noise_correlation must be in [0, 1), got {self.noise_correlation}")

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def check_policy(policy: str) -> str:
    if policy not in POLICIES:
        raise ValueError(f"unknown policy {policy!r}; allowed: {', '.join(POLICIES)}")
    return policy
