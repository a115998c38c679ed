"""The oracle (perfect forecast + MPC): free trajectory, forecast, episodes."""

from __future__ import annotations

import numpy as np
import pytest

from vreact.agents.options import PlannerOptions
from vreact.agents.oracle import OracleAgent, free_trajectory
from vreact.agents.simple import StillAgent
from vreact.config import EnvConfig
from vreact.env import DroneCatchEnv
from vreact.plan.camera import active_camera_action
from vreact.task.rules import MAX_STEPS, N_PASSIVE_FRAMES
from vreact.task.throws import Throw
from vreact.world.mujoco_world import MujocoWorld
from vreact.world.scene import KIND_BASKET, KIND_DRONE

SIZE = 16
PASSIVE = N_PASSIVE_FRAMES - 1  # control steps the env advances inside reset()
CATCH_SEEDS = tuple(range(8))  # test-split throws of env.reset(seed=s)

# A test-split throw that hits the still drone's body (at step 37).
HITS_DRONE = Throw(
    scene=25,
    category="cup",
    launcher_xy=(0.004589444355318262, -0.23417608055576408),
    heading=-1.9938207878845464,
    force=57.262336103518734,
    elevation=53.8476449819472,
    azimuth=1.6783995433236214,
)
# A test-split throw whose object falls through the still drone's basket volume (step 34).
THROUGH_BASKET = Throw(
    scene=28,
    category="tissue_box",
    launcher_xy=(-0.35901898881793337, 0.31443402418121913),
    heading=-2.0943951023931957,
    force=52.938466865004344,
    elevation=45.975391066183334,
    azimuth=3.3346563991116724,
)


def _drone_in_contact(world) -> bool:
    d, kinds = world.data, world.scene.geom_kind
    drone = (KIND_DRONE, KIND_BASKET)
    return any(
        kinds[a] in drone or kinds[b] in drone
        for a, b in zip(d.contact.geom1.tolist(), d.contact.geom2.tolist(), strict=True)
    )


def _drone_geoms(world) -> np.ndarray:
    k = world.scene.geom_kind
    return np.flatnonzero((k == KIND_DRONE) | (k == KIND_BASKET))


def _away_trajectory(world, throw, steps=MAX_STEPS) -> np.ndarray:
    """Reference free flight: drone geoms non-colliding and the drone parked 50 m below."""
    world.reset(throw)
    g = _drone_geoms(world)
    world.model.geom_contype[g] = 0
    world.model.geom_conaffinity[g] = 0
    world.displace_drone(np.array([0.0, 0.0, -50.0]))
    traj = [world.object_position()]
    for _ in range(steps):
        world.step(np.zeros(3))
        traj.append(world.object_position())
    return np.array(traj)


def _still_episode(env, seed=None, throw=None):
    """Object positions (index = control step) of a still-drone episode and the first step
    whose physics touched the drone (None if never)."""
    options = {"throw": throw} if throw is not None else None
    _, info = env.reset(seed=seed, options=options)
    assert info["step"] == PASSIVE
    positions, first_touch = [info["object_position"]], None
    while True:
        _, _, term, trunc, info = env.step(np.zeros(5, dtype=np.float32))
        positions.append(info["object_position"])
        if first_touch is None and _drone_in_contact(env.world):
            first_touch = info["step"]
        if term or trunc:
            return np.array(positions), first_touch


def _episode(env, agent, seed, agent_seed=None):
    """Run ``agent`` on test throw ``seed``; per step: actions, infos, dead-reckoned drone
    positions and whether the drone was touched."""
    obs, info = env.reset(seed=seed)
    agent.reset(obs, info, seed=agent_seed)
    rec = {"actions": [], "infos": [info], "dr": [], "touch": []}
    while True:
        a = agent.act(obs)
        obs, _, term, trunc, info = env.step(a)
        rec["actions"].append(a)
        rec["infos"].append(info)
        rec["dr"].append(np.array(agent.dr.pos) if hasattr(agent, "dr") else None)
        rec["touch"].append(_drone_in_contact(env.world))
        if term or trunc:
            return rec


@pytest.fixture(scope="module")
def test_env():
    env = DroneCatchEnv(split="test", image_size=SIZE)
    yield env
    env.close()


@pytest.fixture(scope="module")
def free_world():
    w = MujocoWorld(launch_tau=EnvConfig().launch_tau)
    yield w
    w.close()


@pytest.fixture(scope="module")
def oracle_cfgs():
    return PlannerOptions(n_samples=1000, horizon=3), EnvConfig(split="test", image_size=SIZE)


