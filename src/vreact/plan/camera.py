"""The active camera: point it at where the object will be at the next step."""

from __future__ import annotations

import numpy as np

from vreact.world.base import look_at_angles
from vreact.world.drone import CAMERA_OFFSET, PITCH_SCALE, YAW_SCALE


def active_camera_action(object_next: np.ndarray, drone_next: np.ndarray) -> np.ndarray:
    """Normalized (pitch, yaw) actions that look from the camera (on the estimated drone
    position) at the forecast object position; the paper's ``yaw = atan(px/pz)``,
    ``pitch = atan(py/pz)`` in our axes (x forward, z up)."""
    rel = np.asarray(object_next) - (np.asarray(drone_next) + np.array(CAMERA_OFFSET))
    pitch, yaw = look_at_angles(rel)
    return np.array([pitch / PITCH_SCALE, yaw / YAW_SCALE])
