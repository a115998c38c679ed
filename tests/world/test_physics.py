"""MujocoWorld dynamics: bounces, launch speeds, the drone's motion model and contacts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vreact.world import drone as drone_mod
from vreact.world.launcher import (
    LAUNCH_DISTANCE,
    LAUNCH_IMPULSE_DURATION,
    LAUNCHER_HEIGHT,
    launch_direction,
    launch_velocity,
)
from vreact.world.mujoco_world import MujocoWorld
from vreact.world.objects import CATEGORIES, CATEGORY_NAMES
from vreact.world.room import generate_room

DROP_HEIGHT = 1.0  # m, object centre above the floor


def _free_spot(layout, avoid_xy, clearance=0.5):
    """A deterministic floor point at least ``clearance`` m from walls and furniture and
    more than 1 m from ``avoid_xy`` (the drone)."""
    for x in np.linspace(-layout.width / 2, layout.width / 2, 41):
        for y in np.linspace(-layout.depth / 2, layout.depth / 2, 41):
            if (
                layout.contains(x, y, clearance)
                and not layout.blocked(x, y, clearance)
                and math.dist((x, y), avoid_xy) > 1.0
            ):
                return float(x), float(y)
    raise AssertionError("no free floor spot in the room")


def _drop(world, throw, place_object, n_steps=40):
    """Drop the throw's object from DROP_HEIGHT onto free floor; returns the object's centre
    heights after each control step and the index of the first floor contact."""
    world.reset(throw)
    x, y = _free_spot(world.scene.layout, throw.drone_start[:2])
    place_object(world, [x, y, DROP_HEIGHT])
    h = world.scene.objects[throw.category]
    zs, first_floor, hits = [], None, 0
    for k in range(n_steps):
        ev = world.step(np.zeros(3))
        zs.append(float(world.data.qpos[h.qpos + 2]))
        hits += ev.new_hits
        if ev.touched_floor and first_floor is None:
            first_floor = k
    assert first_floor is not None, f"{throw.category} never reached the floor"
    assert hits == 0, f"{throw.category} hit something other than the floor"
    return np.array(zs), first_floor


def _rebound(zs, first_floor):
    """Highest point after the first floor contact, above the lowest point reached."""
    return float(zs[first_floor:].max() - zs.min())


def test_basketball_rebounds_higher_than_book_and_newspaper(
    world, base_throw, with_category, place_object
):
    rebounds = {
        c: _rebound(*_drop(world, with_category(base_throw, c), place_object))
        for c in ("basketball", "book", "newspaper")
    }
    assert rebounds["basketball"] > rebounds["book"] + 0.1
    assert rebounds["basketball"] > rebounds["newspaper"] + 0.1
    assert rebounds["book"] < 0.15 and rebounds["newspaper"] < 0.15


@pytest.mark.parametrize("category", CATEGORY_NAMES)
def test_a_bounce_never_gains_energy(world, base_throw, with_category, place_object, category):
    zs, first_floor = _drop(world, with_category(base_throw, category), place_object)
    ceiling = world.scene.layout.height
    assert zs.max() <= DROP_HEIGHT + 1e-6
    assert np.all(zs[first_floor:] < DROP_HEIGHT), "the rebound went above the drop height"
    assert np.all(zs < ceiling), "the object left the room"
    # the rebound cannot exceed what the target restitution allows (h' = e^2 h), with slack
    # for rotation and the shape's offset
    e = CATEGORIES[category].restitution
    assert _rebound(zs, first_floor) <= e**2 * DROP_HEIGHT + 0.25


def test_launch_velocity_formula():
    v = launch_velocity(50.0, 0.5, heading=0.0, elevation_deg=45.0, azimuth_deg=0.0, tau=0.02)
    np.testing.assert_allclose(v, [math.sqrt(0.5) * 2.0, 0.0, math.sqrt(0.5) * 2.0], atol=1e-12)
    d = launch_direction(heading=0.3, elevation_deg=52.0, azimuth_deg=-17.0)
    assert np.linalg.norm(d) == pytest.approx(1.0)
    assert math.degrees(math.asin(d[2])) == pytest.approx(52.0)
    assert math.atan2(d[1], d[0]) == pytest.approx(0.3 - math.radians(17.0))
    # heavier objects fly slower, exactly as 1/m
    light = np.linalg.norm(launch_velocity(50.0, 0.2, 0.0, 50.0, 0.0))
    heavy = np.linalg.norm(launch_velocity(50.0, 1.0, 0.0, 50.0, 0.0))
    assert light == pytest.approx(50.0 * LAUNCH_IMPULSE_DURATION / 0.2)
    assert heavy == pytest.approx(light / 5.0)


def test_world_launches_heavier_objects_slower(world, base_throw, with_category):
    speeds = {}
    for c in ("apple", "basketball", "mug", "newspaper", "toaster"):
        t = with_category(base_throw, c)
        world.reset(t)
        v = world.object_velocity()
        speeds[c] = np.linalg.norm(v)
        m = CATEGORIES[c].mass
        assert speeds[c] == pytest.approx(t.force * LAUNCH_IMPULSE_DURATION / m, rel=1e-9), c
        # in the drone-start frame the throw flies towards the drone (-x), upwards
        assert v[0] < 0 and v[2] > 0
        assert math.degrees(math.atan2(v[2], math.hypot(v[0], v[1]))) == pytest.approx(t.elevation)
    assert speeds["apple"] > speeds["basketball"] > speeds["mug"]
    assert speeds["mug"] == pytest.approx(speeds["toaster"])
    assert speeds["apple"] == pytest.approx(speeds["newspaper"])


def test_launch_tau_scales_the_launch_speed(base_throw):
    w1, w2 = MujocoWorld(launch_tau=0.02), MujocoWorld(launch_tau=0.04)
    try:
        w1.reset(base_throw)
        w2.reset(base_throw)
        assert np.linalg.norm(w2.object_velocity()) == pytest.approx(
            2 * np.linalg.norm(w1.object_velocity())
        )
    finally:
        w1.close()
        w2.close()


def test_start_frame_geometry(world, base_throw):
    world.reset(base_throw)
    np.testing.assert_allclose(world.drone_position(), 0.0, atol=1e-12)
    np.testing.assert_allclose(world.to_start_frame(base_throw.drone_start), 0.0, atol=1e-12)
    # the launcher is straight ahead, LAUNCH_DISTANCE away, 0.3 m higher
    np.testing.assert_allclose(
        world.to_start_frame(base_throw.launcher_pos),
        [LAUNCH_DISTANCE, 0.0, LAUNCHER_HEIGHT - drone_mod.START_HEIGHT],
        atol=1e-9,
    )
    np.testing.assert_allclose(
        world.object_position(), world.to_start_frame(base_throw.launcher_pos), atol=1e-9
    )
    p = np.array([0.3, -1.2, 0.7])
    np.testing.assert_allclose(world.to_start_frame(world.to_world(p)), p, atol=1e-12)
    # the drone body sits at the start position in the world
    np.testing.assert_allclose(
        world.data.xpos[world.scene.drone_body], base_throw.drone_start, atol=1e-9
    )


def test_drone_holds_still_without_command(world, base_throw, place_object):
    world.reset(base_throw)
    x, y = _free_spot(world.scene.layout, base_throw.drone_start[:2])
    place_object(world, [x, y, 0.2])  # out of the drone's way
    for _ in range(25):
        world.step(np.zeros(3))
    np.testing.assert_array_equal(world.drone_position(), np.zeros(3))
    np.testing.assert_array_equal(world.drone_velocity(), np.zeros(3))


def test_full_throttle_displacement_is_half_a_t_squared(world, base_throw, place_object):
    world.reset(base_throw)
    x, y = _free_spot(world.scene.layout, base_throw.drone_start[:2])
    place_object(world, [x, y, 0.2])
    a, n = drone_mod.MAX_ACCELERATION, 5
    for _ in range(n):
        world.step(np.array([0.0, 0.0, a]))
    t = n * world.control_timestep
    p = world.drone_position()
    assert p[2] == pytest.approx(0.5 * a * t**2, rel=0.05)
    assert abs(p[0]) < 1e-9 and abs(p[1]) < 1e-9
    assert world.drone_velocity()[2] == pytest.approx(a * t, rel=1e-6)


def test_drone_speed_is_capped(world, base_throw):
    world.reset(base_throw)
    a = 2500.0  # m/s^2 upwards: 50 m/s after one control step without the cap
    assert a * world.control_timestep > drone_mod.MAX_SPEED
    world.step(np.array([0.0, 0.0, a]))
    speed = np.linalg.norm(world.drone_velocity())
    assert speed <= drone_mod.MAX_SPEED + 1e-9
    assert speed == pytest.approx(drone_mod.MAX_SPEED, rel=1e-6)


def test_displace_drone_moves_it_exactly(world, base_throw):
    world.reset(base_throw)
    delta = np.array([0.01, -0.02, 0.03])
    world.displace_drone(delta)
    np.testing.assert_allclose(world.drone_position(), delta, atol=1e-12)
    np.testing.assert_allclose(
        world.data.xpos[world.scene.drone_body], world.to_world(delta), atol=1e-9
    )


def test_floor_contact_is_reported_and_not_counted_as_a_hit(
    world, base_throw, with_category, place_object
):
    zs, first_floor = _drop(world, with_category(base_throw, "book"), place_object)
    assert 0 < first_floor < 30
    assert zs.min() < 0.1


def test_an_object_dropped_into_the_basket_is_caught_and_not_a_hit(
    world, base_throw, with_category, place_object
):
    t = with_category(base_throw, "apple")
    world.reset(t)
    place_object(world, world.to_world([0.0, 0.0, drone_mod.DRONE_HALF[2] + 0.35]))
    events = [world.step(np.zeros(3)) for _ in range(15)]
    caught_at = next(i for i, ev in enumerate(events) if ev.entered_basket)
    assert 0 < caught_at < 15  # it fell in, it was not there from the start
    assert sum(ev.new_hits for ev in events[: caught_at + 1]) == 0
    assert not any(ev.touched_floor for ev in events[: caught_at + 1])


def test_wall_contact_counts_as_a_hit(world, base_throw, with_category, place_object):
    t = with_category(base_throw, "apple")
    world.reset(t)
    layout = world.scene.layout
    # fly at the +x wall, high up (above the furniture, below the ceiling)
    z = min(2.25, layout.height - 0.15)
    y = 0.0 if abs(base_throw.drone_start[1]) > 0.6 else layout.depth / 4
    place_object(world, [layout.width / 2 - 0.3, y, z], [4.0, 0.0, 0.0])
    hits, floor = 0, False
    for _ in range(10):
        ev = world.step(np.zeros(3))
        hits += ev.new_hits
        floor |= ev.touched_floor
    assert hits >= 1 and not floor
    assert world.data.qvel[world.scene.objects["apple"].dof] < 0  # bounced back


def test_rooms_of_each_split_compile_and_reset():
    from vreact.task.throws import sample_throw

    rng = np.random.default_rng(7)
    w = MujocoWorld()
    try:
        for split in ("train", "val", "test"):
            t = sample_throw(rng, split)
            w.reset(t)
            assert w.scene.layout.index == t.scene
            assert w.scene.layout == generate_room(t.scene)
            np.testing.assert_allclose(w.drone_position(), 0.0)
    finally:
        w.close()


def test_an_object_at_rest_on_furniture_adds_no_collisions(
    world, base_throw, with_category, place_object
):
    layout = generate_room(base_throw.scene)
    seat = next(f for f in layout.furniture if f.kind == "ottoman")
    hits_at_rest = {}
    for category in ("book", "mug", "toaster", "vase", "apple", "cup"):
        world.reset(with_category(base_throw, category))
        z = seat.height + CATEGORIES[category].size[2] / 2 + 0.05
        place_object(world, [seat.center[0], seat.center[1], z])
        hits = [world.step(np.zeros(3)).new_hits for _ in range(50)]
        assert sum(hits[:25]) >= 1, f"{category} did not land on the ottoman"
        assert np.linalg.norm(world.object_velocity()) < 0.05, f"{category} is not at rest"
        hits_at_rest[category] = sum(hits[25:])
    assert hits_at_rest == dict.fromkeys(hits_at_rest, 0)


@pytest.mark.parametrize("azimuth", [-25.0, 0.0, 20.0])
def test_azimuth_turns_the_throw_counter_clockwise(world, base_throw, azimuth):
    """Seen from above, a positive azimuth turns the launcher-to-drone direction (-x in the
    drone-start frame) counter-clockwise, i.e. towards -y."""
    import dataclasses

    world.reset(dataclasses.replace(base_throw, azimuth=azimuth))
    v = world.object_velocity()
    expected = math.radians(azimuth) - math.pi
    assert math.remainder(math.atan2(v[1], v[0]) - expected, 2 * math.pi) == pytest.approx(
        0.0, abs=1e-9
    )
    if azimuth > 0:
        assert v[1] < 0


@pytest.mark.parametrize("speed", [4.0, 9.0])
def test_the_basket_is_a_catch_volume_from_any_side(
    world, base_throw, with_category, place_object, speed
):
    """Basket walls do not block thrown objects: entering through a side is a catch, caught at
    the physics step it happens even at 9 m/s (1.8 cm per step)."""
    world.reset(with_category(base_throw, "candle"))
    z = drone_mod.DRONE_HALF[2] + 0.12  # basket mid-height
    vel = world.to_world([0.0, -speed, 0.0]) - world.to_world([0.0, 0.0, 0.0])
    place_object(world, world.to_world([0.0, 0.45, z]), vel)  # beside the basket, flying at it
    events = [world.step(np.zeros(3)) for _ in range(8)]
    assert any(ev.entered_basket for ev in events)
    rel = world.object_position() - world.drone_position()
    assert drone_mod.in_basket(rel)  # the world froze at the catch


def test_basket_walls_still_collide_with_the_room(world, base_throw):
    """The drone cannot push its basket through a wall: flying up at full throttle stops
    below the ceiling by at least the basket's height."""
    world.reset(base_throw)
    ceiling = world.scene.layout.height - world.throw.drone_start[2]
    for _ in range(40):
        world.step(np.array([0.0, 0.0, 25.0]))
    top = world.drone_position()[2] + drone_mod.DRONE_HALF[2] + drone_mod.BASKET_HEIGHT
    assert top <= ceiling + 0.02
