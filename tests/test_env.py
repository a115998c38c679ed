"""The Gymnasium front end, vreact/DroneCatch-v0."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from vreact import ENV_ID
from vreact.env import PITCH_SCALE, PROPRIO_SIZE, YAW_SCALE, DroneCatchEnv
from vreact.task import rules
from vreact.task.splits import SPLITS
from vreact.task.throws import sample_throw
from vreact.world import drone as drone_mod
from vreact.world.base import StepEvents, World, look_at_angles

# Seeds used below: for each, the drone (held still) is not hit by the thrown object.
SEEDS = (0, 1, 2, 3, 4, 5)

INFO_KEYS = {
    "object_position",
    "object_velocity",
    "object_acceleration",
    "object_velocity_true",
    "drone_position",
    "drone_velocity",
    "drone_acceleration",
    "camera_pitch",
    "camera_yaw",
    "category",
    "collisions",
    "difficulty",
    "caught",
    "termination_reason",
    "step",
    "throw",
    "reward_terms",
}


def _assert_infos_equal(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray):
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        else:
            assert a[k] == b[k], k


def _wavy_action(k: int) -> np.ndarray:
    """A deterministic, non-trivial action sequence (translation and camera)."""
    return np.array(
        [
            math.sin(0.3 * k),
            math.cos(0.2 * k),
            0.5 * math.sin(0.5 * k),
            0.3 * math.cos(0.4 * k),
            0.4 * math.sin(0.25 * k),
        ],
        dtype=np.float32,
    )


# ---------------------------------------------------------------------------- registration / API
def test_gym_make_creates_the_env_with_kwargs():
    env = gym.make(ENV_ID, split="val", image_size=32, camera_mode="fixed", mobility=0.5)
    try:
        u = env.unwrapped
        assert isinstance(u, DroneCatchEnv)
        assert u.config.split == "val" and u.config.image_size == 32
        assert u.config.camera_mode == "fixed" and u.config.mobility == 0.5
        assert u.max_acceleration == pytest.approx(0.5 * drone_mod.MAX_ACCELERATION)
        obs, info = env.reset(seed=3)
        assert env.observation_space.contains(obs)
        assert info["throw"]["scene"] in SPLITS["val"]
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert isinstance(r, float) and isinstance(term, bool) and isinstance(trunc, bool)
    finally:
        env.close()


@pytest.mark.parametrize("proprioception", [False, True])
def test_check_env_passes(proprioception):
    env = DroneCatchEnv(
        image_size=32, proprioception=proprioception, render_mode="rgb_array", render_size=(64, 48)
    )
    try:
        env.reset(seed=0)  # seed first: check_env also resets without a seed
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env, skip_close_check=True)
        # tolerated: no spec (not made through gym.make) and the documented infinite bounds
        # of the proprio Box
        problems = [
            str(w.message)
            for w in caught
            if "not having a spec" not in str(w.message)
            and "infinity" not in str(w.message)
            and not issubclass(w.category, DeprecationWarning)
        ]
        assert problems == []
    finally:
        env.close()


def test_spaces(make_env):
    env = make_env(image_size=48)
    frames = env.observation_space["frames"]
    assert frames.shape == (9, 48, 48) and frames.dtype == np.uint8
    assert frames.low.min() == 0 and frames.high.max() == 255
    assert set(env.observation_space.spaces) == {"frames"}
    assert env.action_space.shape == (5,) and env.action_space.dtype == np.float32
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"frames"}
    assert obs["frames"].shape == (9, 48, 48) and obs["frames"].dtype == np.uint8


def test_proprioception(make_env):
    env = make_env(proprioception=True)
    space = env.observation_space["proprio"]
    assert space.shape == (PROPRIO_SIZE,) == (11,) and space.dtype == np.float32
    obs, info = env.reset(seed=1)
    assert set(obs) == {"frames", "proprio"}
    for k in range(4):
        obs, _, _, _, info = env.step(_wavy_action(k))
        p = obs["proprio"]
        assert p.dtype == np.float32 and p.shape == (11,)
        np.testing.assert_allclose(p[0:3], info["drone_position"], rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(p[3:6], info["drone_velocity"], rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(p[6:9], info["drone_acceleration"], rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose(p[9:11], [info["camera_pitch"], info["camera_yaw"]], rtol=1e-6)


def test_reset_info_and_passive_frames(make_env):
    env = make_env()
    obs, info = env.reset(seed=2)
    assert set(info) == INFO_KEYS
    assert info["step"] == rules.N_PASSIVE_FRAMES - 1
    assert info["termination_reason"] is None and info["caught"] is False
    np.testing.assert_array_equal(info["drone_position"], np.zeros(3))
    # the camera starts on the launcher (2 m ahead, 0.3 m up)
    assert (info["camera_pitch"], info["camera_yaw"]) == pytest.approx(
        look_at_angles([2.0, 0.0, 0.3])
    )
    assert info["throw"] == env.throw.to_dict()
    assert info["category"] == env.throw.category
    assert info["difficulty"] == rules.difficulty(info["collisions"])
    # three distinct frames (the object flies), not three copies
    f = obs["frames"]
    assert not np.array_equal(f[0:3], f[6:9])


def test_frames_are_stacked_oldest_first(make_env):
    env = make_env()
    obs, _ = env.reset(seed=2)
    for k in range(3):
        new, *_ = env.step(_wavy_action(k))
        np.testing.assert_array_equal(new["frames"][0:6], obs["frames"][3:9])
        obs = new


def test_step_before_reset_raises(make_env):
    with pytest.raises(RuntimeError, match="reset"):
        make_env().step(np.zeros(5))


@pytest.mark.parametrize("bad", [[np.nan, 0, 0, 0, 0], [0, 0, 0, np.inf, 0], [0, 0, -np.inf, 0, 0]])
def test_non_finite_action_raises(make_env, bad):
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.step(np.array(bad, dtype=np.float32))


def test_wrong_action_shape_raises(make_env):
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="5 entries"):
        env.step(np.zeros(3))


def test_out_of_range_actions_are_clipped(make_env):
    a, b = make_env(), make_env()
    a.reset(seed=4)
    b.reset(seed=4)
    for _ in range(3):
        oa, ra, *_, ia = a.step(np.array([3.0, -7.0, 1.5, 2.0, -9.0]))
        ob, rb, *_, ib = b.step(np.array([1.0, -1.0, 1.0, 1.0, -1.0]))
    np.testing.assert_array_equal(oa["frames"], ob["frames"])
    _assert_infos_equal(ia, ib)
    assert ra == rb


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"split": "bogus"}, "'bogus'"),
        ({"camera_mode": "chase"}, "'chase'"),
        ({"image_size": 8}, "got 8"),
        ({"image_size": 1000}, "got 1000"),
        ({"mobility": 0}, "mobility must be in .*got 0"),
        ({"mobility": 1.5}, r"got 1\.5"),
        ({"movement_noise": -0.01}, r"got -0\.01"),
        ({"categories": ["frisbee"]}, "frisbee"),
        ({"categories": "apple,frisbee"}, "frisbee"),
    ],
)
def test_bad_kwargs_raise_naming_the_value(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        DroneCatchEnv(**kwargs)
    with pytest.raises(ValueError, match=needle):
        gym.make(ENV_ID, **kwargs)


# ---------------------------------------------------------------------------- determinism
def test_same_seed_is_bit_identical_over_an_episode(make_env, run_episode):
    a, b = make_env(), make_env()
    b.reset(seed=11)  # some history on one of them must not matter
    b.step(np.ones(5))
    oa, ra, ia, ta, ua = run_episode(a, seed=3, action=_wavy_action)
    ob, rb, ib, tb, ub = run_episode(b, seed=3, action=_wavy_action)
    assert len(oa) == len(ob) > 5
    for x, y in zip(oa, ob, strict=True):
        np.testing.assert_array_equal(x["frames"], y["frames"])
    for x, y in zip(ia, ib, strict=True):
        _assert_infos_equal(x, y)
    assert ra == rb and ta == tb and ua == ub
    # the drone stays under its speed limit whatever it is told
    assert all(np.linalg.norm(i["drone_velocity"]) <= drone_mod.MAX_SPEED + 1e-9 for i in ia)


def test_different_seeds_differ(make_env):
    env = make_env()
    o1, i1 = env.reset(seed=0)
    o2, i2 = env.reset(seed=1)
    assert i1["throw"] != i2["throw"]
    assert not np.array_equal(o1["frames"], o2["frames"])


@pytest.mark.parametrize("how", ["kwarg_throw", "kwarg_dict", "options_throw", "options_dict"])
def test_explicit_throw_reproduces_the_sampled_episode(make_env, run_episode, how):
    sampled = make_env()
    ref_obs, ref_r, ref_info, *_ = run_episode(sampled, seed=5, action=_wavy_action)
    throw = sampled.throw
    as_dict = ref_info[0]["throw"]
    if how == "kwarg_throw":
        env, options = make_env(throw=throw), None
    elif how == "kwarg_dict":
        env, options = make_env(throw=as_dict), None
    elif how == "options_throw":
        env, options = make_env(), {"throw": throw}
    else:
        env, options = make_env(), {"throw": dict(as_dict)}
    obs, r, info, *_ = run_episode(env, seed=99, action=_wavy_action, options=options)
    assert env.throw == throw
    assert len(obs) == len(ref_obs)
    for x, y in zip(obs, ref_obs, strict=True):
        np.testing.assert_array_equal(x["frames"], y["frames"])
    for x, y in zip(info, ref_info, strict=True):
        _assert_infos_equal(x, y)
    assert r == ref_r


def test_throw_kwarg_is_used_for_every_reset_and_options_override_once(make_env):
    t1 = sample_throw(np.random.default_rng(0), "train")
    t2 = sample_throw(np.random.default_rng(1), "test", categories="mug")
    env = make_env(throw=t1)
    assert env.reset(seed=0)[1]["throw"] == t1.to_dict()
    assert env.reset(seed=1)[1]["throw"] == t1.to_dict()
    assert env.reset(options={"throw": t2})[1]["throw"] == t2.to_dict()
    assert env.reset()[1]["throw"] == t1.to_dict()


def test_bad_throw_type_raises(make_env):
    env = make_env()
    with pytest.raises(TypeError, match="throw"):
        env.reset(seed=0, options={"throw": [1, 2, 3]})


def test_split_and_categories_are_respected(make_env):
    env = make_env(split="test", categories=["Basketball", "apple"])
    for s in SEEDS:
        _, info = env.reset(seed=s)
        assert info["throw"]["scene"] in SPLITS["test"]
        assert info["category"] in ("basketball", "apple")


# ---------------------------------------------------------------------------- episodes and reward
@pytest.mark.parametrize("seed", SEEDS)
def test_still_drone_never_catches_and_the_episode_ends(make_env, run_episode, seed):
    env = make_env()
    obs, rewards, infos, terms, truncs = run_episode(env, seed=seed)
    last = infos[-1]
    assert last["caught"] is False
    assert last["termination_reason"] in {rules.FLOOR, rules.REST, rules.TIMEOUT}
    assert last["step"] <= rules.MAX_STEPS
    assert len(rewards) <= rules.MAX_STEPS - (rules.N_PASSIVE_FRAMES - 1)
    assert truncs[-1] == (last["termination_reason"] == rules.TIMEOUT)
    assert terms[-1] == (last["termination_reason"] in (rules.FLOOR, rules.REST))
    assert not any(terms[:-1]) and not any(truncs[:-1])
    assert all(i["termination_reason"] is None for i in infos[:-1])
    if last["termination_reason"] == rules.TIMEOUT:
        assert last["step"] == rules.MAX_STEPS
    assert all(r < 0 for r in rewards)
    # the drone was never touched: it held exactly still
    for i in infos:
        np.testing.assert_array_equal(i["drone_position"], np.zeros(3))


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_reward_is_success_minus_distance(make_env, run_episode, seed):
    env = make_env()
    _, rewards, infos, _, _ = run_episode(env, seed=seed, action=_wavy_action)
    for r, info in zip(rewards, infos[1:], strict=True):
        dist = np.linalg.norm(info["drone_position"] - info["object_position"])
        assert r == pytest.approx(float(info["caught"]) - 0.01 * dist, abs=1e-12)
        assert info["reward_terms"]["success"] + info["reward_terms"]["distance"] == pytest.approx(
            r
        )
        assert info["reward_terms"]["distance"] == pytest.approx(-0.01 * dist)
        assert info["difficulty"] == rules.difficulty(info["collisions"])


def test_catching_ends_the_episode_with_the_catch_reward(make_env):
    """Teleport the drone under the falling object: the next step is a catch."""
    env = make_env(categories=["apple"])
    _, info = env.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, info = env.step(np.zeros(5))
        assert not (term or trunc)
    target = info["object_position"] - np.array([0.0, 0.0, drone_mod.DRONE_HALF[2] + 0.15])
    env.unwrapped.world.displace_drone(target - info["drone_position"])
    obs, r, term, trunc, info = env.step(np.zeros(5))
    assert info["termination_reason"] == rules.CAUGHT and info["caught"] is True
    assert term is True and trunc is False
    dist = np.linalg.norm(info["drone_position"] - info["object_position"])
    assert r == pytest.approx(1.0 - 0.01 * dist)
    assert info["reward_terms"]["success"] == 1.0
    assert drone_mod.in_basket(info["object_position"] - info["drone_position"])


def test_finite_difference_object_state_in_free_flight(make_env):
    env = make_env()
    _, info = env.reset(seed=1)
    _, _, _, _, info = env.step(np.zeros(5))
    assert info["collisions"] == 0
    # finite differences over one control step track the true velocity ...
    np.testing.assert_allclose(info["object_velocity"], info["object_velocity_true"], atol=0.15)
    # ... and the acceleration is gravity (plus a little drag)
    np.testing.assert_allclose(info["object_acceleration"], [0.0, 0.0, -9.81], atol=1.0)


def test_launch_tau_scales_the_throw_speed(make_env):
    slow, fast = make_env(launch_tau=0.02), make_env(launch_tau=0.04)
    _, i1 = slow.reset(seed=2)
    _, i2 = fast.reset(seed=2)
    assert i1["throw"] == i2["throw"]
    # horizontal speed is untouched by gravity; drag changes it by far less than 2 %
    h1 = np.linalg.norm(i1["object_velocity_true"][:2])
    h2 = np.linalg.norm(i2["object_velocity_true"][:2])
    assert h2 / h1 == pytest.approx(2.0, rel=0.02)


# ---------------------------------------------------------------------------- cameras
def _camera_run(make_env, mode, camera_action, seed=2, steps=4):
    env = make_env(camera_mode=mode, image_size=48)
    env.reset(seed=seed)
    out = []
    for _ in range(steps):
        obs, *_, info = env.step(np.array([0.0, 0.0, 0.0, *camera_action], dtype=np.float32))
        out.append((obs["frames"], info))
    return out


def test_fixed_camera_ignores_camera_actions(make_env):
    a = _camera_run(make_env, "fixed", (0.4, -0.6))
    b = _camera_run(make_env, "fixed", (-0.3, 0.8))
    for (fa, ia), (fb, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(fa, fb)
        assert ia["camera_pitch"] == ib["camera_pitch"] == 0.0
        assert ia["camera_yaw"] == ib["camera_yaw"] == 0.0


def test_agent_camera_follows_camera_actions(make_env):
    a = _camera_run(make_env, "agent", (0.4, -0.6))
    b = _camera_run(make_env, "agent", (-0.3, 0.8))
    for (fa, ia), (fb, ib) in zip(a, b, strict=True):
        assert not np.array_equal(fa[6:9], fb[6:9])
        assert ia["camera_pitch"] == pytest.approx(0.4 * PITCH_SCALE)
        assert ia["camera_yaw"] == pytest.approx(-0.6 * YAW_SCALE)
        assert ib["camera_pitch"] == pytest.approx(-0.3 * PITCH_SCALE)
        assert ib["camera_yaw"] == pytest.approx(0.8 * YAW_SCALE)
        # the physics does not depend on where the camera looks
        np.testing.assert_array_equal(ia["object_position"], ib["object_position"])


def test_oracle_camera_points_at_the_object(make_env):
    a = _camera_run(make_env, "oracle", (0.4, -0.6), steps=6)
    b = _camera_run(make_env, "oracle", (-0.3, 0.8), steps=6)
    offset = np.array(drone_mod.CAMERA_OFFSET)
    for (fa, ia), (fb, _) in zip(a, b, strict=True):
        np.testing.assert_array_equal(fa, fb)  # camera actions are ignored
        rel = ia["object_position"] - (ia["drone_position"] + offset)
        pitch, yaw = look_at_angles(rel)
        assert ia["camera_pitch"] == pytest.approx(pitch, abs=1e-9)
        assert ia["camera_yaw"] == pytest.approx(yaw, abs=1e-9)
        # the object flies towards the drone from the launcher: ahead of the camera
        assert abs(ia["camera_yaw"]) < math.radians(60)


# ---------------------------------------------------------------------------- drone motion
def _climb(make_env, mobility, steps=5, seed=0):
    env = make_env(mobility=mobility, image_size=16)
    _, info = env.reset(seed=seed)
    p0 = info["drone_position"].copy()
    for _ in range(steps):
        *_, info = env.step(np.array([0.0, 0.0, 1.0, 0.0, 0.0], dtype=np.float32))
    assert info["termination_reason"] is None
    return info["drone_position"] - p0, steps * env.unwrapped.world.control_timestep


def test_mobility_scales_the_displacement(make_env):
    d1, t = _climb(make_env, 1.0)
    d05, _ = _climb(make_env, 0.5)
    for mobility, d in ((1.0, d1), (0.5, d05)):
        expected = 0.5 * drone_mod.MAX_ACCELERATION * mobility * t**2
        assert d[2] == pytest.approx(expected, rel=0.05)
        assert abs(d[0]) < 1e-9 and abs(d[1]) < 1e-9
    assert d1[2] / d05[2] == pytest.approx(2.0, rel=0.02)


def test_sideways_action_moves_to_the_left(make_env):
    env = make_env(image_size=16)
    env.reset(seed=0)
    for _ in range(4):
        *_, info = env.step(np.array([0.0, 1.0, 0.0, 0.0, 0.0], dtype=np.float32))
    p = info["drone_position"]
    assert p[1] > 0.05 and abs(p[0]) < 1e-9 and abs(p[2]) < 1e-9
    assert info["drone_velocity"][1] == pytest.approx(drone_mod.MAX_ACCELERATION * 0.08, rel=1e-6)


@pytest.mark.parametrize(
    "direction",
    [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (1, 1, 1), (-1, -1, -1)],
)
def test_drone_cannot_leave_the_room(make_env, direction):
    """Full throttle into a wall, the ceiling or the floor: the room's geometry stops it."""
    env = make_env(image_size=16)
    env.reset(seed=0)
    w = env.unwrapped.world
    lay = w.scene.layout
    action = np.array([*direction, 0.0, 0.0], dtype=np.float32)
    for _ in range(rules.MAX_STEPS):
        _, _, term, trunc, info = env.step(action)
        x, y, z = w.to_world(info["drone_position"])
        assert abs(x) < lay.width / 2 and abs(y) < lay.depth / 2, (x, y)
        assert 0.0 < z < lay.height, z
        if term or trunc:
            break


