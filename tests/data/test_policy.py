"""The behavior policies: the mixed policy's modes and their shares, what each mode does."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from vreact.agents.options import ForecasterOptions
from vreact.config import EnvConfig
from vreact.data.mix import MixConfig
from vreact.data.policy import BehaviorPolicy
from vreact.plan.dynamics import DeadReckoning, DroneModel

ENV = EnvConfig(split="val", image_size=16)


@pytest.fixture(scope="module")
def mixed():
    p = BehaviorPolicy("mixed", ForecasterOptions(n_samples=32), ENV)
    yield p
    p.close()


def test_mode_shares_follow_the_mix(mixed):
    modes = Counter(mixed._draw_mode(np.random.default_rng(s)) for s in range(4000))
    assert set(modes) == {"oracle_noisy", "oracle", "still_tracking"}
    assert abs(modes["oracle_noisy"] / 4000 - 0.6) < 0.03
    assert abs(modes["oracle"] / 4000 - 0.2) < 0.03
    assert abs(modes["still_tracking"] / 4000 - 0.2) < 0.03


def test_modes_act_as_documented(mixed, make_env):
    env = make_env(split="val")
    obs, info = env.reset(seed=0)
    dr = DeadReckoning(DroneModel())
    seen = {}
    for seed in range(40):
        mode = mixed.reset(obs, info, seed=seed)
        if mode in seen:
            continue
        acts = np.stack([mixed.act(obs, dr) for _ in range(8)])
        seen[mode] = acts
        if len(seen) == 3:
            break
    assert set(seen) == {"oracle", "oracle_noisy", "still_tracking"}
    for acts in seen.values():
        assert acts.dtype == np.float32 and np.all(np.abs(acts) <= 1)
    assert not seen["still_tracking"][:, :3].any()  # holds still
    assert seen["still_tracking"][:, 3:].std(axis=0).max() > 0.01  # the camera moves
    assert np.abs(seen["oracle_noisy"]).max() > 0


def test_noise_is_ar1_with_the_stated_scale(mixed, make_env):
    env = make_env(split="val")
    obs, info = env.reset(seed=0)
    mixed.reset(obs, info, seed=0)
    scale = np.array([0.3, 0.3, 0.3, 0.1, 0.1])
    n = np.stack([mixed._ar_noise(scale) for _ in range(20_000)])
    np.testing.assert_allclose(n.std(axis=0), scale, rtol=0.1)
    lag1 = [np.corrcoef(n[:-1, i], n[1:, i])[0, 1] for i in range(5)]
    np.testing.assert_allclose(lag1, 0.8, atol=0.03)


def test_unknown_policy_and_bad_mix():
    with pytest.raises(ValueError, match="unknown policy 'greedy'"):
        BehaviorPolicy("greedy")
    with pytest.raises(ValueError, match="sum to 1"):
        MixConfig(p_oracle=0.5)
    with pytest.raises(ValueError, match="noise_correlation"):
        MixConfig(noise_correlation=1.0)


def test_camera_offset_turns_the_camera_away_from_the_object(make_env):
    """With camera_offset_deg, the camera's aim differs from the planner's by an angular
    offset of about the stated std; the accelerations are untouched."""
    from vreact.env import PITCH_SCALE, YAW_SCALE

    env = make_env(split="val")
    obs, info = env.reset(seed=0)
    plain = BehaviorPolicy("mixed", ForecasterOptions(n_samples=32), ENV)
    turned = BehaviorPolicy(
        "mixed", ForecasterOptions(n_samples=32), ENV, MixConfig(camera_offset_deg=12.0)
    )
    d_pitch, d_angle = [], []
    try:
        for seed in range(30):
            m1, m2 = plain.reset(obs, info, seed=seed), turned.reset(obs, info, seed=seed)
            assert m1 == m2
            dr1, dr2 = DeadReckoning(DroneModel()), DeadReckoning(DroneModel())
            a1, a2 = plain.act(obs, dr1), turned.act(obs, dr2)
            if m1 == "still_tracking":
                continue  # its own camera noise draws come first: compare the oracle modes
            np.testing.assert_allclose(a1[:3], a2[:3], atol=1e-6)
            pitch = a1[3] * PITCH_SCALE
            d_pitch.append((a2[3] - a1[3]) * PITCH_SCALE)
            dy = (a2[4] - a1[4] + 1.0) % 2.0 - 1.0
            d_angle.append(dy * YAW_SCALE * max(np.cos(pitch), 0.2))
    finally:
        plain.close()
        turned.close()
    spread = np.degrees(np.std(np.r_[d_pitch, d_angle]))
    assert 6.0 < spread < 20.0, spread
    with pytest.raises(ValueError, match="camera_offset_deg"):
        MixConfig(camera_offset_deg=-1.0)
