"""cpp-kf-ballistic: a ballistic filter that tracks a thrown object, gates outliers and
skips frames where the object is out of view; registered with its own options."""

from __future__ import annotations

import numpy as np
import pytest

from vreact.agents import default_config, make_agent, registry
from vreact.agents.learned import BallisticKF
from vreact.config import EnvConfig
from vreact.env import GRAVITY
from vreact.world.scene import CONTROL_TIMESTEP as DT


def _path(p0, v0, steps):
    t = DT * np.arange(steps)[:, None]
    return p0 + t * v0 + 0.5 * t * t * np.array([0.0, 0.0, -GRAVITY])


def test_the_filter_follows_a_ballistic_flight_and_forecasts_it():
    p0, v0 = np.array([4.0, 0.5, 1.0]), np.array([-5.0, 0.2, 4.0])
    truth = _path(p0, v0, 40)
    rng = np.random.default_rng(0)
    kf = BallisticKF(DT, accel_std=1.0, measurement_std=0.05, gate=11.34)
    kf.start(truth[0] + rng.normal(0, 0.05, 3), np.zeros(3))  # it starts not knowing v
    for k in range(1, 30):
        kf.predict()
        kf.update(truth[k] + rng.normal(0, 0.05, 3))
    assert np.abs(kf.x[3:] - (v0 + DT * 29 * np.array([0, 0, -GRAVITY]))).max() < 0.5
    assert np.linalg.norm(kf.rollout(3) - truth[30:33], axis=1).max() < 0.1  # m
    assert kf.gated == 0


def test_an_outlier_is_gated_unless_the_gate_is_off():
    p0, v0 = np.array([4.0, 0.0, 1.0]), np.array([-5.0, 0.0, 4.0])
    truth = _path(p0, v0, 12)
    for gate, kept in ((11.34, False), (0.0, True)):
        kf = BallisticKF(DT, accel_std=1.0, measurement_std=0.05, gate=gate)
        kf.start(truth[0], v0)
        for k in range(1, 10):
            kf.predict()
            kf.update(truth[k])
        kf.predict()
        before = kf.x.copy()
        assert kf.update(truth[10] + np.array([0.0, 3.0, 0.0])) is kept  # 3 m off: an outlier
        assert np.array_equal(kf.x, before) is not kept
        assert kf.gated == (0 if kept else 1)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"accel_std": -1.0}, "accel_std"),
        ({"measurement_std": 0.0}, "measurement_std"),
        ({"min_visible": 1.5}, "min_visible"),
        ({"gate": float("nan")}, "gate"),
    ],
)
def test_bad_noise_settings_are_refused_by_name(kw, match):
    with pytest.raises(ValueError, match=match):
        default_config("cpp-kf-ballistic", **kw)


def test_it_is_registered_with_its_own_options():
    spec = registry.get("cpp-kf-ballistic")
    assert spec.roles == ("cpp",) and spec.label == "CPP + ballistic Kalman filter"
    assert "cpp-kf-ballistic" in registry.option_owners()["gate"]  # ours-long-kf's too
    with pytest.raises(ValueError, match="gate applies to cpp-kf-ballistic"):
        default_config("cpp", gate=4.0)


def test_the_agent_plays_an_episode_and_counts_its_gated_measurements():
    from vreact.env import DroneCatchEnv

    env_cfg = EnvConfig(split="val")
    env = DroneCatchEnv(config=env_cfg)
    agent = make_agent("cpp-kf-ballistic", default_config("cpp-kf-ballistic"), env_cfg)
    try:
        obs, info = env.reset(seed=3)
        agent.reset(obs, info, seed=3)
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(agent.act(obs))
            agent.observe(info)
            done = term or trunc
        stats = agent.episode_stats()
        assert stats["kf_gated"] >= 0 and stats["forecast_position_l2"] > 0
    finally:
        agent.close()
        env.close()