def test_movement_noise(make_env, run_episode):
    still = make_env(movement_noise=0.0)
    _, _, infos, _, _ = run_episode(still, seed=1)
    assert all(np.array_equal(i["drone_position"], np.zeros(3)) for i in infos)

    noisy = make_env(movement_noise=0.01)
    _, _, noisy_infos, _, _ = run_episode(noisy, seed=1)
    positions = np.array([i["drone_position"] for i in noisy_infos])
    assert np.all(np.linalg.norm(positions, axis=1) > 0)
    assert len({tuple(p) for p in positions}) == len(positions)  # it keeps moving
    steps = np.diff(positions, axis=0)
    assert 0.002 < np.std(steps) < 0.03  # about the requested 1 cm per step
    # the noise comes from the env's seeded generator
    again = make_env(movement_noise=0.01)
    _, _, again_infos, _, _ = run_episode(again, seed=1)
    np.testing.assert_array_equal(positions, [i["drone_position"] for i in again_infos])


# ---------------------------------------------------------------------------- rendering
def test_render_rgb_array(make_env):
    env = make_env(render_mode="rgb_array", render_size=(96, 64))
    env.reset(seed=0)
    img = env.render()
    assert isinstance(img, np.ndarray)
    assert img.shape == (64, 96, 3) and img.dtype == np.uint8
    assert img.std() > 5  # a room, not a blank image
    for _ in range(3):
        env.step(np.array([0.0, 0.0, 1.0, 0.0, 0.0], dtype=np.float32))
    assert not np.array_equal(env.render(), img)  # the drone climbed


