"""The sensor's timing (vreact.task.sensing; the env's latency_ms and camera_hz): what a
decision sees is exactly what the default env showed at the earlier step, the stack holds
the frames taken, the default is unchanged, bad values are refused with the fix."""

from __future__ import annotations

import numpy as np
import pytest

from vreact.config import EnvConfig
from vreact.task.sensing import NO_FRAME, SensorTiming, frame_every, latency_steps

STILL = np.zeros(5, dtype=np.float32)  # no acceleration, camera straight ahead


def _frames_by_step(env, n: int, seed: int = 5) -> tuple[list[dict], dict[int, np.ndarray]]:
    """The observations of ``n`` still steps and the newest frame of each step."""
    obs, info = env.reset(seed=seed)
    seen = [obs]
    # the reset's stack: the frames of steps 0, 1, 2
    newest = {k: obs["frames"][3 * k : 3 * k + 3] for k in range(3)}
    assert info["step"] == 2
    for _ in range(n):
        obs, *_, info = env.step(STILL)
        seen.append(obs)
        newest[info["step"]] = obs["frames"][6:9]
    return seen, newest


def test_timing_in_control_steps():
    assert SensorTiming.of(0, 50).default
    assert SensorTiming.of(40, 50) == SensorTiming(latency=2, frame_every=1)
    assert SensorTiming.of(80.0, 12.5) == SensorTiming(latency=4, frame_every=4)
    assert latency_steps(20) == 1 and frame_every(25) == 2 and frame_every(10) == 5


@pytest.mark.parametrize(
    "kw, needle",
    [
        ({"latency_ms": 30}, "multiple of 20"),
        ({"latency_ms": -20}, "latency_ms"),
        ({"latency_ms": float("nan")}, "latency_ms"),
        ({"camera_hz": 30}, "50 / k"),
        ({"camera_hz": 0}, "camera_hz"),
        ({"camera_hz": 100}, "camera_hz"),
    ],
)
def test_bad_timing_is_refused_with_the_fix(kw, needle):
    with pytest.raises(ValueError, match=needle):
        EnvConfig(**kw)


def test_records_name_the_timing_only_when_set():
    assert "latency_ms" not in EnvConfig().record()
    assert "camera_hz" not in EnvConfig().record()
    rec = EnvConfig(latency_ms=40.0, camera_hz=25.0).record()
    assert rec["latency_ms"] == 40.0 and rec["camera_hz"] == 25.0
    assert EnvConfig(**rec) == EnvConfig(latency_ms=40.0, camera_hz=25.0)


def test_default_timing_is_the_env_unchanged(make_env):
    a = make_env(split="val")
    b = make_env(split="val", latency_ms=0.0, camera_hz=50.0)
    sa, _ = _frames_by_step(a, 4)
    sb, _ = _frames_by_step(b, 4)
    for oa, ob in zip(sa, sb, strict=True):
        assert set(oa) == set(ob) == {"frames"}
        assert np.array_equal(oa["frames"], ob["frames"])


@pytest.mark.parametrize("latency_ms", [20.0, 40.0, 80.0])
def test_latency_shows_the_frames_of_step_t_minus_latency(make_env, latency_ms):
    lag = latency_steps(latency_ms)
    base, _ = _frames_by_step(make_env(split="val"), 8)
    env = make_env(split="val", latency_ms=latency_ms)
    assert "frame_steps" in env.observation_space.spaces
    late, _ = _frames_by_step(env, 8)
    # observation i is of control step i + 2 (the reset's 2 passive steps)
    for i, obs in enumerate(late):
        step = i + 2
        if step - lag >= 2:  # the default env's observation of step - lag
            assert np.array_equal(obs["frames"], base[step - lag - 2]["frames"])
            assert obs["frame_steps"].tolist() == [step - lag - 2, step - lag - 1, step - lag]
        elif step - lag >= 0:  # fewer than 3 frames taken by then: the oldest repeated
            assert obs["frame_steps"][-1] == step - lag and obs["frame_steps"][0] == 0
        else:  # nothing old enough to see yet
            assert (obs["frame_steps"] == NO_FRAME).all() and not obs["frames"].any()


