"""The still and random sanity agents."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces

from vreact.agents import default_config, make_agent
from vreact.agents.simple import RandomAgent, StillAgent

ACTION_SPACE = spaces.Box(-1.0, 1.0, (5,), dtype=np.float32)


def _acts(agent, k=50):
    return np.array([agent.act({}) for _ in range(k)])


def test_still_agent_outputs_zeros():
    agent = StillAgent()
    agent.reset({}, {}, seed=3)
    for _ in range(3):
        a = agent.act({})
        assert a.dtype == np.float32 and a.shape == (5,)
        np.testing.assert_array_equal(a, np.zeros(5))
        assert ACTION_SPACE.contains(a)


def test_still_agent_keeps_the_drone_still(make_env, run_episode):
    env = make_env(split="test", image_size=16)
    agent = StillAgent()
    _, _, infos, _, _ = run_episode(env, seed=0, action=lambda k: agent.act({}))
    assert len(infos) > 5
    for info in infos:
        np.testing.assert_array_equal(info["drone_position"], np.zeros(3))


def test_random_agent_shapes_and_ranges():
    acts = _acts(RandomAgent(seed=0), 2000)
    assert acts.dtype == np.float32 and acts.shape == (2000, 5)
    assert all(ACTION_SPACE.contains(a) for a in acts[:50])
    assert acts.min() >= -1.0 and acts.max() <= 1.0
    assert acts.min() < -0.99 and acts.max() > 0.99
    assert np.abs(acts.mean(axis=0)).max() < 0.05
    assert len(np.unique(acts[:, 0])) == 2000


def test_random_agent_reproducible_with_a_seed():
    np.testing.assert_array_equal(_acts(RandomAgent(seed=5)), _acts(RandomAgent(seed=5)))
    assert not np.array_equal(_acts(RandomAgent(seed=5)), _acts(RandomAgent(seed=6)))
    agent = RandomAgent(seed=0)
    first = _acts(agent)
    agent.reset({}, {}, seed=None)  # no seed: the stream goes on
    assert not np.array_equal(_acts(agent), first)
    agent.reset({}, {}, seed=0)
    np.testing.assert_array_equal(_acts(agent), first)
    agent.reset({}, {}, seed=9)
    np.testing.assert_array_equal(_acts(agent), _acts(RandomAgent(seed=9)))


@pytest.mark.parametrize("seed", [0, 3])
def test_make_agent_random_uses_the_config_seed(seed):
    agent = make_agent("random", default_config("random", seed=seed))
    np.testing.assert_array_equal(_acts(agent), _acts(RandomAgent(seed=seed)))


def test_random_agent_drives_an_episode(make_env, run_episode):
    env = make_env(split="test", image_size=16)
    agent = RandomAgent(seed=1)
    _, _, infos, terms, truncs = run_episode(env, seed=2, action=lambda k: agent.act({}))
    assert terms[-1] or truncs[-1]
    assert np.linalg.norm(infos[-1]["drone_position"]) > 0.0
