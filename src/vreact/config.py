"""The env's typed, validated configuration (:class:`EnvConfig`). Validation happens at
construction, so a bad value fails early with the allowed range in the message.

The jobs' configs and the named presets (``cpu``, ``paper``) are in :mod:`vreact.configs`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

CAMERA_MODES = ("agent", "fixed", "oracle")
IMAGE_SIZE_RANGE = (16, 480)  # px (the offscreen framebuffer is 640 x 480)


def check_image_size(size) -> int:
    """An ego frame size (px) the renderer can make, else a ValueError naming it."""
    lo, hi = IMAGE_SIZE_RANGE
    if isinstance(size, bool) or not isinstance(size, int) or not lo <= size <= hi:
        raise ValueError(f"image_size must be an integer in [{lo}, {hi}] px, got {size!r}")
    return size


@dataclass(frozen=True)
class EnvConfig:
    """Arguments of :class:`vreact.env.DroneCatchEnv` (see its docstring)."""

    split: str = "train"
    image_size: int = 64  # px, square ego frames
    camera_mode: str = "agent"
    mobility: float = 1.0  # fraction of the maximum acceleration (25 m/s^2)
    movement_noise: float = 0.0  # m, std of the Gaussian displacement added per step
    proprioception: bool = False
    categories: tuple[str, ...] | None = None  # None: all 20
    launch_tau: float = 0.03  # s, launcher force duration (force-to-velocity model)
    latency_ms: float = 0.0  # ms, perception-to-action latency (vreact.task.sensing)
    camera_hz: float = 50.0  # Hz, ego camera frame rate (50: a frame every control step)

    def __post_init__(self) -> None:
        from vreact.task.splits import SPLITS, resolve_categories

        if self.split not in SPLITS:
            raise ValueError(f"unknown split {self.split!r}; allowed: {', '.join(SPLITS)}")
        check_image_size(self.image_size)
        if self.camera_mode not in CAMERA_MODES:
            raise ValueError(
                f"unknown camera_mode {self.camera_mode!r}; allowed: {', '.join(CAMERA_MODES)}"
            )
        if not (
            isinstance(self.mobility, int | float)
            and math.isfinite(self.mobility)
            and 0 < self.mobility <= 1
        ):
            raise ValueError(f"mobility must be in (0, 1], got {self.mobility!r}")
        if not (
            isinstance(self.movement_noise, int | float)
            and math.isfinite(self.movement_noise)
            and self.movement_noise >= 0
        ):
            raise ValueError(
                f"movement_noise must be a finite std >= 0 (m), got {self.movement_noise!r}"
            )
        if not (
            isinstance(self.launch_tau, int | float)
            and math.isfinite(self.launch_tau)
            and 0 < self.launch_tau <= 1
        ):
            raise ValueError(f"launch_tau must be in (0, 1] s, got {self.launch_tau!r}")
        if not isinstance(self.proprioception, bool | np.bool_):
            raise ValueError(f"proprioception must be True or False, got {self.proprioception!r}")
        object.__setattr__(self, "proprioception", bool(self.proprioception))
        if self.categories is not None:
            object.__setattr__(self, "categories", resolve_categories(self.categories))
        self.sensor_timing()  # latency_ms, camera_hz: whole control steps (their errors)

    def sensor_timing(self):
        """The sensor's timing in control steps (:class:`vreact.task.sensing.SensorTiming`)."""
        from vreact.task.sensing import SensorTiming

        return SensorTiming.of(self.latency_ms, self.camera_hz)

    def record(self) -> dict:
        """The config as records hold it: every field, but the sensor's timing only where it
        is not the default (so the records made before it existed still match)."""
        d = dataclasses.asdict(self)
        for k in SENSING_FIELDS:
            if d[k] == SENSING_DEFAULTS[k]:
                del d[k]
        return d


SENSING_FIELDS = ("latency_ms", "camera_hz")
SENSING_DEFAULTS = {"latency_ms": 0.0, "camera_hz": 50.0}
