"""The model-free agent: the saved policy's deterministic action, from the frames only."""

import numpy as np
import pytest

from vreact.agents.modelfree import ModelFreeAgent
from vreact.agents.zoo.modelfree import ModelFreeAgentConfig
from vreact.config import EnvConfig
from vreact.modelfree.policy import load_policy
from vreact.train.modelfree import main as train

S = 32  # px


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("modelfree") / "run"
    train(
        {
            "out": str(out),
            "n_envs": 1,
            "image_size": S,
            "n_steps": 8,
            "total_timesteps": 16,
            "checkpoint_every": 16,
            "progress": False,
        }
    )
    return out


def test_agent_acts_like_the_saved_policy_through_an_episode(run, make_env):
    agent = ModelFreeAgent(ModelFreeAgentConfig(), EnvConfig(image_size=S), run)
    assert agent.name == "modelfree"
    policy, _ = load_policy(run)
    env = make_env(image_size=S, split="test")
    obs, info = env.reset(seed=0)
    agent.reset(obs, info, seed=0)
    done, steps = False, 0
    while not done:
        a = agent.act(obs)
        assert a.dtype == np.float32 and a.shape == (5,)
        assert env.action_space.contains(a)
        want, _ = policy.predict({"frames": obs["frames"]}, deterministic=True)
        np.testing.assert_allclose(a, np.clip(want, -1, 1), rtol=0, atol=1e-6)
        obs, _, term, trunc, info = env.step(a)
        done, steps = term or trunc, steps + 1
        assert steps <= 60, "the episode should end within 50 control steps"
    assert info["termination_reason"] in {"caught", "floor", "rest", "timeout"}
    np.testing.assert_array_equal(agent.act(obs), agent.act(obs))  # deterministic


def test_agent_ignores_extra_observation_keys(run):
    agent = ModelFreeAgent(ModelFreeAgentConfig(), EnvConfig(image_size=S), run)
    frames = np.random.default_rng(0).integers(0, 256, (9, S, S), dtype=np.uint8)
    a = agent.act({"frames": frames})
    b = agent.act({"frames": frames, "proprio": np.ones(11, np.float32)})
    np.testing.assert_array_equal(a, b)


def test_agent_refuses_mismatched_frames(run, tmp_path):
    with pytest.raises(ValueError, match=f"trained on {S} px .* env renders 64 px"):
        ModelFreeAgent(ModelFreeAgentConfig(), EnvConfig(image_size=64), run)
    agent = ModelFreeAgent(ModelFreeAgentConfig(), EnvConfig(image_size=S), run)
    with pytest.raises(ValueError, match=r"shape \(9, 32, 32\)"):
        agent.act({"frames": np.zeros((9, 16, 16), dtype=np.uint8)})
    with pytest.raises(FileNotFoundError, match="vreact train modelfree"):
        ModelFreeAgent(ModelFreeAgentConfig(), EnvConfig(image_size=S), tmp_path / "missing")


def test_an_untrained_run_is_a_loadable_placeholder(tmp_path):
    from vreact.train.modelfree import ModelFreeConfig, init_run

    run = init_run(ModelFreeConfig(out=str(tmp_path / "init"), image_size=16))
    assert not (run / "progress.json").exists()
    agent = ModelFreeAgent(ModelFreeAgentConfig(), EnvConfig(image_size=16), run)
    a = agent.act({"frames": np.full((9, 16, 16), 128, dtype=np.uint8)})
    assert a.shape == (5,) and np.all(np.abs(a) <= 1.0)
    with pytest.raises(ValueError, match="different config, differing in image_size"):
        init_run(ModelFreeConfig(out=str(run), image_size=32))
