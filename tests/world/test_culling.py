"""Frustum culling of the ego view never changes a pixel."""

import numpy as np

from vreact.task.throws import sample_throw
from vreact.world.mujoco_world import MujocoWorld


def test_culled_frames_equal_full_frames():
    world = MujocoWorld()
    rng = np.random.default_rng(0)
    culled_some = False
    for _ in range(8):
        world.reset(sample_throw(rng, "test"))
        for _ in range(int(rng.integers(0, 25))):
            world.step(rng.uniform(-5, 5, 3))
        pitch, yaw = rng.uniform(-1, 1), rng.uniform(-3, 3)
        cam_pos = world.data.cam_xpos[world.scene.ego_camera].copy()
        culled = world.render_ego(pitch, yaw, 48)
        visible = world._in_view(
            cam_pos, -world.data.cam_xmat[world.scene.ego_camera].reshape(3, 3)[:, 2], 60.0
        )
        culled_some |= not visible.all()
        keep = world._in_view
        world._in_view = lambda *a: np.ones(world.model.ngeom, dtype=bool)
        try:
            full = world.render_ego(pitch, yaw, 48)
        finally:
            world._in_view = keep
        np.testing.assert_array_equal(culled, full)
    assert culled_some, "culling never hid a geom: the test would not detect a wrong cone"
    world.close()