def test_unknown_render_mode_raises():
    # (gym.make turns "human" into rgb_array plus its HumanRendering wrapper instead)
    with pytest.raises(ValueError, match="human"):
        DroneCatchEnv(render_mode="human")


def test_render_without_render_mode_returns_none(make_env):
    env = make_env()
    env.reset(seed=0)
    assert env.render() is None


def test_default_render_size(make_env):
    env = make_env(render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (240, 320, 3)


def test_frames_show_the_scene(make_env):
    env = make_env(image_size=32)
    obs, _ = env.reset(seed=0)
    f = obs["frames"]
    assert f.std() > 5
    assert len(np.unique(f.reshape(9, -1)[0])) > 10


def test_close_twice_is_allowed():
    env = DroneCatchEnv(image_size=16)
    env.reset(seed=0)
    env.close()
    env.close()


def test_reset_works_for_every_seed():
    env = DroneCatchEnv(image_size=16)
    try:
        for seed in range(40):
            env.reset(seed=seed)
    finally:
        env.close()


# ---------------------------------------------------------------- several envs, one process
def _reference_frames(seed, n_steps=3):
    env = DroneCatchEnv(image_size=32)
    try:
        env.reset(seed=seed)
        return [env.step(np.zeros(5))[0]["frames"].copy() for _ in range(n_steps)]
    finally:
        env.close()


def test_interleaved_envs_render_their_own_scene():
    ref = _reference_frames(seed=0)
    a, b = DroneCatchEnv(image_size=32), DroneCatchEnv(image_size=32)
    try:
        _, ia = a.reset(seed=0)
        _, ib = b.reset(seed=1)
        assert ia["throw"]["scene"] != ib["throw"]["scene"]
        for k in range(3):
            frames = a.step(np.zeros(5))[0]["frames"]
            b.step(np.zeros(5))
            np.testing.assert_array_equal(frames, ref[k])
    finally:
        a.close()
        b.close()


def test_closing_one_env_does_not_break_another():
    ref = _reference_frames(seed=0)
    a, b = DroneCatchEnv(image_size=32), DroneCatchEnv(image_size=32)
    try:
        a.reset(seed=0)
        b.reset(seed=0)
        b.close()
        for k in range(3):
            np.testing.assert_array_equal(a.step(np.zeros(5))[0]["frames"], ref[k])
    finally:
        a.close()


def test_episode_is_identical_in_a_fresh_process(make_env, run_episode):
    """Bit-identical across processes too (no dependence on hash seeds or process state)."""
    import hashlib
    import os
    import subprocess
    import sys

    code = (
        "import hashlib, numpy as np\n"
        "from vreact.env import DroneCatchEnv\n"
        "env = DroneCatchEnv(image_size=32, movement_noise=0.005)\n"
        "h = hashlib.sha256()\n"
        "obs, info = env.reset(seed=4)\n"
        "h.update(obs['frames'].tobytes()); h.update(info['object_position'].tobytes())\n"
        "for k in range(12):\n"
        "    obs, r, te, tr, info = env.step(np.full(5, 0.3 * np.sin(k), dtype=np.float32))\n"
        "    h.update(obs['frames'].tobytes()); h.update(info['object_position'].tobytes())\n"
        "    h.update(info['drone_position'].tobytes()); h.update(np.float64(r).tobytes())\n"
        "print(h.hexdigest())\n"
    )
    env_vars = {**os.environ, "PYTHONHASHSEED": "12345"}
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env=env_vars,
        timeout=120,
    )
    env = make_env(image_size=32, movement_noise=0.005)
    h = hashlib.sha256()
    obs, info = env.reset(seed=4)
    h.update(obs["frames"].tobytes())
    h.update(info["object_position"].tobytes())
    for k in range(12):
        obs, r, _, _, info = env.step(np.full(5, 0.3 * np.sin(k), dtype=np.float32))
        h.update(obs["frames"].tobytes())
        h.update(info["object_position"].tobytes())
        h.update(info["drone_position"].tobytes())
        h.update(np.float64(r).tobytes())
    assert out.stdout.strip() == h.hexdigest()


