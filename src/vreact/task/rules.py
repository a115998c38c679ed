"""Catch, termination, difficulty and reward: the task's rules, independent of the backend."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vreact.world.drone import in_basket

MAX_STEPS = 50  # control steps per episode (1 s at 50 Hz), the passive warm-up included
N_PASSIVE_FRAMES = 3  # frames observed before the first action (the drone holds still)
REST_SPEED = 0.05  # m/s: the object is "at rest" below this speed ...
REST_ANGULAR_SPEED = 0.5  # rad/s ... and this angular speed ...
REST_STEPS = 5  # ... for this many consecutive control steps
DISTANCE_PENALTY = 0.01  # reward per metre of drone-object distance per step

# termination reasons
CAUGHT, FLOOR, REST, TIMEOUT = "caught", "floor", "rest", "timeout"
DIFFICULTIES = ("easy", "medium", "difficult")


def difficulty(collisions: int) -> str:
    """easy: no collision with anything but the floor and basket; medium: one; difficult: more."""
    return DIFFICULTIES[min(int(collisions), 2)]


def reward(caught: bool, drone_pos: np.ndarray, object_pos: np.ndarray) -> tuple[float, dict]:
    """The paper's reward ``1{caught} - 0.01 * ||drone - object||`` and its terms."""
    dist = float(np.linalg.norm(np.asarray(drone_pos) - np.asarray(object_pos)))
    terms = {"success": float(caught), "distance": -DISTANCE_PENALTY * dist}
    return terms["success"] + terms["distance"], terms


@dataclass
class EpisodeTracker:
    """Keeps the per-episode counters the rules need."""

    steps: int = 0
    collisions: int = 0
    still_steps: int = 0
    termination_reason: str | None = None  # caught | floor | rest | timeout; None: not over

    def update(
        self,
        *,
        new_hits: int,
        touched_floor: bool,
        rel_object: np.ndarray,
        speed: float,
        angular_speed: float,
        entered_basket: bool = False,
    ) -> str | None:
        """Advance one control step; returns the termination reason, if the episode ended."""
        self.steps += 1
        self.collisions += int(new_hits)
        slow = speed < REST_SPEED and angular_speed < REST_ANGULAR_SPEED
        self.still_steps = self.still_steps + 1 if slow else 0
        if entered_basket or in_basket(rel_object):
            self.termination_reason = CAUGHT
        elif touched_floor:
            self.termination_reason = FLOOR
        elif self.still_steps >= REST_STEPS:
            self.termination_reason = REST
        elif self.steps >= MAX_STEPS:
            self.termination_reason = TIMEOUT
        return self.termination_reason
