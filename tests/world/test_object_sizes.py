"""The documented per-category sizes match the geometry actually built."""

import itertools

import mujoco
import numpy as np
import pytest

from vreact.world.objects import CATEGORIES
from vreact.world.scene import load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene(25)


@pytest.mark.parametrize("name", list(CATEGORIES))
def test_table_size_matches_model_bounding_box(scene, name):
    m, h = scene.model, scene.objects[name]
    pts = []
    for g in h.geoms:
        c, hs = m.geom_aabb[g][:3], m.geom_aabb[g][3:]
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.geom_quat[g])
        for s in itertools.product([-1, 1], repeat=3):
            pts.append(m.geom_pos[g] + rot.reshape(3, 3) @ (c + np.array(s) * hs))
    extent = np.ptp(np.array(pts), axis=0)
    np.testing.assert_allclose(extent, CATEGORIES[name].size, atol=0.012)
