"""The launcher and its force-to-velocity model.

A throw is a force magnitude ``F`` (N), an elevation (deg above the horizontal) and an
azimuth (deg about the launcher-to-drone direction, counter-clockwise seen from above).
The launcher applies the force for ``LAUNCH_IMPULSE_DURATION`` seconds, so the launch
velocity is ``v0 = F * tau / m`` along the throw direction: heavier objects fly slower
(0.2 kg: 6-9 m/s; 1 kg: 1.2-1.8 m/s with the calibrated tau = 0.03 s, 1.5 control steps).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

LAUNCHER_HEIGHT = 1.8  # m above the floor
LAUNCH_DISTANCE = 2.0  # m, horizontal launcher-to-drone distance at the start
LAUNCH_IMPULSE_DURATION = 0.03  # seconds (tau; calibrated, see docs/calibration.md)
FORCE_RANGE = (40.0, 60.0)  # N
ELEVATION_RANGE = (45.0, 60.0)  # degrees
AZIMUTH_RANGE = (-30.0, 30.0)  # degrees
BODY_NAME = "launcher"


def launch_direction(heading: float, elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """Unit throw direction in the world frame; ``heading`` (rad) is the launcher-to-drone
    direction's angle about z."""
    az = heading + math.radians(azimuth_deg)
    el = math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def launch_velocity(
    force: float,
    mass: float,
    heading: float,
    elevation_deg: float,
    azimuth_deg: float,
    tau: float = LAUNCH_IMPULSE_DURATION,
) -> np.ndarray:
    """Launch velocity (m/s, world frame): ``F * tau / m`` along the throw direction."""
    return force * tau / mass * launch_direction(heading, elevation_deg, azimuth_deg)


def add_launcher(spec: mujoco.MjSpec) -> None:
    """A visual-only launcher (stand and barrel) on a mocap body placed per throw."""
    G = mujoco.mjtGeom
    body = spec.worldbody.add_body(name=BODY_NAME, mocap=True, pos=[0, 0, LAUNCHER_HEIGHT])
    dark, accent = [0.2, 0.22, 0.25, 1], [0.8, 0.1, 0.1, 1]
    body.add_geom(
        name="launcher_pole",
        type=G.mjGEOM_CYLINDER,
        pos=[0, 0, -LAUNCHER_HEIGHT / 2 - 0.05],
        size=[0.025, LAUNCHER_HEIGHT / 2 - 0.05, 0],
        rgba=dark,
        contype=0,
        conaffinity=0,
    )
    body.add_geom(
        name="launcher_foot",
        type=G.mjGEOM_CYLINDER,
        pos=[0, 0, -LAUNCHER_HEIGHT + 0.01],
        size=[0.2, 0.01, 0],
        rgba=dark,
        contype=0,
        conaffinity=0,
    )
    # barrel: a cylinder (local z) tilted 40 degrees about y, i.e. raised 50 degrees above
    # the local +x axis (the throw heading), ending at the launch point
    tilt = math.radians(40.0)
    axis = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    body.add_geom(
        name="launcher_barrel",
        type=G.mjGEOM_CYLINDER,
        pos=list(-0.17 * axis),
        quat=[math.cos(tilt / 2), 0, math.sin(tilt / 2), 0],
        size=[0.07, 0.14, 0],
        rgba=accent,
        contype=0,
        conaffinity=0,
    )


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
        from vreact.world.objects import get_category
        from vreact.world.room import split_of_scene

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
        from vreact.world.drone import START_HEIGHT

        d = np.array([math.cos(self.heading), math.sin(self.heading)]) * LAUNCH_DISTANCE
        return np.array([self.launcher_xy[0] + d[0], self.launcher_xy[1] + d[1], START_HEIGHT])

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Throw:
        d = dict(d)
        d["launcher_xy"] = tuple(float(v) for v in d["launcher_xy"])
        return cls(**{k: d[k] for k in (f.name for f in dataclasses.fields(cls)) if k in d})