@pytest.fixture(scope="module")
def catch_runs(test_env, oracle_cfgs):
    """Oracle and still agent on the 8 fixed test-split throws."""
    oracle = OracleAgent(*oracle_cfgs)
    try:
        runs = {
            "oracle": [_episode(test_env, oracle, s, agent_seed=s) for s in CATCH_SEEDS],
            "still": [_episode(test_env, StillAgent(), s) for s in CATCH_SEEDS],
        }
    finally:
        oracle.close()
    return runs


# --------------------------------------------------------------------- free trajectory
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_free_trajectory_equals_still_episode_when_the_drone_is_not_hit(test_env, free_world, seed):
    positions, touch = _still_episode(test_env, seed=seed)
    assert touch is None
    traj = free_trajectory(free_world, test_env.throw)
    assert traj.shape == (MAX_STEPS + 1, 3)
    n = len(positions)
    assert n >= 10
    np.testing.assert_allclose(traj[PASSIVE : PASSIVE + n], positions, rtol=0, atol=1e-9)


def test_free_trajectory_passes_through_the_drone(test_env, free_world):
    positions, touch = _still_episode(test_env, throw=HITS_DRONE)
    assert touch is not None and touch > PASSIVE + 10, "set-up: this throw hits the drone"
    traj = free_trajectory(free_world, HITS_DRONE)
    before = touch - PASSIVE  # positions[i] is step PASSIVE + i
    np.testing.assert_allclose(traj[PASSIVE:touch], positions[:before], rtol=0, atol=1e-9)
    # afterwards the env's object bounced off the drone; the free one flew on
    last = len(positions) - 1
    assert np.linalg.norm(traj[PASSIVE + last] - positions[last]) > 0.01


@pytest.mark.parametrize("throw", ["seed0", "hits_drone"])
def test_free_trajectory_equals_flight_with_the_drone_far_away(test_env, free_world, throw):
    if throw == "seed0":
        test_env.reset(seed=0)
        t = test_env.throw
    else:
        t = HITS_DRONE
    np.testing.assert_allclose(
        free_trajectory(free_world, t), _away_trajectory(free_world, t), rtol=0, atol=1e-9
    )


def test_free_trajectory_through_the_basket_volume(free_world):
    free = free_trajectory(free_world, THROUGH_BASKET)
    away = _away_trajectory(free_world, THROUGH_BASKET)
    np.testing.assert_allclose(free[:34], away[:34], rtol=0, atol=1e-9)  # set-up
    np.testing.assert_allclose(free, away, rtol=0, atol=1e-6)


def test_oracle_world_is_private(test_env, oracle_cfgs):
    obs, info = test_env.reset(seed=0)
    env_contype = test_env.world.model.geom_contype[_drone_geoms(test_env.world)].copy()
    assert env_contype.any()
    agent = OracleAgent(*oracle_cfgs)
    try:
        agent.reset(obs, info)
        assert agent._world is not test_env.world
        assert agent._world.model is not test_env.world.model
        np.testing.assert_array_equal(
            test_env.world.model.geom_contype[_drone_geoms(test_env.world)], env_contype
        )
        assert not agent._world.model.geom_contype[_drone_geoms(agent._world)].any()
    finally:
        agent.close()


# --------------------------------------------------------------------- forecast
@pytest.mark.parametrize("horizon", [3, 5])
def test_forecast_is_the_next_h_points_of_the_trajectory(test_env, free_world, horizon):
    obs, info = test_env.reset(seed=1)
    agent = OracleAgent(PlannerOptions(n_samples=50, horizon=horizon), EnvConfig(image_size=SIZE))
    try:
        agent.reset(obs, info)
        traj = agent.trajectory
        np.testing.assert_array_equal(traj, free_trajectory(free_world, test_env.throw))
        k = PASSIVE
        np.testing.assert_array_equal(agent.forecast(obs), traj[k + 1 : k + 1 + horizon])
        for _ in range(3):
            obs, *_ = test_env.step(agent.act(obs))
            k += 1
            assert agent.step_index == k
            np.testing.assert_array_equal(agent.forecast(obs), traj[k + 1 : k + 1 + horizon])
        # near the end: padded with the last point
        last = len(traj) - 1
        agent.step_index = last - 2
        fc = agent.forecast(obs)
        assert fc.shape == (horizon, 3)
        np.testing.assert_array_equal(fc[:2], traj[last - 1 :])
        np.testing.assert_array_equal(fc[2:], np.repeat(traj[-1:], horizon - 2, axis=0))
    finally:
        agent.close()


def test_trajectory_cached_per_throw(test_env, oracle_cfgs):
    agent = OracleAgent(*oracle_cfgs)
    try:
        obs, info = test_env.reset(seed=0)
        agent.reset(obs, info)
        first = agent.trajectory
        obs, info = test_env.reset(seed=1)
        agent.reset(obs, info)
        assert not np.array_equal(agent.trajectory, first)
        obs, info = test_env.reset(seed=0)
        agent.reset(obs, info)
        assert agent.trajectory is first
    finally:
        agent.close()


