"""The launcher and its force-to-velocity model (the throws themselves, with their ranges, are
the task's: :class:`vreact.task.throws.Throw`).

A throw is a force magnitude ``F`` (N), an elevation (deg above the horizontal) and an
azimuth (deg about the launcher-to-drone direction, counter-clockwise seen from above).
The launcher applies the force for ``LAUNCH_IMPULSE_DURATION`` seconds, so the launch
velocity is ``v0 = F * tau / m`` along the throw direction: heavier objects fly slower
(0.2 kg: 6-9 m/s; 1 kg: 1.2-1.8 m/s with the calibrated tau = 0.03 s, 1.5 control steps).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

LAUNCHER_HEIGHT = 1.8  # m above the floor
LAUNCH_DISTANCE = 2.0  # m, horizontal launcher-to-drone distance at the start
LAUNCH_IMPULSE_DURATION = 0.03  # seconds (tau; calibrated, see docs/calibration.md)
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
