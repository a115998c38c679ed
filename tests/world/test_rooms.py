"""Procedural living rooms: determinism, sizes, furniture placement, splits, compiled scene."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from vreact.task.splits import split_of_scene
from vreact.world import drone as drone_mod
from vreact.world import room as room_mod
from vreact.world.room import (
    CEILING_RANGE,
    N_SCENES,
    ROOM_SIZE_RANGE,
    Furniture,
    generate_room,
)
from vreact.world.scene import KIND_BASKET, KIND_FLOOR, KIND_OBJECT, load_scene


def test_thirty_scenes():
    assert N_SCENES == 30


@pytest.mark.parametrize("index", [0, 13, 29])
def test_generate_room_is_deterministic(index):
    a, b = generate_room(index), generate_room(index)
    assert a == b
    assert a.index == index


def test_different_indices_give_different_rooms():
    layouts = [generate_room(i) for i in range(N_SCENES)]
    sizes = {(lay.width, lay.depth, lay.height) for lay in layouts}
    assert len(sizes) == N_SCENES
    furniture = {lay.furniture for lay in layouts}
    assert len(furniture) == N_SCENES
    assert len({lay.texture_seed for lay in layouts}) == N_SCENES


def test_size_ranges_are_the_documented_ones():
    lo, hi = ROOM_SIZE_RANGE
    assert 4.0 <= lo < hi <= 8.0
    assert CEILING_RANGE == (2.4, 3.0)


@pytest.mark.parametrize("index", range(N_SCENES))
def test_room_sizes_within_range(index):
    layout = generate_room(index)
    lo, hi = ROOM_SIZE_RANGE
    assert lo <= layout.width <= hi
    assert lo <= layout.depth <= hi
    assert CEILING_RANGE[0] <= layout.height <= CEILING_RANGE[1]


@pytest.mark.parametrize("index", range(N_SCENES))
def test_furniture_inside_room_and_not_overlapping(index):
    layout = generate_room(index)
    assert len(layout.furniture) >= 3
    kinds = [f.kind for f in layout.furniture]
    assert "sofa" in kinds  # the room is built around a sofa
    for f in layout.furniture:
        assert f.yaw % 90 == 0 and 0 <= f.yaw < 360, f
        x0, y0, x1, y1 = f.footprint
        assert x0 < x1 and y0 < y1
        assert -layout.width / 2 - 1e-9 <= x0 and x1 <= layout.width / 2 + 1e-9, f
        assert -layout.depth / 2 - 1e-9 <= y0 and y1 <= layout.depth / 2 + 1e-9, f
        assert f.height > 0
    for f, g in itertools.combinations(layout.furniture, 2):
        a0, b0, a1, b1 = f.footprint
        c0, d0, c1, d1 = g.footprint
        separated = a1 <= c0 or c1 <= a0 or b1 <= d0 or d1 <= b0
        assert separated, f"{f.kind} and {g.kind} overlap in scene {layout.index}"


@pytest.mark.parametrize("index", range(5))
def test_lights_and_paintings_inside_room(index):
    layout = generate_room(index)
    assert 1 <= len(layout.lights) <= 3
    for light in layout.lights:
        x, y, z = light.pos
        assert layout.contains(x, y) and 0 < z < layout.height
    for _wall, _t, z, _hw, hh in layout.paintings:
        assert z + hh < layout.height and z - hh > 0
    if layout.rug is not None:
        cx, cy, _hx, _hy = layout.rug
        assert layout.contains(cx, cy)


def test_footprint_swaps_extents_when_rotated():
    f0 = Furniture("sofa", (1.0, 2.0), 0, (1.0, 0.4), 0.8)
    f90 = Furniture("sofa", (1.0, 2.0), 90, (1.0, 0.4), 0.8)
    assert f0.footprint == pytest.approx((0.0, 1.6, 2.0, 2.4))
    assert f90.footprint == pytest.approx((0.6, 1.0, 1.4, 3.0))
    assert Furniture("sofa", (0, 0), 180, (1.0, 0.4), 0.8).footprint == pytest.approx(
        f0.footprint - np.array([1, 2, 1, 2])
    )


def _rect_distance(x, y, rect):
    x0, y0, x1, y1 = rect
    return float(np.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)))


def test_contains_and_blocked():
    lay = generate_room(0)
    assert lay.contains(0.0, 0.0)
    assert lay.contains(lay.width / 2 - 0.1, 0.0)
    assert not lay.contains(lay.width / 2 - 0.1, 0.0, margin=0.2)
    assert not lay.contains(lay.width / 2 + 0.01, 0.0)
    assert not lay.contains(0.0, -lay.depth / 2 - 0.01)
    f = lay.furniture[0]
    assert lay.blocked(*f.center)
    _x0, _y0, x1, _y1 = f.footprint
    assert lay.blocked(x1 + 0.2, f.center[1], margin=0.25)
    # blocked(margin) is exactly "within margin of some footprint" (box metric >= euclidean)
    checked = 0
    for x in np.linspace(-lay.width / 2, lay.width / 2, 25):
        for y in np.linspace(-lay.depth / 2, lay.depth / 2, 25):
            dist = min(_rect_distance(x, y, g.footprint) for g in lay.furniture)
            if dist > 0.3:
                assert not lay.blocked(x, y, margin=0.2)
                checked += 1
            elif dist == 0.0:
                assert lay.blocked(x, y)
    assert checked > 0


@pytest.mark.parametrize(
    "index, split",
    [
        (0, "train"),
        (7, "train"),
        (19, "train"),
        (20, "val"),
        (24, "val"),
        (25, "test"),
        (29, "test"),
    ],
)
def test_split_of_scene(index, split):
    assert split_of_scene(index) == split


def test_split_of_scene_counts():
    splits = [split_of_scene(i) for i in range(N_SCENES)]
    assert splits.count("train") == 20 and splits.count("val") == 5 and splits.count("test") == 5


@pytest.mark.parametrize("bad", [-1, 30, 100])
def test_out_of_range_scene_raises(bad):
    with pytest.raises(ValueError, match=str(bad)):
        split_of_scene(bad)
    with pytest.raises(ValueError, match=str(bad)):
        generate_room(bad)


@pytest.mark.parametrize("index", [0, 12, 25])
def test_compiled_furniture_stays_near_its_footprint(index):
    """The geoms that build a piece stay on its declared footprint (a small overhang is
    tolerated: lamp shades and plant leaves reach a few cm beyond it)."""
    sm = load_scene(index)
    m = sm.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    tol = 0.06  # m
    for i, f in enumerate(sm.layout.furniture):
        body = m.body(f"furn{i}_{f.kind}").id
        x0, y0, x1, y1 = f.footprint
        for g in np.flatnonzero(m.geom_bodyid == body):
            rot = d.geom_xmat[g].reshape(3, 3)
            centre = d.geom_xpos[g] + rot @ m.geom_aabb[g, :3]
            half = np.abs(rot) @ m.geom_aabb[g, 3:]
            lo, hi = centre - half, centre + half
            name = m.geom(g).name
            assert lo[0] >= x0 - tol and hi[0] <= x1 + tol, name
            assert lo[1] >= y0 - tol and hi[1] <= y1 + tol, name
            assert lo[2] >= -1e-6 and hi[2] < sm.layout.height, name


def test_compiled_scene_classifies_geoms():
    sm = load_scene(0)
    m = sm.model
    floor = m.geom(room_mod.FLOOR_GEOM_PREFIX).id
    assert sm.geom_kind[floor] == KIND_FLOOR
    basket = [g for g in range(m.ngeom) if m.geom(g).name.startswith(drone_mod.BASKET_PREFIX)]
    assert len(basket) == 5
    assert all(sm.geom_kind[g] == KIND_BASKET for g in basket)
    for h in sm.objects.values():
        assert np.all(sm.geom_kind[h.geoms] == KIND_OBJECT)
    walls = [m.geom(f"wall_{i}").id for i in range(4)]
    assert all(sm.geom_kind[g] not in (KIND_FLOOR, KIND_BASKET, KIND_OBJECT) for g in walls)
    if sm.layout.rug is not None:
        assert sm.geom_kind[m.geom(f"{room_mod.FLOOR_GEOM_PREFIX}_rug").id] == KIND_FLOOR


def test_load_scene_gives_private_models():
    a, b = load_scene(3), load_scene(3)
    assert a.model is not b.model
    a.model.geom_contype[0] = 0
    b.model.geom_contype[0] = 1
    assert a.model.geom_contype[0] == 0
