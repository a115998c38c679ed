"""Shared fixtures for the vreact test suite.

MuJoCo picks its GL backend when it is first imported, so ``vreact`` (which defaults
``MUJOCO_GL`` to ``egl``) is imported here before anything can import ``mujoco``.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import vreact  # noqa: E402,F401  (sets MUJOCO_GL / PYOPENGL_PLATFORM, registers the env)
from vreact.env import DroneCatchEnv  # noqa: E402
from vreact.task.throws import (
    Throw,  # noqa: E402
    sample_throw,  # noqa: E402
)
from vreact.world.mujoco_world import MujocoWorld  # noqa: E402

SMALL = 32  # px, ego frame size for tests that do not look at image content


@pytest.fixture
def make_env():
    """Factory for DroneCatchEnv instances that are closed (GL context freed) afterwards."""
    envs: list = []

    def factory(**kwargs) -> DroneCatchEnv:
        kwargs.setdefault("image_size", SMALL)
        env = DroneCatchEnv(**kwargs)
        envs.append(env)
        return env

    yield factory
    for env in envs:
        env.close()


@pytest.fixture(scope="session")
def world():
    """One MujocoWorld shared by the physics tests (each test resets it)."""
    w = MujocoWorld()
    yield w
    w.close()


@pytest.fixture(scope="session")
def base_throw() -> Throw:
    """A valid, deterministic throw in scene 0 (its launcher spot is free floor)."""
    return sample_throw(np.random.default_rng(1234), "train", scene=0)


def with_category(throw: Throw, category: str) -> Throw:
    return dataclasses.replace(throw, category=category)


def _place_object(world: MujocoWorld, pos_world, vel_world=(0.0, 0.0, 0.0)) -> None:
    """Overwrite the active object's free-joint state (world frame) and refresh derived
    quantities."""
    h = world.scene.objects[world.throw.category]
    d = world.data
    d.qpos[h.qpos : h.qpos + 3] = pos_world
    d.qpos[h.qpos + 3 : h.qpos + 7] = [1.0, 0.0, 0.0, 0.0]
    d.qvel[h.dof : h.dof + 3] = vel_world
    d.qvel[h.dof + 3 : h.dof + 6] = 0.0
    mujoco.mj_forward(world.model, d)


def _run_episode(env, seed=None, action=None, options=None, max_steps=60):
    """Reset and step until the episode ends; returns (observations, rewards, infos,
    terminated flags, truncated flags), the reset's observation and info first in the
    observation/info lists."""
    obs, info = env.reset(seed=seed, options=options)
    observations, infos, rewards, terms, truncs = [obs], [info], [], [], []
    act = np.zeros(5, dtype=np.float32) if action is None else action
    for _ in range(max_steps):
        a = act(len(rewards)) if callable(act) else act
        obs, r, term, trunc, info = env.step(a)
        observations.append(obs)
        infos.append(info)
        rewards.append(r)
        terms.append(term)
        truncs.append(trunc)
        if term or trunc:
            break
    return observations, rewards, infos, terms, truncs


@pytest.fixture(name="with_category")
def with_category_fixture():
    """``with_category(throw, name)``: the same throw with another object."""
    return with_category


@pytest.fixture
def place_object():
    """``place_object(world, pos_world, vel_world=0)``: teleport the active object."""
    return _place_object


@pytest.fixture
def run_episode():
    """``run_episode(env, seed, action, options)``: one whole episode (see _run_episode)."""
    return _run_episode
