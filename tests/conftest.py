"""Shared fixtures for the vreact test suite.

MuJoCo picks its GL backend when it is first imported, so ``vreact`` (which defaults
``MUJOCO_GL`` to ``egl``) is imported here before anything can import ``mujoco``.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")
# the suite's own evaluations on test are not this project's looks (vreact.eval.looks): they
# go to a log of the test session, never into the checkout's results/test_looks.jsonl
if "VREACT_TEST_LOOKS" not in os.environ:
    import tempfile

    os.environ["VREACT_TEST_LOOKS"] = os.path.join(
        tempfile.mkdtemp(prefix="vreact-looks-"), "test_looks.jsonl"
    )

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


# ------------------------------------------------------------------ markers
# (pyproject.toml names them; `make test-fast` runs the rest). By file, then by test name.
FILE_MARKS = {
    "test_ray.py": "ray",
    "test_train_remote.py": "ray",
    "test_kill_commands.py": "kill",
    "test_kill_resume.py": "kill",
    "test_wheel.py": "packaging",
    "test_first_hour.py": "packaging",
}
# by name: kill tests only ("ray" in a name is as often the ray heads or the error without
# Ray; the tests that start a Ray cluster are the files above)
NAME_MARKS = {"kill": "kill"}
# measured with `pytest --durations=80` on the 2-core machine: the files whose tests (or
# module fixtures) add up to more than about 10 s
SLOW_FILES = {
    "test_pack.py",
    "test_report_results.py",
    "test_train_forecaster.py",
    "test_generate.py",
    "test_train_modelfree.py",
    "test_train_long_head.py",
    "test_paper_preset_cli.py",
    "test_train_sampler.py",
    "test_experiments.py",
    "test_integrity.py",
    "test_agent_episodes_unchanged.py",
    "test_eval_throughput_bench.py",
    "test_train_throughput_bench.py",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        fname = item.path.name
        marks = {FILE_MARKS[fname]} if fname in FILE_MARKS else set()
        words = set(item.name.lower().replace("[", "_").split("_"))
        marks |= {m for w, m in NAME_MARKS.items() if w in words}
        if fname in SLOW_FILES:
            marks.add("slow")
        for m in sorted(marks):
            item.add_marker(getattr(pytest.mark, m))
        # Ray clusters and kill timings share the machine badly: one xdist worker each
        for m in ("ray", "kill"):
            if m in marks:
                item.add_marker(pytest.mark.xdist_group(m))
                break
