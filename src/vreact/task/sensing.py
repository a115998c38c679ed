"""When the agent senses: perception-to-action latency and the camera's frame rate (issue 32,
item 5; the env's ``latency_ms`` and ``camera_hz`` options).

The env's default senses as the paper does: a frame every 50 Hz control step, seen by the
decision of that same step. Two options change that, each a whole number of control steps
(:data:`CONTROL_PERIOD_MS`):

- ``latency_ms`` L (a multiple of 20 ms): the decision at control step t sees only what was
  sensed at step t - L / 20 ms or before: the newest frame taken by then with the two taken
  before it, and the proprioception (when the env gives it) of step t - L. The action still
  applies at step t.
- ``camera_hz`` f (50 / k for a whole k: 50, 25, 12.5, 10, ...): a frame is taken only at the
  control steps that are multiples of k (step 0, the launch, is one); the 3-frame stack
  holds the last 3 frames taken.

With either set, the observation also holds ``frame_steps`` (int32, (3,)): the control step
each of the stacked frames was taken in, oldest first (the env's ``info["step"]`` counts
the same steps). While fewer than 3 frames have been taken, the oldest is repeated with its
step; before any frame is old enough to be seen (a latency longer than the 2 passive
warm-up steps), the frames are black and their steps -1. In ``oracle`` camera mode the
observed ``camera`` angles are those of the newest stacked frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CONTROL_PERIOD_MS = 20.0  # ms, one control step (50 Hz)
CAMERA_HZ = 1000.0 / CONTROL_PERIOD_MS  # the default frame rate: one frame per control step
MAX_LATENCY_MS = 1000.0  # ms: an episode lasts 50 control steps (1 s)
STACK = 3  # frames per observation
NO_FRAME = -1  # frame_steps entry of a frame not taken yet (the frame is black)


def latency_steps(latency_ms: float) -> int:
    """``latency_ms`` as whole control steps, else a ValueError naming the fix."""
    ok = isinstance(latency_ms, int | float) and not isinstance(latency_ms, bool)
    if not ok or not math.isfinite(latency_ms) or not 0 <= latency_ms <= MAX_LATENCY_MS:
        raise ValueError(
            f"latency_ms must be a number of ms in [0, {MAX_LATENCY_MS:g}], got {latency_ms!r}"
        )
    k = latency_ms / CONTROL_PERIOD_MS
    if abs(k - round(k)) > 1e-9:
        raise ValueError(
            f"latency_ms {latency_ms!r} is not a whole number of {CONTROL_PERIOD_MS:g} ms "
            f"control steps; use a multiple of {CONTROL_PERIOD_MS:g} (e.g. 0, 20, 40, 80)"
        )
    return round(k)


def frame_every(camera_hz: float) -> int:
    """The control steps between two frames at ``camera_hz``, else a ValueError."""
    ok = isinstance(camera_hz, int | float) and not isinstance(camera_hz, bool)
    if not ok or not math.isfinite(camera_hz) or not 0 < camera_hz <= CAMERA_HZ:
        raise ValueError(f"camera_hz must be in (0, {CAMERA_HZ:g}] Hz, got {camera_hz!r}")
    k = CAMERA_HZ / camera_hz
    if abs(k - round(k)) > 1e-9:
        raise ValueError(
            f"camera_hz {camera_hz!r}: a frame must come every whole number of control "
            f"steps; use {CAMERA_HZ:g} / k Hz (e.g. 50, 25, 12.5, 10)"
        )
    return round(k)


@dataclass(frozen=True)
class SensorTiming:
    """The sensor's timing in control steps: ``latency`` between sensing and the decision
    that sees it, a frame every ``frame_every`` steps."""

    latency: int = 0
    frame_every: int = 1

    @classmethod
    def of(cls, latency_ms: float, camera_hz: float) -> SensorTiming:
        return cls(latency_steps(latency_ms), frame_every(camera_hz))

    @property
    def default(self) -> bool:
        """Whether this is the paper's sensing (every frame, seen at once)."""
        return self.latency == 0 and self.frame_every == 1

    def takes_frame(self, step: int) -> bool:
        return step % self.frame_every == 0


class SensorBuffer:
    """What was sensed so far in an episode, and what a decision may see of it."""

    def __init__(self, timing: SensorTiming, frame_shape: tuple[int, int, int]):
        self.timing = timing
        self.frame_shape = frame_shape  # (3, S, S) uint8
        self.reset()

    def reset(self) -> None:
        self.frames: list[tuple[int, np.ndarray, np.ndarray]] = []  # (step, frame, camera)
        self.proprio: dict[int, np.ndarray] = {}

    def add(self, step: int, frame: np.ndarray | None, camera, proprio) -> None:
        """What step ``step`` sensed: its frame (None: no frame taken), the camera angles
        it was taken with (rad), the drone's proprioception (None: not observed)."""
        if frame is not None:
            self.frames.append((int(step), frame, np.asarray(camera, dtype=np.float32)))
        if proprio is not None:
            self.proprio[int(step)] = proprio

    def observe(self, step: int) -> dict:
        """The decision at ``step``'s view: ``frames`` (9, S, S), ``frame_steps`` (3,),
        ``camera`` of the newest frame, ``proprio`` of step - latency (if observed)."""
        seen = step - self.timing.latency
        taken = [f for f in self.frames if f[0] <= seen][-STACK:]
        if taken:
            taken = [taken[0]] * (STACK - len(taken)) + taken
            frames = np.concatenate([f[1] for f in taken], axis=0)
            steps = np.array([f[0] for f in taken], dtype=np.int32)
            camera = taken[-1][2]
        else:
            c, s, _ = self.frame_shape
            frames = np.zeros((STACK * c, s, s), dtype=np.uint8)
            steps = np.full(STACK, NO_FRAME, dtype=np.int32)
            camera = np.zeros(2, dtype=np.float32)
        out = {"frames": frames, "frame_steps": steps, "camera": camera}
        if self.proprio:
            out["proprio"] = self.proprio[max(min(seen, max(self.proprio)), min(self.proprio))]
        return out
