"""The drone: a 0.47 x 0.37 x 0.14 m body with an open 0.3 x 0.3 x 0.2 m basket on top.

The drone translates only (three slide joints along the axes of the drone-start frame, so
``qpos`` of those joints *is* the drone position in that frame); it is gravity compensated
and driven by a commanded acceleration applied as a force, so it still collides with the
room. The ego camera sits on the front of the body, above the rotors, and is turned by
pitch and yaw independently of the drone.
"""

from __future__ import annotations

import math

import mujoco

DRONE_HALF = (0.235, 0.185, 0.07)  # m, half extents of the body (0.47 x 0.37 x 0.14)
BASKET_INNER_HALF = 0.14  # m, half width of the basket's inside (0.3 m outside, 1 cm walls)
BASKET_WALL = 0.01  # m, wall thickness
BASKET_HEIGHT = 0.2  # m
DRONE_MASS = 1.0  # kg
START_HEIGHT = 1.5  # m above the floor (the paper's release)
CAMERA_OFFSET = (0.2, 0.0, 0.09)  # m, ego camera position in the drone frame
CAMERA_FOVY = 60.0  # degrees
# the camera gimbal's reach: rad per unit of the normalized pitch / yaw camera action
PITCH_SCALE = math.pi / 2  # rad per unit of normalized pitch action
YAW_SCALE = math.pi  # rad per unit of normalized yaw action
MAX_ACCELERATION = 25.0  # m/s^2 per axis at mobility 1
MAX_SPEED = 40.0  # m/s

# Collision bits. Room and drone body: contype 1, conaffinity 1. Thrown objects: contype 2,
# conaffinity 1|2 (they hit the room and the drone's body and basket floor). Basket walls:
# contype 4, conaffinity 1 (they hit the room, so the drone cannot fly through furniture,
# but not the object): the basket is a catch volume. The object is caught when its centre
# enters the volume at any physics step, whichever side it comes from; walls that blocked
# objects made side entries impossible and the perfect-forecast MPC caught ~15% instead of
# ~60% (docs/calibration.md).
ROOM_BIT = 1
OBJECT_CONTYPE, OBJECT_CONAFFINITY = 2, 3
BASKET_WALL_CONTYPE = 4

BODY_NAME = "drone"
BASKET_PREFIX = "basket"
EGO_CAMERA = "ego"


def add_drone(spec: mujoco.MjSpec) -> mujoco.MjsBody:
    """Add the drone (body, basket, rotors, ego camera) at the origin; the world moves its
    base to the throw's start pose via ``model.body_pos`` / ``model.body_quat``."""
    G = mujoco.mjtGeom
    body = spec.worldbody.add_body(name=BODY_NAME, pos=[0, 0, START_HEIGHT], gravcomp=1.0)
    for axis, name in (([1, 0, 0], "x"), ([0, 1, 0], "y"), ([0, 0, 1], "z")):
        body.add_joint(name=f"drone_{name}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
    hx, hy, hz = DRONE_HALF
    body.add_geom(
        name="drone_body",
        type=G.mjGEOM_BOX,
        size=[hx, hy, hz],
        rgba=[0.15, 0.15, 0.17, 1],
        mass=DRONE_MASS * 0.8,
    )
    body.add_geom(
        name="drone_stripe",
        type=G.mjGEOM_BOX,
        size=[hx + 0.001, 0.03, hz * 0.4],
        rgba=[0.9, 0.4, 0.05, 1],
        contype=0,
        conaffinity=0,
        density=0,
    )
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        body.add_geom(
            name=f"drone_rotor{i}",
            type=G.mjGEOM_CYLINDER,
            pos=[sx * hx, sy * hy, hz],
            size=[0.09, 0.004, 0],
            rgba=[0.3, 0.3, 0.35, 0.8],
            contype=0,
            conaffinity=0,
            density=0,
        )
    a, w, h = BASKET_INNER_HALF, BASKET_WALL, BASKET_HEIGHT
    z = hz + h / 2
    color = [0.85, 0.7, 0.35, 1]
    walls = [
        ([a + w / 2, 0, z], [w / 2, a + w, h / 2]),
        ([-a - w / 2, 0, z], [w / 2, a + w, h / 2]),
        ([0, a + w / 2, z], [a, w / 2, h / 2]),
        ([0, -a - w / 2, z], [a, w / 2, h / 2]),
    ]
    for i, (pos, size) in enumerate(walls):
        body.add_geom(
            name=f"{BASKET_PREFIX}_wall{i}",
            type=G.mjGEOM_BOX,
            pos=pos,
            size=size,
            rgba=color,
            mass=DRONE_MASS * 0.04,
            contype=BASKET_WALL_CONTYPE,
            conaffinity=ROOM_BIT,
        )
    body.add_geom(
        name=f"{BASKET_PREFIX}_floor",
        type=G.mjGEOM_BOX,
        pos=[0, 0, hz + 0.003],
        size=[a, a, 0.003],
        rgba=[0.7, 0.55, 0.25, 1],
        mass=DRONE_MASS * 0.04,
    )
    body.add_camera(name=EGO_CAMERA, pos=list(CAMERA_OFFSET), fovy=CAMERA_FOVY)
    body.add_geom(
        name="drone_camera",
        type=G.mjGEOM_SPHERE,
        pos=list(CAMERA_OFFSET),
        size=[0.02, 0, 0],
        rgba=[0.05, 0.05, 0.05, 1],
        contype=0,
        conaffinity=0,
        density=0,
    )
    return body


def in_basket(rel_pos) -> bool:
    """Whether an object centre at ``rel_pos`` (m, relative to the drone centre, drone-start
    frame axes) lies inside the basket's volume."""
    x, y, z = rel_pos
    lo = DRONE_HALF[2]
    return (
        abs(x) <= BASKET_INNER_HALF
        and abs(y) <= BASKET_INNER_HALF
        and lo <= z <= lo + BASKET_HEIGHT
    )