# ---------------------------------------------------------------------------- the World interface
class _ScriptedWorld(World):
    """A physics-free backend: the object flies in a straight line from the launcher
    (2, 0, 0.3) to the basket's centre (0, 0, 0.17) of a drone that holds still, arriving
    after 10 control steps; frames encode the camera angles and the time."""

    control_timestep = 0.02
    ARRIVAL = 10  # control steps

    def __init__(self):
        self.displacements = []
        self.closed = False

    def reset(self, throw):
        self.k = 0
        self.drone = np.zeros(3)
        self.drone_v = np.zeros(3)
        self.start = np.array([2.0, 0.0, 0.3])
        target = np.array([0.0, 0.0, drone_mod.DRONE_HALF[2] + drone_mod.BASKET_HEIGHT / 2])
        self.v = (target - self.start) / (self.ARRIVAL * self.control_timestep)

    def step(self, acceleration):
        self.drone_v = self.drone_v + np.asarray(acceleration) * self.control_timestep
        self.drone = self.drone + self.drone_v * self.control_timestep
        self.k += 1
        return StepEvents()

    def displace_drone(self, delta):
        self.displacements.append(np.asarray(delta).copy())
        self.drone = self.drone + delta

    def drone_position(self):
        return self.drone.copy()

    def drone_velocity(self):
        return self.drone_v.copy()

    def object_position(self):
        return self.start + self.v * self.k * self.control_timestep

    def object_velocity(self):
        return self.v.copy()

    def object_angular_speed(self):
        return 0.0

    def render_ego(self, pitch, yaw, size):
        img = np.zeros((size, size, 3), dtype=np.uint8)
        img[..., 0] = int(100 + 50 * pitch) % 256
        img[..., 1] = int(100 + 30 * yaw) % 256
        img[..., 2] = self.k
        return img

    def render_third_person(self, width, height, markers=None):
        return np.full((height, width, 3), 7, dtype=np.uint8)

    def close(self):
        self.closed = True


