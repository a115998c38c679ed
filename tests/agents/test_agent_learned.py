"""The forecaster-based agents: what each forecasts from the same network outputs."""

import numpy as np
import pytest
import torch

from vreact.agents.learned import CPPAgent, CPPKalmanAgent, MEUniformAgent, OursUniformAgent
from vreact.agents.options import ForecasterOptions
from vreact.config import EnvConfig
from vreact.forecast.model import Forecaster, ForecasterConfig
from vreact.forecast.nme import nme_rollout


class Scripted(Forecaster):
    """A forecaster whose estimates follow a known script (object moving at constant velocity)."""

    def __init__(self, heads=("position", "velocity", "acceleration")):
        super().__init__(ForecasterConfig(image_size=16, heads=heads))
        self.calls = 0

    def forward(self, frames, state):
        t = self.calls * 0.02
        self.calls += 1
        pos = torch.tensor([[2.0 - 3.0 * t, 0.1, 0.5]])
        out = {"features": torch.zeros(1, 256), "position": pos}
        if "velocity" in self.cfg.heads:
            out["velocity"] = torch.tensor([[-3.0, 0.0, 0.0]])
            out["acceleration"] = torch.tensor([[0.0, 0.0, -9.81]])
        return out


ENV = EnvConfig(image_size=16)
OBS = {"frames": np.zeros((9, 16, 16), dtype=np.uint8)}
INFO = {"step": 2, "object_position": np.array([2.0, 0.1, 0.5])}


def _agent(cls, heads=("position", "velocity", "acceleration"), **kw):
    agent = cls(ForecasterOptions(n_samples=50, horizon=3), ENV, Scripted(heads), **kw)
    agent.reset(OBS, INFO, seed=0)
    return agent


def test_ours_uniform_forecast_is_the_nme_rollout_of_the_estimate():
    agent = _agent(OursUniformAgent)
    fc = agent.forecast(OBS)
    ref = nme_rollout(
        torch.tensor([2.0, 0.1, 0.5]), torch.tensor([-3.0, 0, 0]), torch.tensor([0, 0, -9.81]), 3
    ).numpy()
    np.testing.assert_allclose(fc, ref, atol=1e-6)


def test_cpp_plans_to_the_current_position():
    fc = _agent(CPPAgent, heads=("position",)).forecast(OBS)
    np.testing.assert_allclose(fc, np.repeat([[2.0, 0.1, 0.5]], 3, axis=0), atol=1e-6)


def test_cpp_kf_learns_the_velocity_from_positions():
    agent = _agent(CPPKalmanAgent, heads=("position",), process_std=0.04)
    for _ in range(25):
        fc = agent.forecast(OBS)
    vel = agent.kf.x[3:]
    assert vel[0] == pytest.approx(-3.0, abs=0.3)  # the scripted object moves at -3 m/s in x
    assert fc[2, 0] < fc[0, 0]  # and the forecast moves with it


def test_me_uniform_estimates_once_and_rolls_out():
    agent = _agent(MEUniformAgent)
    first = agent.act(OBS)
    assert first.shape == (5,)
    calls = agent.net.calls
    for _ in range(5):
        agent.act(OBS)
    assert agent.net.calls == calls  # no further visual updates
    fc = agent.forecast(OBS)
    full = nme_rollout(
        torch.tensor([2.0, 0.1, 0.5]), torch.tensor([-3.0, 0, 0]), torch.tensor([0, 0, -9.81]), 9
    ).numpy()
    np.testing.assert_allclose(fc, full[6:9], atol=1e-5)


def test_forecast_errors_are_logged_against_the_truth():
    agent = _agent(OursUniformAgent)
    agent.act(OBS)
    agent.observe({"object_position": np.array([2.0 - 0.06, 0.1, 0.5])})
    agent.act(OBS)
    stats = agent.episode_stats()
    assert stats["forecast_position_l2"] == pytest.approx(0.0, abs=1e-5)


def test_image_size_mismatch_is_refused():
    with pytest.raises(ValueError, match="px"):
        OursUniformAgent(ForecasterOptions(), EnvConfig(image_size=32), Scripted())
