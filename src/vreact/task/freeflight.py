"""A throw's free flight: the object's trajectory with no drone in the room, and the
per-throw difficulty it defines.

The paper's difficulty counts the object's collisions with anything but the floor "before
the catch or the end" of an episode, so it depends on the agent: a catch ends the count
early, a drone in the way adds or removes a bounce. The *per-throw* difficulty here counts
them in the drone-free flight instead, until the flight ends by the task's rules (the object
touches the floor, comes to rest, or the 50 control steps run out), so it is the same for
every agent and can be a column of the throw table.

:func:`free_flight` rolls the throw out once in a private world with the drone's geoms made
non-colliding and the drone moved 50 m below the room (no catch volume either). The oracle
agents take their perfect forecast from the same roll-out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vreact.task import rules
from vreact.task.throws import Throw
from vreact.world.mujoco_world import MujocoWorld
from vreact.world.scene import KIND_BASKET, KIND_DRONE

AWAY_M = 50.0  # m: how far below the room the drone waits during a free flight


@dataclass(frozen=True)
class FreeFlight:
    """The drone-free flight of one throw."""

    trajectory: np.ndarray  # (steps + 1, 3) m, object positions (drone-start frame), step 0..
    landing: int  # control step in which the object first touches the floor (steps + 1: never)
    collisions: int  # distinct contacts with anything but the floor before the flight ends
    end: str  # how the flight ends by the rules: floor, rest or timeout (steps 1..50)
    end_step: int  # the control step in which it ends

    @property
    def difficulty(self) -> str:
        """easy / medium / difficult from :attr:`collisions` (:func:`rules.difficulty`)."""
        return rules.difficulty(self.collisions)


def free_flight(world: MujocoWorld, throw: Throw, steps: int = rules.MAX_STEPS) -> FreeFlight:
    """Roll ``throw`` out for ``steps`` control steps with no drone in the room.

    The trajectory runs the full ``steps`` (after the landing too: the object bounces and
    rolls); the collisions are counted only until the flight ends by the rules, as in an
    episode."""
    world.reset(throw)
    m, sm = world.model, world.scene
    drone_geoms = np.flatnonzero((sm.geom_kind == KIND_DRONE) | (sm.geom_kind == KIND_BASKET))
    m.geom_contype[drone_geoms] = 0
    m.geom_conaffinity[drone_geoms] = 0
    world.displace_drone(np.array([0.0, 0.0, -AWAY_M]))
    tracker = rules.EpisodeTracker()
    traj = [world.object_position()]
    landing = steps + 1
    end, end_step = rules.TIMEOUT, steps
    for i in range(1, steps + 1):
        ev = world.step(np.zeros(3))
        if ev.touched_floor:
            landing = min(landing, i)
        p = world.object_position()
        traj.append(p)
        if tracker.termination_reason is None:
            reason = tracker.update(
                new_hits=ev.new_hits,
                touched_floor=ev.touched_floor,
                rel_object=p - world.drone_position(),
                speed=float(np.linalg.norm(world.object_velocity())),
                angular_speed=world.object_angular_speed(),
            )
            if reason is not None:
                end, end_step = reason, i
    return FreeFlight(
        trajectory=np.array(traj),
        landing=landing,
        collisions=tracker.collisions,
        end=end,
        end_step=end_step,
    )
