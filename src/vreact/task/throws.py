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


PLACEMENT_GRID = 0.1  # m, launcher positions are drawn from this grid (plus jitter)
PLACEMENT_HEADINGS = 72  # headings tried per grid point (5 degree steps)


def _blocked(layout: RoomLayout, x: np.ndarray, y: np.ndarray, margin: float) -> np.ndarray:
    rects = np.array([f.footprint for f in layout.furniture]).reshape(-1, 4)
    if rects.size == 0:
        return np.zeros(x.shape, dtype=bool)
    x, y = x[..., None], y[..., None]
    return np.any(
        (x >= rects[:, 0] - margin)
        & (x <= rects[:, 2] + margin)
        & (y >= rects[:, 1] - margin)
        & (y <= rects[:, 3] + margin),
        axis=-1,
    )


def valid_placements(layout: RoomLayout) -> np.ndarray:
    """All valid (launcher x, launcher y, heading) on a 0.1 m x 5 degree grid, shape (K, 3).

    Valid: the launcher's foot and the drone's start (2 m along the heading) are inside the
    room, clear of the walls and off every piece of furniture.
    """
    hw, hd = layout.width / 2 - WALL_MARGIN_LAUNCHER, layout.depth / 2 - WALL_MARGIN_LAUNCHER
    xs = np.arange(-hw, hw + 1e-9, PLACEMENT_GRID)
    ys = np.arange(-hd, hd + 1e-9, PLACEMENT_GRID)
    lx, ly = (a.ravel() for a in np.meshgrid(xs, ys))
    keep = ~_blocked(layout, lx, ly, FURNITURE_MARGIN_LAUNCHER)
    lx, ly = lx[keep], ly[keep]
    headings = np.linspace(-math.pi, math.pi, PLACEMENT_HEADINGS, endpoint=False)
    dx = lx[:, None] + LAUNCH_DISTANCE * np.cos(headings)[None, :]
    dy = ly[:, None] + LAUNCH_DISTANCE * np.sin(headings)[None, :]
    ok = (np.abs(dx) <= layout.width / 2 - WALL_MARGIN_DRONE) & (
        np.abs(dy) <= layout.depth / 2 - WALL_MARGIN_DRONE
    )
    ok &= ~_blocked(layout, dx, dy, FURNITURE_MARGIN_DRONE)
    i, j = np.nonzero(ok)
    return np.column_stack([lx[i], ly[i], headings[j]])


def _is_valid(layout: RoomLayout, lx: float, ly: float, heading: float) -> bool:
    dx, dy = lx + LAUNCH_DISTANCE * math.cos(heading), ly + LAUNCH_DISTANCE * math.sin(heading)
    return (
        layout.contains(lx, ly, WALL_MARGIN_LAUNCHER)
        and layout.contains(dx, dy, WALL_MARGIN_DRONE)
        and not layout.blocked(lx, ly, FURNITURE_MARGIN_LAUNCHER)
        and not layout.blocked(dx, dy, FURNITURE_MARGIN_DRONE)
    )


def sample_placement(
    layout: RoomLayout, rng: np.random.Generator
) -> tuple[tuple[float, float], float]:
    """A valid (launcher_xy, heading), uniform over the valid grid placements of ``layout``
    with sub-grid jitter (kept only if still valid). Never fails: every room is generated
    with enough free floor (``room.MIN_PLACEMENTS``)."""
    pairs = _placements(layout)
    if len(pairs) == 0:
        raise RuntimeError(
            f"scene {layout.index}: no free launcher/drone placement; "
            "the room is too cluttered (lower room.EXTRA_PIECES)"
        )
    lx, ly, heading = pairs[int(rng.integers(len(pairs)))]
    jitter = rng.uniform(-0.5, 0.5, 3) * [
        PLACEMENT_GRID,
        PLACEMENT_GRID,
        2 * math.pi / PLACEMENT_HEADINGS,
    ]
    cand = (lx + jitter[0], ly + jitter[1], math.remainder(heading + jitter[2], 2 * math.pi))
    if _is_valid(layout, *cand):
        lx, ly, heading = cand
    return (float(lx), float(ly)), float(heading)


_PLACEMENTS: dict[RoomLayout, np.ndarray] = {}


def _placements(layout: RoomLayout) -> np.ndarray:
    """Valid placements, cached per layout (the whole frozen layout is the key)."""
    if layout not in _PLACEMENTS:
        if len(_PLACEMENTS) >= 64:
            _PLACEMENTS.pop(next(iter(_PLACEMENTS)))
        _PLACEMENTS[layout] = valid_placements(layout)
    return _PLACEMENTS[layout]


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
