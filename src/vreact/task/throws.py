"""Sampling throws: where the launcher stands, where the drone starts, how the object flies.

Per throw (REFERENCE.md): force uniform in [40, 60] N, elevation uniform in [45, 60] deg,
azimuth uniform in [-30, 30] deg about the launcher-to-drone direction. The launcher and
the drone (2 m apart) stand on free floor: inside the room, away from the walls and off
every piece of furniture.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from vreact.task.splits import resolve_categories, scenes_of, split_of_scene
from vreact.world.drone import START_HEIGHT
from vreact.world.floor import (
    FURNITURE_MARGIN_DRONE,
    FURNITURE_MARGIN_LAUNCHER,
    PLACEMENT_GRID,
    PLACEMENT_HEADINGS,
    WALL_MARGIN_DRONE,
    WALL_MARGIN_LAUNCHER,
    free_placements,
)
from vreact.world.launcher import LAUNCH_DISTANCE, LAUNCHER_HEIGHT
from vreact.world.objects import get_category
from vreact.world.room import RoomLayout, generate_room

FORCE_RANGE = (40.0, 60.0)  # N
ELEVATION_RANGE = (45.0, 60.0)  # degrees
AZIMUTH_RANGE = (-30.0, 30.0)  # degrees


@dataclass(frozen=True)
class Throw:
    """Everything that defines one throw (and so one episode's initial state).

    ``launcher_xy`` is the launcher's floor position in the room's world frame (m);
    ``heading`` the launcher-to-drone direction (rad about z); the drone starts
    ``LAUNCH_DISTANCE`` m along it, at ``START_HEIGHT``, facing the launcher.
    """

    scene: int
    category: str
    launcher_xy: tuple[float, float]
    heading: float  # rad
    force: float  # N
    elevation: float  # degrees
    azimuth: float  # degrees
    throw_id: int = -1  # row in the canonical throw table; -1 for ad-hoc throws

    def __post_init__(self) -> None:
        split_of_scene(self.scene)
        object.__setattr__(self, "category", get_category(self.category).name)
        for name, value in (
            ("force", self.force),
            ("elevation", self.elevation),
            ("azimuth", self.azimuth),
            ("heading", self.heading),
        ):
            if not math.isfinite(value):
                raise ValueError(f"throw {name} must be finite, got {value!r}")
        if self.force <= 0:
            raise ValueError(f"throw force must be > 0 N, got {self.force}")
        if not -90.0 < self.elevation < 90.0:
            raise ValueError(f"throw elevation must be in (-90, 90) degrees, got {self.elevation}")

    @property
    def launcher_pos(self) -> np.ndarray:
        return np.array([self.launcher_xy[0], self.launcher_xy[1], LAUNCHER_HEIGHT])

    @property
    def drone_start(self) -> np.ndarray:
        d = np.array([math.cos(self.heading), math.sin(self.heading)]) * LAUNCH_DISTANCE
        return np.array([self.launcher_xy[0] + d[0], self.launcher_xy[1] + d[1], START_HEIGHT])

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Throw:
        d = dict(d)
        d["launcher_xy"] = tuple(float(v) for v in d["launcher_xy"])
        return cls(**{k: d[k] for k in (f.name for f in dataclasses.fields(cls)) if k in d})


def valid_placements(layout: RoomLayout) -> np.ndarray:
    """All valid (launcher x, launcher y, heading) on a 0.1 m x 5 degree grid, shape (K, 3).

    Valid: the launcher's foot and the drone's start (2 m along the heading) are inside the
    room, clear of the walls and off every piece of furniture (:mod:`vreact.world.floor`).
    """
    return free_placements(layout.width, layout.depth, [f.footprint for f in layout.furniture])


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