def test_action_is_the_plan_and_the_active_camera(test_env, oracle_cfgs):
    agent = OracleAgent(*oracle_cfgs)
    try:
        obs, info = test_env.reset(seed=3)
        agent.reset(obs, info)
        a = agent.act(obs)
        plan, fc = agent.last_plan, agent.last_forecast
        amax = agent.model.max_acceleration
        np.testing.assert_allclose(a[:3], plan.acceleration / amax, rtol=1e-6)
        next_pos, _ = agent.model.step(np.zeros(3), np.zeros(3), plan.acceleration)
        np.testing.assert_allclose(a[3:], active_camera_action(fc[0], next_pos), rtol=1e-6)
    finally:
        agent.close()


# --------------------------------------------------------------------- episodes
def test_oracle_catches_more_than_still(catch_runs):
    caught = {
        k: sum(r["infos"][-1]["termination_reason"] == "caught" for r in runs)
        for k, runs in catch_runs.items()
    }
    assert caught["still"] <= 1
    assert caught["oracle"] >= 3
    assert caught["oracle"] > caught["still"]


def test_oracle_actions_are_valid(catch_runs):
    for run in catch_runs["oracle"]:
        for a in run["actions"]:
            assert a.dtype == np.float32 and a.shape == (5,)
            assert np.all(np.abs(a) <= 1.0)
    moves = np.concatenate([np.array(r["actions"])[:, :3] for r in catch_runs["oracle"]])
    assert np.abs(moves).max() > 0.5  # the oracle does move


def test_dead_reckoning_tracks_the_drone_until_contact(catch_runs):
    checked = 0
    for run in catch_runs["oracle"]:
        # the last step may stop early (a catch freezes the world mid-step)
        for k in range(len(run["dr"]) - 1):
            if run["touch"][k]:
                break
            true = run["infos"][k + 1]["drone_position"]
            np.testing.assert_allclose(run["dr"][k], true, rtol=0, atol=1e-5)
            checked += 1
    assert checked > 50


def test_same_seeds_give_identical_episodes(test_env, oracle_cfgs):
    def run(seed):
        agent = OracleAgent(*oracle_cfgs)
        try:
            return _episode(test_env, agent, seed, agent_seed=seed)
        finally:
            agent.close()

    for seed in (1, 4):
        a, b = run(seed), run(seed)
        np.testing.assert_array_equal(np.array(a["actions"]), np.array(b["actions"]))
        for ia, ib in zip(a["infos"], b["infos"], strict=True):
            np.testing.assert_array_equal(ia["object_position"], ib["object_position"])
            np.testing.assert_array_equal(ia["drone_position"], ib["drone_position"])
            assert ia["termination_reason"] == ib["termination_reason"]


def test_agent_seed_changes_the_plans(test_env, oracle_cfgs):
    agent = OracleAgent(*oracle_cfgs)
    try:
        a = _episode(test_env, agent, 2, agent_seed=0)["actions"]
        b = _episode(test_env, agent, 2, agent_seed=1)["actions"]
    finally:
        agent.close()
    assert not np.array_equal(a[0], b[0])


def test_proprioception_is_used_for_the_drone_state(make_env, oracle_cfgs):
    env = make_env(split="test", image_size=SIZE, proprioception=True)
    agent = OracleAgent(oracle_cfgs[0], EnvConfig(split="test", image_size=SIZE))
    try:
        obs, info = env.reset(seed=0)
        agent.reset(obs, info)
        for _ in range(4):
            obs, *_ = env.step(agent.act(obs))
        pos, vel = agent.drone_state(obs)
        np.testing.assert_array_equal(pos, obs["proprio"][0:3].astype(np.float64))
        np.testing.assert_array_equal(vel, obs["proprio"][3:6].astype(np.float64))
        assert np.linalg.norm(pos) > 0
    finally:
        agent.close()


def test_reduced_mobility_scales_actions_consistently(make_env):
    env = make_env(split="test", image_size=SIZE, mobility=0.5)
    agent = OracleAgent(PlannerOptions(n_samples=300), EnvConfig(split="test", mobility=0.5))
    try:
        obs, info = env.reset(seed=0)
        agent.reset(obs, info)
        for _ in range(5):
            a = agent.act(obs)
            assert np.all(np.abs(a) <= 1.0)
            obs, _, term, trunc, info = env.step(a)
            assert not (term or trunc)
            np.testing.assert_allclose(agent.dr.acc, a[:3] * 12.5, rtol=1e-6, atol=1e-6)
            np.testing.assert_allclose(agent.dr.vel, info["drone_velocity"], atol=1e-5)
    finally:
        agent.close()
