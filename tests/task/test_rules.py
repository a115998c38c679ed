"""The task's rules: difficulty, reward, and how an episode ends."""

from __future__ import annotations

import numpy as np
import pytest

from vreact.task import rules
from vreact.task.rules import (
    CAUGHT,
    FLOOR,
    MAX_STEPS,
    REST,
    REST_ANGULAR_SPEED,
    REST_SPEED,
    REST_STEPS,
    TIMEOUT,
    EpisodeTracker,
)
from vreact.world import drone as drone_mod

IN_BASKET = np.array([0.0, 0.0, drone_mod.DRONE_HALF[2] + drone_mod.BASKET_HEIGHT / 2])
FAR = np.array([1.5, 0.0, 0.5])


def _update(t: EpisodeTracker, *, rel=FAR, floor=False, hits=0, speed=3.0, ang=0.0):
    return t.update(
        new_hits=hits, touched_floor=floor, rel_object=rel, speed=speed, angular_speed=ang
    )


@pytest.mark.parametrize(
    "collisions, expected",
    [(0, "easy"), (1, "medium"), (2, "difficult"), (3, "difficult"), (17, "difficult")],
)
def test_difficulty(collisions, expected):
    assert rules.difficulty(collisions) == expected


def test_constants_match_the_spec():
    assert MAX_STEPS == 50 and rules.N_PASSIVE_FRAMES == 3
    assert rules.DISTANCE_PENALTY == 0.01
    assert REST_STEPS * 0.02 == pytest.approx(0.1)  # "at rest for 0.1 s"


def test_reward_caught_and_not_caught():
    d, o = np.array([0.0, 0.0, 0.0]), np.array([3.0, 4.0, 0.0])  # 5 m apart
    r, terms = rules.reward(False, d, o)
    assert r == pytest.approx(-0.05)
    assert terms == {"success": 0.0, "distance": pytest.approx(-0.05)}
    r, terms = rules.reward(True, d, o)
    assert r == pytest.approx(0.95)
    assert terms["success"] == 1.0
    assert terms["success"] + terms["distance"] == pytest.approx(r)
    assert rules.reward(True, o, o)[0] == 1.0


def test_in_basket_volume():
    lo = drone_mod.DRONE_HALF[2]
    a = drone_mod.BASKET_INNER_HALF
    assert drone_mod.in_basket(IN_BASKET)
    assert drone_mod.in_basket([a, -a, lo])
    assert drone_mod.in_basket([0, 0, lo + drone_mod.BASKET_HEIGHT])
    assert not drone_mod.in_basket([a + 0.01, 0, lo + 0.05])
    assert not drone_mod.in_basket([0, -a - 0.01, lo + 0.05])
    assert not drone_mod.in_basket([0, 0, lo - 0.01])  # under the basket floor
    assert not drone_mod.in_basket([0, 0, lo + drone_mod.BASKET_HEIGHT + 0.01])


def test_tracker_counts_steps_and_collisions():
    t = EpisodeTracker()
    assert _update(t, hits=1) is None
    assert _update(t, hits=0) is None
    assert _update(t, hits=2) is None
    assert t.steps == 3 and t.collisions == 3 and t.termination_reason is None


def test_caught_when_the_object_is_in_the_basket():
    t = EpisodeTracker()
    _update(t)
    assert _update(t, rel=IN_BASKET) == CAUGHT
    assert t.termination_reason == CAUGHT


def test_caught_wins_over_floor_in_the_same_step():
    t = EpisodeTracker()
    assert _update(t, rel=IN_BASKET, floor=True) == CAUGHT


def test_floor_ends_the_episode():
    t = EpisodeTracker()
    _update(t)
    assert _update(t, floor=True) == FLOOR


def test_rest_after_rest_steps_slow_steps():
    t = EpisodeTracker()
    slow = dict(speed=REST_SPEED / 2, ang=REST_ANGULAR_SPEED / 2)
    for _ in range(REST_STEPS - 1):
        assert _update(t, **slow) is None
    assert _update(t, **slow) == REST


def test_rest_needs_consecutive_slow_steps():
    t = EpisodeTracker()
    slow = dict(speed=0.0, ang=0.0)
    for _ in range(REST_STEPS - 1):
        _update(t, **slow)
    assert _update(t, speed=1.0) is None  # a fast step resets the count
    assert t.still_steps == 0
    for _ in range(REST_STEPS - 1):
        assert _update(t, **slow) is None
    assert _update(t, **slow) == REST


def test_spinning_object_is_not_at_rest():
    t = EpisodeTracker()
    for _ in range(2 * REST_STEPS):
        assert _update(t, speed=0.0, ang=2 * REST_ANGULAR_SPEED) is None


def test_timeout_at_max_steps():
    t = EpisodeTracker()
    for _ in range(MAX_STEPS - 1):
        assert _update(t) is None
    assert _update(t) == TIMEOUT
    assert t.steps == MAX_STEPS


def test_floor_on_the_last_step_is_floor_not_timeout():
    t = EpisodeTracker()
    for _ in range(MAX_STEPS - 1):
        _update(t)
    assert _update(t, floor=True) == FLOOR
