"""Per-throw facts: free-flight difficulty and the physical ceiling (vreact.task.throwfacts)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vreact.errors import UsageError
from vreact.task import rules, throwfacts
from vreact.task.freeflight import FreeFlight, free_flight
from vreact.task.table import canonical_table
from vreact.world.drone import BASKET_HEIGHT, BASKET_INNER_HALF, DRONE_HALF, in_basket
from vreact.world.mujoco_world import MujocoWorld

DT = 0.02  # s, control timestep


def _flight(pos, landing=51, end="timeout", end_step=50, collisions=0) -> FreeFlight:
    traj = np.tile(np.asarray(pos, dtype=float), (51, 1))
    return FreeFlight(traj, landing, collisions, end, end_step)


def test_reach_gap_is_zero_exactly_when_a_drone_in_the_cube_catches():
    rng = np.random.default_rng(0)
    for _ in range(300):
        rel = rng.uniform(-1.5, 1.5, 3)
        reach = rng.uniform(0, 1)
        gap = throwfacts.reach_gap(rel, reach)
        # brute force: a grid of drone positions in the cube
        g = np.linspace(-reach, reach, 41)
        d = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
        r = rel - d  # the object relative to each drone position
        inside = (
            (np.abs(r[:, 0]) <= BASKET_INNER_HALF)
            & (np.abs(r[:, 1]) <= BASKET_INNER_HALF)
            & (r[:, 2] >= DRONE_HALF[2])
            & (r[:, 2] <= DRONE_HALF[2] + BASKET_HEIGHT)
        )
        sub = rng.choice(len(d), 20, replace=False)  # the mask is the task's own rule
        assert [in_basket(r[i]) for i in sub] == inside[sub].tolist()
        caught = bool(inside.any())
        if gap < -0.03:
            assert caught
        if gap > 0.03:
            assert not caught


def test_first_reachable_step_follows_the_acceleration_limit():
    # the object waits 1 m ahead at basket height: the basket must cover 1 - 0.14 m along x,
    # 0.5 * 25 m/s^2 * tau^2 >= 0.86 m -> tau >= 0.2623 s -> 14 control steps of motion
    f = throwfacts.facts_of(7, "apple", _flight([1.0, 0.0, 0.15]), DT)
    moving = int(np.ceil(np.sqrt(0.86 / 12.5) / DT))
    assert f.reachable and f.first_reachable_step == rules.N_PASSIVE_FRAMES - 1 + moving
    assert f.reach_gap_m == 0.0
    # the same object landing first is out of reach, and the gap says by how much
    early = throwfacts.facts_of(7, "apple", _flight([1.0, 0.0, 0.15], landing=10), DT)
    assert not early.reachable and early.first_reachable_step == -1
    reach9 = 0.5 * 25.0 * ((9 - 2) * DT) ** 2
    assert early.reach_gap_m == pytest.approx(1.0 - 0.14 - reach9)
    # a flight that comes to rest ends the chances at its end step
    rest = throwfacts.facts_of(7, "apple", _flight([1.0, 0, 0.15], end="rest", end_step=12), DT)
    assert not rest.reachable


def test_difficulty_comes_from_the_flight_collisions():
    for c, d in [(0, "easy"), (1, "medium"), (2, "difficult"), (5, "difficult")]:
        assert throwfacts.facts_of(1, "cup", _flight([0, 0, 0.1], collisions=c), DT).difficulty == d


def test_free_flight_counts_collisions_until_the_flight_ends():
    table = canonical_table()
    world = MujocoWorld()
    try:
        for tid in table.split_ids("test")[:4]:
            throw = table.throw(int(tid))
            f1, f2 = free_flight(world, throw), free_flight(world, throw)
            np.testing.assert_array_equal(f1.trajectory, f2.trajectory)  # deterministic
            assert (f1.collisions, f1.end, f1.end_step) == (f2.collisions, f2.end, f2.end_step)
            assert f1.trajectory.shape == (rules.MAX_STEPS + 1, 3)
            if f1.end == rules.FLOOR:
                assert f1.end_step == f1.landing
            assert f1.end_step <= rules.MAX_STEPS
    finally:
        world.close()


def test_job_resumes_from_its_journal_and_matches_in_process(tmp_path):
    out = tmp_path / "facts"
    facts, summary = throwfacts.throw_facts("test", 3, out=out, progress=False)
    journal = out / throwfacts.JOURNAL
    lines = journal.read_text().splitlines()
    assert len(lines) == 3
    journal.write_text("\n".join(lines[:1]) + "\n")  # as if killed after the first throw
    again, summary2 = throwfacts.throw_facts("test", 3, out=out, progress=False)
    assert again == facts and summary2 == summary
    assert len(journal.read_text().splitlines()) == 3  # nothing duplicated
    saved = json.loads((out / throwfacts.SUMMARY).read_text())
    assert saved["throws"] == 3 and saved["split"] == "test"
    assert [f.throw_id for f in facts] == [int(i) for i in canonical_table().split_ids("test")[:3]]


def test_bad_input_names_the_flag():
    with pytest.raises(UsageError, match="--split"):
        throwfacts.main({"split": "dev"})
    with pytest.raises(UsageError, match="--throws"):
        throwfacts.main({"split": "val", "throws": 0})
    with pytest.raises(UsageError, match="--throws"):
        throwfacts.main({"split": "val", "throws": 5001})
