"""Gymnasium conventions: the registered time limit, async vector envs after rendering in
the parent, and RecordVideo with what vreact declares (moviepy)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np

import vreact
from vreact.task import rules

ASYNC_AFTER_RENDER = """
import json, numpy as np, gymnasium as gym, vreact
env = gym.make("vreact/DroneCatch-v0", image_size=32)
env.reset(seed=5)  # the parent renders (EGL) before forking its workers
env.close()
vec = gym.make_vec("vreact/DroneCatch-v0", num_envs=2, vectorization_mode="{mode}",
                   image_size=32)
try:
    obs, _ = vec.reset(seed=[0, 1])
    obs, *_ = vec.step(np.zeros((2, 5), np.float32))
    print(json.dumps({{"sums": obs["frames"].reshape(2, -1).sum(1).tolist()}}))
except Exception as e:
    print(json.dumps({{"error": str(e)}}))
finally:
    vec.close()
"""


def _python(code: str, **env) -> dict:
    r = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=180,  # a hang (the bug this guards against) fails here
        env={**os.environ, **env},
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.splitlines()[-1])


def test_registration_declares_the_episode_length():
    spec = gym.spec(vreact.ENV_ID)
    assert spec.max_episode_steps == vreact.MAX_EPISODE_STEPS
    env = gym.make(vreact.ENV_ID, image_size=32)
    try:
        _, info = env.reset(seed=0)
        # reset spends the passive control steps; the rest are the env.step calls
        assert info["step"] + spec.max_episode_steps == rules.MAX_STEPS
        wrapper, names = env, []
        while wrapper is not env.unwrapped:
            names.append(type(wrapper).__name__)
            wrapper = wrapper.env
        assert "TimeLimit" in names
    finally:
        env.close()


def test_async_vector_env_works_after_rendering_in_the_parent():
    fork = _python(ASYNC_AFTER_RENDER.format(mode="async"))
    sync = _python(ASYNC_AFTER_RENDER.format(mode="sync"))
    assert "error" not in fork, fork
    assert fork["sums"] == sync["sums"] and fork["sums"][0] != fork["sums"][1]


def test_a_fork_that_would_hang_is_an_error_that_names_the_fix():
    # llvmpipe threads in the parent (not vreact's default): the forked worker would hang
    out = _python(ASYNC_AFTER_RENDER.format(mode="async"), LP_NUM_THREADS="1")
    assert "spawn or forkserver" in out.get("error", ""), out


def test_record_video_writes_the_episode(tmp_path):
    env = gym.make(vreact.ENV_ID, image_size=32, render_mode="rgb_array")
    env = gym.wrappers.RecordVideo(env, str(tmp_path), episode_trigger=lambda _: True)
    env.reset(seed=3)
    steps, done = 0, False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(5, np.float32))
        steps, done = steps + 1, term or trunc
    env.close()
    (video,) = tmp_path.glob("*.mp4")
    frames = imageio.mimread(video, memtest=False)
    assert len(frames) == steps + 1  # the reset's view, then one per step
    assert frames[0].shape == (240, 320, 3)
    assert env.metadata["render_fps"] == 50
