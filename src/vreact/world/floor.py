"""Free floor: where the launcher and the drone can stand in a room.

A placement is (launcher x, launcher y, heading): the launcher's foot at (x, y) and the
drone's start ``LAUNCH_DISTANCE`` m along ``heading`` (rad about z). It is free when both
are inside the room, clear of the walls and off every piece of furniture (footprints are
axis-aligned ``(x0, y0, x1, y1)`` rectangles, m). Pure geometry of the physical setup: the
room generator keeps enough free floor (``room.MIN_PLACEMENTS``) and the task samples its
throws from it (:mod:`vreact.task.throws`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vreact.world.launcher import LAUNCH_DISTANCE

WALL_MARGIN_LAUNCHER = 0.3  # m, launcher foot clearance from walls
WALL_MARGIN_DRONE = 0.45  # m, drone centre clearance from walls (half diagonal + margin)
FURNITURE_MARGIN_LAUNCHER = 0.05  # m
FURNITURE_MARGIN_DRONE = 0.35  # m

PLACEMENT_GRID = 0.1  # m, launcher positions are drawn from this grid (plus jitter)
PLACEMENT_HEADINGS = 72  # headings tried per grid point (5 degree steps)


def _blocked(
    footprints: Sequence[tuple[float, float, float, float]],
    x: np.ndarray,
    y: np.ndarray,
    margin: float,
) -> np.ndarray:
    rects = np.array(footprints).reshape(-1, 4)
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


def free_placements(
    width: float, depth: float, footprints: Sequence[tuple[float, float, float, float]]
) -> np.ndarray:
    """All free (launcher x, launcher y, heading) on a 0.1 m x 5 degree grid, shape (K, 3),
    in a ``width`` x ``depth`` m room (centred on the origin) with furniture ``footprints``."""
    hw, hd = width / 2 - WALL_MARGIN_LAUNCHER, depth / 2 - WALL_MARGIN_LAUNCHER
    xs = np.arange(-hw, hw + 1e-9, PLACEMENT_GRID)
    ys = np.arange(-hd, hd + 1e-9, PLACEMENT_GRID)
    lx, ly = (a.ravel() for a in np.meshgrid(xs, ys))
    keep = ~_blocked(footprints, lx, ly, FURNITURE_MARGIN_LAUNCHER)
    lx, ly = lx[keep], ly[keep]
    headings = np.linspace(-math.pi, math.pi, PLACEMENT_HEADINGS, endpoint=False)
    dx = lx[:, None] + LAUNCH_DISTANCE * np.cos(headings)[None, :]
    dy = ly[:, None] + LAUNCH_DISTANCE * np.sin(headings)[None, :]
    ok = (np.abs(dx) <= width / 2 - WALL_MARGIN_DRONE) & (
        np.abs(dy) <= depth / 2 - WALL_MARGIN_DRONE
    )
    ok &= ~_blocked(footprints, dx, dy, FURNITURE_MARGIN_DRONE)
    i, j = np.nonzero(ok)
    return np.column_stack([lx[i], ly[i], headings[j]])