def test_env_runs_on_any_world_backend():
    world = _ScriptedWorld()
    env = DroneCatchEnv(world=world, image_size=16, render_mode="rgb_array", render_size=(20, 10))
    assert env.world is world
    obs, info = env.reset(seed=0)
    # the passive steps are rendered: the time channel of the 3 frames is 0, 1, 2
    assert [int(obs["frames"][3 * i + 2, 0, 0]) for i in range(3)] == [0, 1, 2]
    rewards, term, trunc = [], False, False
    while not (term or trunc):
        obs, r, term, trunc, info = env.step(np.zeros(5, dtype=np.float32))
        rewards.append(r)
    assert info["termination_reason"] == rules.CAUGHT and info["caught"] is True
    assert term is True and trunc is False
    assert info["step"] == _ScriptedWorld.ARRIVAL
    # in the basket's centre, 0.17 m above the drone's centre
    assert rewards[-1] == pytest.approx(1.0 - 0.01 * (drone_mod.DRONE_HALF[2] + 0.1))
    assert all(r < 0 for r in rewards[:-1])
    assert info["collisions"] == 0 and info["difficulty"] == "easy"
    np.testing.assert_allclose(info["object_velocity"], world.v, atol=1e-9)
    np.testing.assert_allclose(info["object_acceleration"], 0.0, atol=1e-6)
    assert env.render().shape == (10, 20, 3)
    assert world.displacements == []  # no movement noise asked for
    env.close()
    assert world.closed