@pytest.mark.parametrize("camera_hz, every", [(25.0, 2), (12.5, 4)])
def test_camera_rate_stacks_the_frames_taken(make_env, camera_hz, every):
    _, newest = _frames_by_step(make_env(split="val"), 12)
    slow, _ = _frames_by_step(make_env(split="val", camera_hz=camera_hz), 12)
    for i, obs in enumerate(slow):
        step = i + 2
        steps = obs["frame_steps"].tolist()
        assert steps[-1] == step - step % every  # the newest frame taken by now
        assert all(s % every == 0 for s in steps) and steps == sorted(steps)
        for k, s in enumerate(steps):  # each the frame the default env rendered then
            assert np.array_equal(obs["frames"][3 * k : 3 * k + 3], newest[s])


def test_latency_delays_proprioception_and_the_oracle_camera(make_env):
    base = make_env(split="val", proprioception=True, camera_mode="oracle")
    late = make_env(split="val", proprioception=True, camera_mode="oracle", latency_ms=40.0)
    act = np.array([1.0, 0.5, 0.2, 0.0, 0.0], dtype=np.float32)  # the drone moves
    ob, _ = base.reset(seed=2)
    ol, _ = late.reset(seed=2)
    seen_base = [ob]
    for _ in range(6):
        ob, *_ = base.step(act)
        ol, *_ = late.step(act)
        seen_base.append(ob)
    # the last observation is of step 8: the late env shows step 6's (index 4)
    assert np.array_equal(ol["proprio"], seen_base[4]["proprio"])
    assert np.array_equal(ol["camera"], seen_base[4]["camera"])
    assert not np.array_equal(ol["proprio"], seen_base[6]["proprio"])


def test_a_delayed_agent_reads_its_state_at_the_frame_and_rolls_on():
    """ours-uniform under 40 ms: the forecaster's state input is the dead-reckoned state of
    the newest frame's step (not of now), and the forecast starts 2 steps further on."""
    from vreact.agents import default_config, make_agent
    from vreact.env import DroneCatchEnv

    env_cfg = EnvConfig(split="val", latency_ms=40.0)
    agent = make_agent("ours-uniform", default_config("ours-uniform"), env_cfg)
    env = DroneCatchEnv(config=env_cfg)
    try:
        obs, info = env.reset(seed=3)
        agent.reset(obs, info, seed=0)
        states = {}
        for _ in range(6):
            states[agent.step_index] = agent._state_now(obs)
            action = agent.act(obs)
            obs, *_, info = env.step(action)
        t = agent.step_index
        taken = int(obs["frame_steps"][-1])
        assert t - taken == 2 and agent.frame_delay(obs) == 2
        assert np.array_equal(agent.state_vector(obs), states[taken])
        assert not np.array_equal(agent.state_vector(obs), agent._state_now(obs))
        est = agent.estimate(obs)
        from vreact.agents.learned import _rollout

        fc = agent.forecast(obs)
        assert np.allclose(fc, _rollout(est, 2 + agent.cfg.horizon)[2:])
    finally:
        env.close()


def test_a_blind_agent_holds_still():
    """At 80 ms the first two decisions see no frame: the agent does not move."""
    from vreact.agents import default_config, make_agent
    from vreact.env import DroneCatchEnv

    env_cfg = EnvConfig(split="val", latency_ms=80.0)
    agent = make_agent("ours-long", default_config("ours-long"), env_cfg)
    env = DroneCatchEnv(config=env_cfg)
    try:
        obs, info = env.reset(seed=4)
        agent.reset(obs, info, seed=0)
        for k in range(3):
            action = agent.act(obs)
            blind = bool((obs["frame_steps"] < 0).all())
            assert blind == (k < 2)
            if blind:
                assert np.array_equal(action[:3], np.zeros(3))
            obs, *_ = env.step(action)
        assert np.abs(action[:3]).sum() > 0  # once it sees the throw, it moves
    finally:
        env.close()
