"""The small interface between the task/environment and a physics-and-rendering backend.

Everything crossing it is in the *drone-start frame*: origin at the drone's centre when the
throw starts, x towards the launcher (horizontally), z up, y to the left. Units: m, m/s,
m/s^2, rad. The only backend is :class:`vreact.world.mujoco_world.MujocoWorld`; another
(e.g. a different simulator) implements the same methods.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class Launch(Protocol):
    """What a world needs of a throw (the task's :class:`vreact.task.throws.Throw`): the
    room, the object, where the launcher and the drone stand and how hard it throws."""

    @property
    def scene(self) -> int: ...  # room index
    @property
    def category(self) -> str: ...  # object category
    @property
    def heading(self) -> float: ...  # rad about z, launcher-to-drone direction
    @property
    def force(self) -> float: ...  # N
    @property
    def elevation(self) -> float: ...  # degrees above the horizontal
    @property
    def azimuth(self) -> float: ...  # degrees about the heading
    @property
    def launcher_pos(self) -> np.ndarray: ...  # m, world frame
    @property
    def drone_start(self) -> np.ndarray: ...  # m, world frame


@dataclass
class StepEvents:
    """What happened to the thrown object during one control step."""

    new_hits: int = 0  # distinct new contacts with anything but the floor and the basket
    touched_floor: bool = False
    touched_basket: bool = False
    entered_basket: bool = False  # the object's centre was inside the basket's volume at
    # some physics step (the step stops there: a catch freezes the world)


class World(ABC):
    control_timestep: float  # seconds

    @abstractmethod
    def reset(self, throw: Launch) -> None:
        """Place launcher, drone and object for ``throw``; the object leaves the launcher now."""

    @abstractmethod
    def step(self, acceleration: np.ndarray) -> StepEvents:
        """Advance one control step with the drone's commanded acceleration (m/s^2, already
        clipped to the limits); the drone's speed is capped at its maximum."""

    @abstractmethod
    def displace_drone(self, delta: np.ndarray) -> None:
        """Move the drone by ``delta`` m (movement noise)."""

    @abstractmethod
    def drone_position(self) -> np.ndarray: ...

    @abstractmethod
    def drone_velocity(self) -> np.ndarray: ...

    @abstractmethod
    def object_position(self) -> np.ndarray: ...

    @abstractmethod
    def object_velocity(self) -> np.ndarray: ...

    @abstractmethod
    def object_angular_speed(self) -> float:
        """rad/s"""

    @abstractmethod
    def render_ego(self, pitch: float, yaw: float, size: int) -> np.ndarray:
        """(size, size, 3) uint8 view of the ego camera turned by ``pitch`` and ``yaw`` (rad,
        relative to the drone-start frame: yaw 0 looks at the launcher, pitch > 0 up)."""

    @abstractmethod
    def render_third_person(
        self, width: int, height: int, markers: list[tuple[np.ndarray, float, tuple]] | None = None
    ) -> np.ndarray:
        """(height, width, 3) uint8 view from a fixed spot in the room; ``markers`` are
        (position in the drone-start frame, radius m, rgba) spheres drawn in."""

    def close(self) -> None:  # noqa: B027 - optional hook
        pass


def camera_axes(pitch: float, yaw: float) -> np.ndarray:
    """3x3 matrix whose columns are the camera's right, up and backward (-viewing) axes in
    the drone-start frame, MuJoCo's camera convention."""
    cp, sp, cy, sy = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    forward = np.array([cp * cy, cp * sy, sp])
    right = np.array([sy, -cy, 0.0])
    up = np.cross(right, forward)
    return np.column_stack([right, up, -forward])


def look_at_angles(rel: np.ndarray) -> tuple[float, float]:
    """(pitch, yaw) in rad that point the camera along ``rel`` (drone-start frame).

    Our frame's equivalent of the paper's ``yaw = atan(px / pz)``, ``pitch = atan(py / pz)``
    (Unity: z forward, y up).
    """
    x, y, z = (float(v) for v in rel)
    return float(np.arctan2(z, np.hypot(x, y))), float(np.arctan2(y, x))