def test_movement_noise_goes_through_the_world_backend():
    world = _ScriptedWorld()
    env = DroneCatchEnv(world=world, image_size=16, movement_noise=0.02)
    env.reset(seed=0)
    env.step(np.zeros(5))
    assert len(world.displacements) == rules.N_PASSIVE_FRAMES  # 2 passive steps + 1 step
    d = np.array(world.displacements)
    assert d.shape == (3, 3) and np.all(d != 0) and np.all(np.abs(d) < 0.2)


def test_oracle_camera_with_a_scripted_world():
    world = _ScriptedWorld()
    env = DroneCatchEnv(world=world, image_size=16, camera_mode="oracle")
    env.reset(seed=0)
    offset = np.array(drone_mod.CAMERA_OFFSET)
    for _ in range(5):
        obs, *_, info = env.step(np.array([0, 0, 0, 0.9, -0.9], dtype=np.float32))
        pitch, yaw = look_at_angles(world.object_position() - (world.drone_position() + offset))
        assert (info["camera_pitch"], info["camera_yaw"]) == pytest.approx((pitch, yaw))
        assert int(obs["frames"][6, 0, 0]) == int(100 + 50 * pitch) % 256


def test_oracle_camera_mode_observes_the_camera_angles():
    env = DroneCatchEnv(split="test", image_size=16, camera_mode="oracle")
    try:
        obs, info = env.reset(seed=0)
        assert set(obs) == {"frames", "camera"}
        assert env.observation_space.contains(obs)
        for _ in range(3):
            obs, _, _, _, info = env.step(np.zeros(5, dtype=np.float32))
            np.testing.assert_allclose(
                obs["camera"], [info["camera_pitch"], info["camera_yaw"]], atol=1e-6
            )
    finally:
        env.close()
    agent_env = DroneCatchEnv(split="test", image_size=16, camera_mode="agent")
    try:
        assert "camera" not in agent_env.reset(seed=0)[0]
    finally:
        agent_env.close()


