"""Camera conventions and offscreen rendering of MujocoWorld."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vreact.world import drone as drone_mod
from vreact.world.base import camera_axes, look_at_angles

SIZE = 64


@pytest.mark.parametrize("pitch, yaw", [(0.0, 0.0), (0.4, -1.2), (-1.0, 2.5), (1.5, 3.1)])
def test_camera_axes_are_a_right_handed_orthonormal_basis(pitch, yaw):
    m = camera_axes(pitch, yaw)
    np.testing.assert_allclose(m.T @ m, np.eye(3), atol=1e-12)
    assert np.linalg.det(m) == pytest.approx(1.0)
    right, up, back = m.T
    forward = -back
    np.testing.assert_allclose(
        forward,
        [math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)],
        atol=1e-12,
    )
    assert right[2] == pytest.approx(0.0)  # no roll
    assert up[2] >= -1e-12  # never upside down


def test_camera_axes_at_rest_look_along_x():
    right, up, back = camera_axes(0.0, 0.0).T
    np.testing.assert_allclose(-back, [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(right, [0, -1, 0], atol=1e-12)  # y is to the left


@pytest.mark.parametrize(
    "rel", [[2.0, 0.0, 0.3], [1.0, 1.0, 0.0], [0.5, -0.2, -0.4], [-1.0, 0.1, 0.2]]
)
def test_look_at_angles_point_the_camera_along_rel(rel):
    pitch, yaw = look_at_angles(np.array(rel))
    forward = -camera_axes(pitch, yaw)[:, 2]
    np.testing.assert_allclose(forward, np.array(rel) / np.linalg.norm(rel), atol=1e-12)


def test_look_at_angle_signs():
    assert look_at_angles([1.0, 0.5, 0.0])[1] > 0  # left: positive yaw
    assert look_at_angles([1.0, -0.5, 0.0])[1] < 0
    assert look_at_angles([1.0, 0.0, 0.5])[0] > 0  # up: positive pitch
    assert look_at_angles([1.0, 0.0, 0.0]) == (0.0, 0.0)


def test_render_ego_shape_dtype_and_content(world, base_throw):
    world.reset(base_throw)
    for size in (16, 32, SIZE):
        img = world.render_ego(0.0, 0.0, size)
        assert img.shape == (size, size, 3) and img.dtype == np.uint8
    a = world.render_ego(0.0, 0.0, SIZE)
    assert a.std() > 5
    np.testing.assert_array_equal(a, world.render_ego(0.0, 0.0, SIZE))  # deterministic
    assert not np.array_equal(a, world.render_ego(0.0, 1.5, SIZE))
    assert not np.array_equal(a, world.render_ego(0.8, 0.0, SIZE))


def test_render_larger_than_the_framebuffer_raises(world, base_throw):
    world.reset(base_throw)
    with pytest.raises(ValueError, match="framebuffer"):
        world.render_ego(0.0, 0.0, 1000)
    with pytest.raises(ValueError, match="framebuffer"):
        world.render_third_person(2000, 100)


def _object_mask(world, pitch, yaw, place_object):
    """Pixels of the ego view that belong to the thrown object (render with the object,
    teleport it away, render again)."""
    with_obj = world.render_ego(pitch, yaw, SIZE)
    h = world.scene.objects[world.throw.category]
    saved_q = world.data.qpos[h.qpos : h.qpos + 7].copy()
    saved_v = world.data.qvel[h.dof : h.dof + 6].copy()
    place_object(world, world.to_world([-30.0, 0.0, 0.0]))
    without = world.render_ego(pitch, yaw, SIZE)
    world.data.qpos[h.qpos : h.qpos + 7] = saved_q
    world.data.qvel[h.dof : h.dof + 6] = saved_v
    import mujoco

    mujoco.mj_forward(world.model, world.data)
    return np.any(with_obj != without, axis=2)


def test_looking_at_the_object_centres_it_in_the_ego_view(
    world, base_throw, with_category, place_object
):
    world.reset(with_category(base_throw, "basketball"))
    for _ in range(5):  # away from the launcher's barrel
        world.step(np.zeros(3))
    rel = world.object_position() - (world.drone_position() + np.array(drone_mod.CAMERA_OFFSET))
    pitch, yaw = look_at_angles(rel)
    mask = _object_mask(world, pitch, yaw, place_object)
    assert mask.sum() >= 10, "the object is not visible"
    rows, cols = np.nonzero(mask)
    centre = (SIZE - 1) / 2
    assert abs(rows.mean() - centre) < 3 and abs(cols.mean() - centre) < 3
    # turning the camera left moves the object to the right of the image, up moves it down
    rows_l, cols_l = np.nonzero(_object_mask(world, pitch, yaw + 0.25, place_object))
    assert cols_l.mean() > centre + 5 and abs(rows_l.mean() - centre) < 5
    rows_u, cols_u = np.nonzero(_object_mask(world, pitch + 0.25, yaw, place_object))
    assert rows_u.mean() > centre + 5 and abs(cols_u.mean() - centre) < 5


def test_third_person_view(world, base_throw):
    world.reset(base_throw)
    img = world.render_third_person(96, 64)
    assert img.shape == (64, 96, 3) and img.dtype == np.uint8
    assert img.std() > 5


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_third_person_view_sees_the_drone_and_the_launcher(world, seed):
    """A large marker around the drone and one around the launcher both show up."""
    from vreact.task.throws import sample_throw

    t = sample_throw(np.random.default_rng(seed), ("train", "val", "test", "train")[seed])
    world.reset(t)
    base = world.render_third_person(160, 120)
    for where in ([0.0, 0.0, 0.1], [2.0, 0.0, 0.3]):
        img = world.render_third_person(160, 120, markers=[(np.array(where), 0.35, (1, 0, 1, 1))])
        assert np.any(img != base, axis=2).sum() > 50, f"{where} is not in view in scene {t.scene}"
