"""Sampling throws: determinism, ranges, placements on free floor, splits and categories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vreact.task import throws as throws_mod
from vreact.task.splits import SPLITS, UNSEEN_CATEGORIES
from vreact.task.throws import (
    AZIMUTH_RANGE,
    ELEVATION_RANGE,
    FORCE_RANGE,
    Throw,
    sample_placement,
    sample_throw,
)
from vreact.world import drone as drone_mod
from vreact.world.launcher import LAUNCH_DISTANCE, LAUNCHER_HEIGHT
from vreact.world.mujoco_world import MujocoWorld
from vreact.world.room import N_SCENES, generate_room

SEED = 2028


def _throws(split, n, seed=SEED, categories=None):
    rng = np.random.default_rng(seed)
    return [sample_throw(rng, split, categories) for _ in range(n)]


def test_documented_ranges():
    assert FORCE_RANGE == (40.0, 60.0)
    assert ELEVATION_RANGE == (45.0, 60.0)
    assert AZIMUTH_RANGE == (-30.0, 30.0)
    assert LAUNCH_DISTANCE == 2.0


def test_sample_throw_is_deterministic_for_a_seeded_generator():
    a, b = _throws("train", 5), _throws("train", 5)
    assert a == b
    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    assert sample_throw(r1, "val") == sample_throw(r2, "val")
    # and consumes the generator identically
    assert r1.random() == r2.random()


def test_different_seeds_give_different_throws():
    ts = [sample_throw(np.random.default_rng(s), "train") for s in range(8)]
    assert len({t.launcher_xy for t in ts}) == 8
    assert len({t.force for t in ts}) == 8


@pytest.mark.parametrize("split", list(SPLITS))
def test_throws_are_valid(split):
    scenes = set(SPLITS[split])
    for t in _throws(split, 30):
        assert t.scene in scenes
        assert FORCE_RANGE[0] <= t.force <= FORCE_RANGE[1]
        assert ELEVATION_RANGE[0] <= t.elevation <= ELEVATION_RANGE[1]
        assert AZIMUTH_RANGE[0] <= t.azimuth <= AZIMUTH_RANGE[1]
        assert -math.pi <= t.heading <= math.pi
        lay = generate_room(t.scene)
        lx, ly = t.launcher_xy
        dx, dy, dz = t.drone_start
        # exactly LAUNCH_DISTANCE apart horizontally, the drone along the heading
        assert math.hypot(dx - lx, dy - ly) == pytest.approx(LAUNCH_DISTANCE, abs=1e-12)
        assert math.atan2(dy - ly, dx - lx) == pytest.approx(t.heading, abs=1e-9)
        assert dz == drone_mod.START_HEIGHT
        assert t.launcher_pos[2] == LAUNCHER_HEIGHT
        # both on free floor, inside the room
        assert lay.contains(lx, ly, throws_mod.WALL_MARGIN_LAUNCHER)
        assert lay.contains(dx, dy, throws_mod.WALL_MARGIN_DRONE)
        assert not lay.blocked(lx, ly, throws_mod.FURNITURE_MARGIN_LAUNCHER)
        assert not lay.blocked(dx, dy, throws_mod.FURNITURE_MARGIN_DRONE)


def test_drone_margins_cover_the_drone_footprint():
    half_diagonal = math.hypot(drone_mod.DRONE_HALF[0], drone_mod.DRONE_HALF[1])
    assert throws_mod.WALL_MARGIN_DRONE > half_diagonal
    assert throws_mod.FURNITURE_MARGIN_DRONE > half_diagonal


def test_throws_start_without_any_contact():
    """At launch neither the drone nor the object touches anything (walls, furniture)."""
    rng = np.random.default_rng(SEED)
    w = MujocoWorld()
    try:
        for i in range(24):
            t = sample_throw(rng, list(SPLITS)[i % 3])
            w.reset(t)
            m, d = w.model, w.data
            obj = set(w.scene.objects[t.category].geoms.tolist())
            dr = set(np.flatnonzero(m.geom_bodyid == w.scene.drone_body).tolist())
            for c in d.contact[: d.ncon]:
                pair = {int(c.geom1), int(c.geom2)}
                assert not pair & obj, f"{t}: object starts in contact with {m.geom(c.geom1).name}"
                assert not pair & dr, f"{t}: drone starts in contact with {m.geom(c.geom2).name}"
    finally:
        w.close()


def test_categories_filter_is_respected():
    for t in _throws("train", 20, categories=["Apple", "mug"]):
        assert t.category in ("apple", "mug")
    assert {t.category for t in _throws("test", 20, categories="unseen")} <= set(UNSEEN_CATEGORIES)
    assert {t.category for t in _throws("val", 5, categories="basketball")} == {"basketball"}
    assert {t.category for t in _throws("train", 20, categories="seen")}.isdisjoint(
        UNSEEN_CATEGORIES
    )


def test_all_categories_are_sampled_by_default():
    cats = {t.category for t in _throws("val", 150)}
    assert len(cats) >= 18


def test_explicit_scene_is_used():
    t = sample_throw(np.random.default_rng(0), "train", scene=5)
    assert t.scene == 5
    assert t == sample_throw(np.random.default_rng(0), "train", scene=5)


def test_unknown_split_raises_naming_it():
    with pytest.raises(ValueError, match="trainn"):
        sample_throw(np.random.default_rng(0), "trainn")


def test_unknown_category_raises_naming_it():
    with pytest.raises(ValueError, match="frisbee"):
        sample_throw(np.random.default_rng(0), "train", categories=["apple", "frisbee"])


def test_every_scene_always_has_a_placement():
    for index in range(N_SCENES):
        layout = generate_room(index)
        rng = np.random.default_rng(index)
        for _ in range(10):
            (lx, ly), heading = sample_placement(layout, rng)
            assert layout.contains(lx, ly)


def test_throw_validation():
    good = dict(
        scene=0,
        category="apple",
        launcher_xy=(0.0, 0.0),
        heading=0.0,
        force=50.0,
        elevation=50.0,
        azimuth=0.0,
    )
    assert Throw(**good).category == "apple"
    assert Throw(**{**good, "category": "Glass Bottle"}).category == "glass_bottle"
    for key, bad in (
        ("scene", 30),
        ("category", "frisbee"),
        ("force", 0.0),
        ("force", math.nan),
        ("elevation", 90.0),
        ("elevation", -90.0),
        ("azimuth", math.inf),
    ):
        with pytest.raises(ValueError):
            Throw(**{**good, key: bad})


def test_throw_dict_round_trip():
    t = _throws("val", 1)[0]
    d = t.to_dict()
    assert Throw.from_dict(d) == t
    # a JSON-style dict (lists instead of tuples) works too
    assert Throw.from_dict({**d, "launcher_xy": list(d["launcher_xy"])}) == t


def test_sample_placement_respects_the_layout_it_is_given(monkeypatch):
    monkeypatch.setattr(throws_mod, "_PLACEMENTS", {})  # leave the module's cache untouched
    default, cluttered = generate_room(3), generate_room(3, clutter=3.0)
    assert default.furniture != cluttered.furniture
    rng = np.random.default_rng(0)
    sample_placement(default, rng)
    for _ in range(50):
        (lx, ly), heading = sample_placement(cluttered, rng)
        dx, dy = lx + LAUNCH_DISTANCE * math.cos(heading), ly + LAUNCH_DISTANCE * math.sin(heading)
        assert not cluttered.blocked(lx, ly, throws_mod.FURNITURE_MARGIN_LAUNCHER)
        assert not cluttered.blocked(dx, dy, throws_mod.FURNITURE_MARGIN_DRONE)
        assert cluttered.contains(dx, dy, throws_mod.WALL_MARGIN_DRONE)


def test_scenes_and_categories_are_drawn_uniformly():
    rng = np.random.default_rng(SEED)
    draws = [sample_throw(rng, "val") for _ in range(1000)]
    scenes = np.bincount([t.scene for t in draws], minlength=25)[20:25]
    assert np.all(np.abs(scenes - 200) < 60), scenes
    counts = {}
    for t in draws:
        counts[t.category] = counts.get(t.category, 0) + 1
    assert len(counts) == 20
    assert all(20 <= c <= 80 for c in counts.values()), counts
    # forces, elevations and azimuths cover their ranges
    for attr, (lo, hi) in (
        ("force", FORCE_RANGE),
        ("elevation", ELEVATION_RANGE),
        ("azimuth", AZIMUTH_RANGE),
    ):
        values = np.array([getattr(t, attr) for t in draws])
        assert values.min() < lo + 0.05 * (hi - lo) and values.max() > hi - 0.05 * (hi - lo)
        assert abs(values.mean() - (lo + hi) / 2) < 0.05 * (hi - lo)
