"""The active camera action (vreact.plan.camera) against the world's camera conventions."""

from __future__ import annotations

import numpy as np
import pytest

from vreact.plan.camera import active_camera_action
from vreact.world.base import camera_axes, look_at_angles
from vreact.world.drone import CAMERA_OFFSET, PITCH_SCALE, YAW_SCALE

DRONE = np.array([0.3, -0.2, 0.1])
CAM = DRONE + np.array(CAMERA_OFFSET)


def test_straight_ahead_at_camera_height_is_zero():
    a = active_camera_action(CAM + [2.0, 0.0, 0.0], DRONE)
    assert a.shape == (2,)
    np.testing.assert_allclose(a, [0.0, 0.0], atol=1e-12)


def test_camera_offset_is_used():
    # straight ahead of the drone's centre is slightly below the camera: looks down a bit
    pitch, yaw = active_camera_action(DRONE + [2.0, 0.0, 0.0], DRONE)
    assert pitch < 0 and yaw == pytest.approx(0.0, abs=1e-12)
    assert pitch * PITCH_SCALE == pytest.approx(np.arctan2(-CAMERA_OFFSET[2], 2.0 - 0.2))


@pytest.mark.parametrize(
    "rel, expected",
    [
        ([1.0, 0.0, 1.0], [0.5, 0.0]),  # above: pitch 45 deg up
        ([1.0, 0.0, -1.0], [-0.5, 0.0]),  # below
        ([1.0, 1.0, 0.0], [0.0, 0.25]),  # left (+y): yaw 45 deg
        ([1.0, -1.0, 0.0], [0.0, -0.25]),  # right
        ([0.0, 1.0, 0.0], [0.0, 0.5]),  # to the side
        ([0.0, 0.0, 2.0], [1.0, 0.0]),  # straight up
    ],
)
def test_directions(rel, expected):
    np.testing.assert_allclose(active_camera_action(CAM + rel, DRONE), expected, atol=1e-12)


def test_above_pitches_up_left_yaws_left():
    up = active_camera_action(CAM + [1.5, 0.0, 0.4], DRONE)
    left = active_camera_action(CAM + [1.5, 0.4, 0.0], DRONE)
    assert up[0] > 0 and up[1] == pytest.approx(0.0, abs=1e-12)
    assert left[1] > 0 and left[0] == pytest.approx(0.0, abs=1e-12)


def test_random_directions_in_range_and_consistent_with_the_world():
    rng = np.random.default_rng(0)
    for _ in range(500):
        rel = rng.normal(0, 2, 3)
        drone = rng.normal(0, 1, 3)
        a = active_camera_action(drone + np.array(CAMERA_OFFSET) + rel, drone)
        assert np.all(np.abs(a) <= 1.0)
        pitch, yaw = a[0] * PITCH_SCALE, a[1] * YAW_SCALE
        np.testing.assert_allclose((pitch, yaw), look_at_angles(rel), atol=1e-12)
        # the camera built from those angles looks along rel (viewing axis = -3rd column)
        forward = -camera_axes(pitch, yaw)[:, 2]
        np.testing.assert_allclose(forward, rel / np.linalg.norm(rel), atol=1e-9)
