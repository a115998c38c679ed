"""Sampling throws: where the launcher stands, where the drone starts, how the object flies.

Per throw (REFERENCE.md): force uniform in [40, 60] N, elevation uniform in [45, 60] deg,
azimuth uniform in [-30, 30] deg about the launcher-to-drone direction. The launcher and
the drone (2 m apart) stand on free floor: inside the room, away from the walls and off
every piece of furniture.
"""

from __future__ import annotations

import math

import numpy as np

from vreact.task.splits import resolve_categories, scenes_of
from vreact.world.launcher import (
    AZIMUTH_RANGE,
    ELEVATION_RANGE,
    FORCE_RANGE,
    LAUNCH_DISTANCE,
    Throw,
)
from vreact.world.room import RoomLayout, generate_room

WALL_MARGIN_LAUNCHER = 0.3  # m, launcher foot clearance from walls
WALL_MARGIN_DRONE = 0.45  # m, drone centre clearance from walls (half diagonal + margin)
FURNITURE_MARGIN_LAUNCHER = 0.05  # m
FURNITURE_MARGIN_DRONE = 0.35  # m


def sample_placement(
    layout: RoomLayout, rng: np.random.Generator, max_tries: int = 2000
) -> tuple[tuple[float, float], float]:
    """A valid (launcher_xy, heading) in ``layout``, by rejection sampling."""
    for _ in range(max_tries):
        lx = rng.uniform(-layout.width / 2, layout.width / 2)
        ly = rng.uniform(-layout.depth / 2, layout.depth / 2)
        heading = rng.uniform(-math.pi, math.pi)
        dx, dy = lx + LAUNCH_DISTANCE * math.cos(heading), ly + LAUNCH_DISTANCE * math.sin(heading)
        if not layout.contains(lx, ly, WALL_MARGIN_LAUNCHER) or not layout.contains(
            dx, dy, WALL_MARGIN_DRONE
        ):
            continue
        if layout.blocked(lx, ly, FURNITURE_MARGIN_LAUNCHER) or layout.blocked(
            dx, dy, FURNITURE_MARGIN_DRONE
        ):
            continue
        return (float(lx), float(ly)), float(heading)
    raise RuntimeError(
        f"scene {layout.index}: no free launcher/drone placement in {max_tries} tries"
    )


def sample_throw(
    rng: np.random.Generator,
    split: str = "train",
    categories: str | list[str] | tuple[str, ...] | None = None,
    scene: int | None = None,
    throw_id: int = -1,
) -> Throw:
    """One random throw from ``split`` (uniform over its scenes and the given categories)."""
    scenes = scenes_of(split)
    cats = resolve_categories(categories)
    scene_index = int(scenes[rng.integers(len(scenes))]) if scene is None else int(scene)
    category = cats[int(rng.integers(len(cats)))]
    layout = _layout(scene_index)
    launcher_xy, heading = sample_placement(layout, rng)
    return Throw(
        scene=scene_index,
        category=category,
        launcher_xy=launcher_xy,
        heading=heading,
        force=float(rng.uniform(*FORCE_RANGE)),
        elevation=float(rng.uniform(*ELEVATION_RANGE)),
        azimuth=float(rng.uniform(*AZIMUTH_RANGE)),
        throw_id=throw_id,
    )


_LAYOUTS: dict[int, RoomLayout] = {}


def _layout(index: int) -> RoomLayout:
    if index not in _LAYOUTS:
        _LAYOUTS[index] = generate_room(index)
    return _LAYOUTS[index]
