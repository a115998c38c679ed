"""One renderer per process: the worlds of a process (a worker's lockstep envs) share one
GL context and one upload of each scene, and render the same frames, bit for bit, as a
world with a renderer of its own."""

from __future__ import annotations

import numpy as np

from vreact.config import EnvConfig
from vreact.env import DroneCatchEnv
from vreact.world import render
from vreact.world.mujoco_world import MAX_RENDER_HEIGHT, MAX_RENDER_WIDTH

ENV = EnvConfig(split="val", image_size=32)
ACTION = np.array([0.3, -0.2, 0.5, 0.1, -0.3], dtype=np.float32)


def _frames(env: DroneCatchEnv, seed: int, steps: int = 6) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    out = [obs["frames"].copy()]
    for _ in range(steps):
        obs, *_ = env.step(ACTION)
        out.append(obs["frames"].copy())
    return out


def test_lockstep_worlds_share_one_renderer_and_render_what_a_private_one_renders(monkeypatch):
    monkeypatch.setattr(render, "_shared", None)  # a fresh one (other tests' worlds keep theirs)
    # the reference: each env alone, with a renderer of its own (as before the sharing)
    alone = {}
    for seed in (0, 1, 2):
        env = DroneCatchEnv(config=ENV)
        own = render.Renderer(MAX_RENDER_WIDTH, MAX_RENDER_HEIGHT)
        env.world._renderer = own  # its world renders through its own GL context
        try:
            alone[seed] = _frames(env, seed)
        finally:
            env.world._renderer = None
            own.close()
            env.close()
    # three envs stepping in lockstep (interleaved renders), through the shared renderer
    envs = [DroneCatchEnv(config=ENV) for _ in range(3)]
    try:
        obs = [env.reset(seed=s)[0]["frames"].copy() for s, env in enumerate(envs)]
        together = {s: [o] for s, o in enumerate(obs)}
        for _ in range(6):
            for s, env in enumerate(envs):
                together[s].append(env.step(ACTION)[0]["frames"].copy())
        scenes = {env.world.scene.layout.index for env in envs}
        shared = {id(env.world._renderer) for env in envs}
        assert len(shared) == 1  # one GL context for the three
        assert len(envs[0].world._renderer._contexts) == len(scenes)  # one upload a scene
    finally:
        for env in envs:
            env.close()
    for s in alone:
        assert all(np.array_equal(a, b) for a, b in zip(alone[s], together[s], strict=True)), s
    assert render._shared is None  # the last world closed it


def test_a_forked_process_makes_its_own_renderer(monkeypatch):
    """A child forked from a process that rendered does not reuse its parent's context."""
    monkeypatch.setattr(render, "_shared", None)
    r = render.shared_renderer(64, 64)
    saved, saved_getpid = render._shared, render.os.getpid
    try:
        monkeypatch.setattr(render.os, "getpid", lambda: saved[0] + 1)  # as the child sees it
        monkeypatch.setattr(render, "Renderer", lambda w, h: ("the child's own", w, h))
        assert render.shared_renderer(64, 64) == ("the child's own", 64, 64)
    finally:
        render._shared = saved
        monkeypatch.setattr(render.os, "getpid", saved_getpid)
        render.release_shared(r)
    assert render._shared is None