# ---------------------------------------------------------------------------- strict input
@pytest.mark.parametrize(
    "action, error",
    [
        (np.zeros((5, 1), np.float32), ValueError),
        (np.zeros((1, 5), np.float32), ValueError),
        (np.zeros(4, np.float32), ValueError),
        (np.zeros(5, np.complex64), TypeError),
        (np.zeros(5, bool), TypeError),
        (["a"] * 5, TypeError),
        (np.array([0, 0, np.nan, 0, 0], np.float32), ValueError),
        (np.array([0, 0, 0, np.inf, 0]), ValueError),
    ],
)
def test_a_malformed_action_raises(make_env, action, error):
    env = make_env()
    env.reset(seed=0)
    with pytest.raises(error):
        env.step(action)
    env.step(np.zeros(5, np.float32))  # the env is still usable
    env.step([0, 0, 0, 0, 0])  # a list of 5 ints is an action


@pytest.mark.parametrize(
    "kw", [{"proprioception": "yes"}, {"proprioception": 1}, {"render_size": (0, 10)}]
)
def test_constructor_arguments_of_the_wrong_type_raise(kw):
    with pytest.raises(ValueError, match=next(iter(kw))):
        DroneCatchEnv(image_size=16, **kw)


def test_unknown_reset_options_raise(make_env):
    env = make_env()
    with pytest.raises(ValueError, match="unknown reset options.*'throws'"):
        env.reset(seed=0, options={"throws": 3})
    with pytest.raises(ValueError, match="must be a dict"):
        env.reset(seed=0, options=[("throw_id", 3)])
    env.reset(seed=0, options={"throw_id": None})  # the known ones pass


def test_step_and_reset_after_close_raise(make_env):
    env = make_env()
    env.reset(seed=0)
    env.close()
    env.close()  # closing twice is fine
    with pytest.raises(RuntimeError, match="closed"):
        env.step(np.zeros(5, np.float32))
    with pytest.raises(RuntimeError, match="closed"):
        env.reset(seed=0)
