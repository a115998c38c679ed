"""Living-room furniture built from primitives: each builder fills one static body.

Builders work in the piece's local frame: x along its length, y along its depth with the
front facing +y, z up from the floor. ``half`` is the footprint's half extents (x, y) and
``height`` the overall height, all in metres. Every geom is collidable unless noted.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

_G = mujoco.mjtGeom


class Materials:
    """Names of the per-scene materials a builder may use."""

    fabric = "mat_fabric"
    fabric2 = "mat_fabric2"
    wood = "mat_wood"
    dark_wood = "mat_dark_wood"
    metal = "mat_metal"
    screen = "mat_screen"
    books = "mat_books"
    painting = "mat_painting"
    leaf = "mat_leaf"
    pot = "mat_pot"
    shade = "mat_shade"


def _box(body, name, center, half, material, **kw):
    body.add_geom(
        name=name, type=_G.mjGEOM_BOX, pos=list(center), size=list(half), material=material, **kw
    )


def sofa(body, name, half, height, rng):
    hx, hy = half
    seat_h = 0.42
    _box(body, f"{name}_base", (0, 0, 0.12), (hx, hy, 0.12), Materials.dark_wood)
    n_cushions = 3 if hx > 0.95 else 2
    arm = 0.12
    inner = hx - arm
    w = inner / n_cushions
    for i in range(n_cushions):
        cx = -inner + w * (2 * i + 1)
        _box(
            body,
            f"{name}_cushion{i}",
            (cx, 0.05, seat_h - 0.09),
            (w - 0.01, hy - 0.12, 0.09),
            Materials.fabric,
        )
    _box(
        body,
        f"{name}_back",
        (0, -hy + 0.1, (height + 0.24) / 2),
        (hx, 0.1, (height - 0.24) / 2),
        Materials.fabric,
    )
    for s, side in ((-1, "l"), (1, "r")):
        _box(
            body,
            f"{name}_arm{side}",
            (s * (hx - arm / 2), 0, 0.3),
            (arm / 2, hy, 0.3 - 0.0),
            Materials.fabric2,
        )


def armchair(body, name, half, height, rng):
    hx, hy = half
    _box(body, f"{name}_base", (0, 0, 0.12), (hx, hy, 0.12), Materials.dark_wood)
    _box(body, f"{name}_cushion", (0, 0.05, 0.33), (hx - 0.14, hy - 0.12, 0.09), Materials.fabric2)
    _box(
        body,
        f"{name}_back",
        (0, -hy + 0.09, (height + 0.24) / 2),
        (hx, 0.09, (height - 0.24) / 2),
        Materials.fabric2,
    )
    for s, side in ((-1, "l"), (1, "r")):
        _box(
            body, f"{name}_arm{side}", (s * (hx - 0.07), 0, 0.3), (0.07, hy, 0.3), Materials.fabric
        )


def _table(body, name, half, height, material, round_top=False):
    hx, hy = half
    top = 0.025
    if round_top:
        body.add_geom(
            name=f"{name}_top",
            type=_G.mjGEOM_CYLINDER,
            pos=[0, 0, height - top],
            size=[min(hx, hy), top, 0],
            material=material,
        )
        body.add_geom(
            name=f"{name}_leg",
            type=_G.mjGEOM_CYLINDER,
            pos=[0, 0, (height - top) / 2],
            size=[0.03, (height - top) / 2, 0],
            material=Materials.metal,
        )
        return
    _box(body, f"{name}_top", (0, 0, height - top), (hx, hy, top), material)
    for i, (sx, sy) in enumerate(((-1, -1), (-1, 1), (1, -1), (1, 1))):
        body.add_geom(
            name=f"{name}_leg{i}",
            type=_G.mjGEOM_CYLINDER,
            pos=[sx * (hx - 0.05), sy * (hy - 0.05), (height - 2 * top) / 2],
            size=[0.025, (height - 2 * top) / 2, 0],
            material=material,
        )


def coffee_table(body, name, half, height, rng):
    _table(body, name, half, height, Materials.wood)
    if rng.random() < 0.6:  # a magazine or tray on top, for clutter
        _box(
            body,
            f"{name}_tray",
            (rng.uniform(-0.2, 0.2), 0, height + 0.01),
            (0.15, 0.1, 0.01),
            Materials.painting,
        )


def side_table(body, name, half, height, rng):
    _table(body, name, half, height, Materials.wood, round_top=rng.random() < 0.5)
    if rng.random() < 0.7:  # table lamp
        body.add_geom(
            name=f"{name}_lampbase",
            type=_G.mjGEOM_CYLINDER,
            pos=[0, 0, height + 0.15],
            size=[0.02, 0.15, 0],
            material=Materials.metal,
        )
        body.add_geom(
            name=f"{name}_lampshade",
            type=_G.mjGEOM_CYLINDER,
            pos=[0, 0, height + 0.33],
            size=[0.13, 0.09, 0],
            material=Materials.shade,
        )


def tv_stand(body, name, half, height, rng):
    hx, hy = half
    stand_h = 0.5
    _box(body, f"{name}_cabinet", (0, 0, stand_h / 2), (hx, hy, stand_h / 2), Materials.dark_wood)
    for i, x in enumerate(np.linspace(-hx * 0.6, hx * 0.6, 3)):
        _box(
            body,
            f"{name}_door{i}",
            (x, hy + 0.005, stand_h / 2),
            (hx * 0.18, 0.005, 0.17),
            Materials.wood,
            contype=0,
            conaffinity=0,
        )
    tv_w = min(hx * 0.9, 0.75)
    tv_h = tv_w * 9 / 16
    body.add_geom(
        name=f"{name}_tvfoot",
        type=_G.mjGEOM_BOX,
        pos=[0, 0, stand_h + 0.05],
        size=[0.15, 0.08, 0.05],
        material=Materials.metal,
    )
    _box(body, f"{name}_tv", (0, 0, stand_h + 0.1 + tv_h), (tv_w, 0.03, tv_h), Materials.metal)
    _box(
        body,
        f"{name}_screen",
        (0, 0.031, stand_h + 0.1 + tv_h),
        (tv_w - 0.02, 0.002, tv_h - 0.02),
        Materials.screen,
        contype=0,
        conaffinity=0,
    )


def shelf(body, name, half, height, rng):
    hx, hy = half
    board = 0.02
    for s, side in ((-1, "l"), (1, "r")):
        _box(
            body,
            f"{name}_side{side}",
            (s * (hx - board), 0, height / 2),
            (board, hy, height / 2),
            Materials.wood,
        )
    _box(
        body,
        f"{name}_backboard",
        (0, -hy + 0.01, height / 2),
        (hx, 0.01, height / 2),
        Materials.dark_wood,
    )
    levels = int(max(3, round(height / 0.4)))
    zs = np.linspace(0.05, height - board, levels + 1)
    for i, z in enumerate(zs):
        _box(body, f"{name}_board{i}", (0, 0, z), (hx - 2 * board, hy, board), Materials.wood)
        if i < levels and rng.random() < 0.85:
            gap = zs[1] - zs[0]
            book_h = gap * rng.uniform(0.55, 0.85) / 2
            width = (hx - 2 * board) * rng.uniform(0.5, 0.95)
            _box(
                body,
                f"{name}_books{i}",
                (-(hx - 2 * board) + width, 0, z + board + book_h),
                (width, hy * 0.8, book_h),
                Materials.books,
            )


def floor_lamp(body, name, half, height, rng):
    body.add_geom(
        name=f"{name}_base",
        type=_G.mjGEOM_CYLINDER,
        pos=[0, 0, 0.02],
        size=[half[0], 0.02, 0],
        material=Materials.metal,
    )
    body.add_geom(
        name=f"{name}_pole",
        type=_G.mjGEOM_CYLINDER,
        pos=[0, 0, height / 2],
        size=[0.015, height / 2, 0],
        material=Materials.metal,
    )
    body.add_geom(
        name=f"{name}_shade",
        type=_G.mjGEOM_CYLINDER,
        pos=[0, 0, height - 0.12],
        size=[0.2, 0.13, 0],
        material=Materials.shade,
    )


def plant(body, name, half, height, rng):
    pot_h = min(0.4, height * 0.35)
    r = half[0]
    body.add_geom(
        name=f"{name}_pot",
        type=_G.mjGEOM_CYLINDER,
        pos=[0, 0, pot_h / 2],
        size=[r * 0.7, pot_h / 2, 0],
        material=Materials.pot,
    )
    n_leaves = int(rng.integers(4, 8))
    for i in range(n_leaves):
        a = 2 * np.pi * i / n_leaves + rng.uniform(-0.3, 0.3)
        z = pot_h + rng.uniform(0.15, 1.0) * (height - pot_h - 0.1)
        rr = r * rng.uniform(0.2, 0.7)
        body.add_geom(
            name=f"{name}_leaf{i}",
            type=_G.mjGEOM_ELLIPSOID,
            pos=[rr * np.cos(a), rr * np.sin(a), z],
            size=[r * 0.45, r * 0.25, min(0.25, (height - pot_h) / 3)],
            material=Materials.leaf,
        )


def ottoman(body, name, half, height, rng):
    _box(body, f"{name}_box", (0, 0, height / 2), (half[0], half[1], height / 2), Materials.fabric2)


def chair(body, name, half, height, rng):
    hx, hy = half
    seat = 0.45
    _table(body, f"{name}_seat", half, seat, Materials.wood)
    _box(
        body,
        f"{name}_back",
        (0, -hy + 0.02, (seat + height) / 2),
        (hx, 0.02, (height - seat) / 2),
        Materials.wood,
    )


BUILDERS: dict[str, Callable] = {
    "sofa": sofa,
    "armchair": armchair,
    "coffee_table": coffee_table,
    "side_table": side_table,
    "tv_stand": tv_stand,
    "shelf": shelf,
    "floor_lamp": floor_lamp,
    "plant": plant,
    "ottoman": ottoman,
    "chair": chair,
}
