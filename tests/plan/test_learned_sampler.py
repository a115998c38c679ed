"""The learned action sampler: policy outputs, sampling, mixture density, checkpoints."""

import math

import numpy as np
import pytest
import torch

from vreact.plan.learned_sampler import (
    LearnedSampler,
    SamplerConfig,
    SamplerPolicy,
    forecaster_fingerprint,
    load_sampler,
    policy_inputs,
    save_sampler,
)
from vreact.plan.samplers import PlanContext


def _context(h=3):
    return PlanContext(
        torch.tensor([0.1, 0.0, 0.2]),
        torch.tensor([1.0, 0.0, 0.0]),
        torch.tensor([[1.0, 0.2, 0.5]] * h),
        {"features": torch.randn(256), "drone_acceleration": np.zeros(3)},
    )


def test_policy_outputs_are_bounded_and_std_has_a_floor():
    torch.manual_seed(0)
    pol = SamplerPolicy(SamplerConfig(std_floor=0.05))
    with torch.no_grad():
        pol.std.bias.fill_(-50.0)  # softplus -> 0: the floor is what is left
        mean, std, value = pol(torch.randn(7, 15) * 10, torch.randn(7, 256))
    assert mean.shape == std.shape == (7, 3) and value.shape == (7,)
    assert float(mean.abs().max()) <= 1.0
    torch.testing.assert_close(std, torch.full_like(std, 0.05), atol=1e-6, rtol=0)


def test_policy_inputs_are_relative_to_the_drone():
    fc = torch.tensor([[2.0, 1.0, 0.5], [2.1, 1.0, 0.4]])
    x = policy_inputs(fc, torch.tensor([1.0, 1.0, 0.5]), torch.zeros(3), torch.zeros(3))
    assert x.shape == (12,)
    torch.testing.assert_close(x[:6], torch.tensor([1.0, 0.0, 0.0, 1.1, 0.0, -0.1]))


def test_samples_concentrate_around_the_mean_and_stay_in_the_box():
    cfg = SamplerConfig(max_acceleration=20.0, uniform_share=0.1)
    pol = SamplerPolicy(cfg)
    with torch.no_grad():  # mean 0.5 (10 m/s^2) on every axis, std at the floor
        pol.mean.weight.zero_()
        pol.mean.bias.fill_(math.atanh(0.5))
        pol.std.weight.zero_()
        pol.std.bias.fill_(-50.0)
    s = LearnedSampler(pol, seed=3)
    a = s.sample(1000, 3, _context())
    assert a.shape == (3, 3, 1000)
    assert float(a.abs().max()) <= 20.0 + 1e-6
    torch.testing.assert_close(a[:, :, 0], torch.full((3, 3), 10.0))  # the mean sequence
    gauss = a[:, :, :900]
    assert abs(float(gauss.mean()) - 10.0) < 0.2 and float(gauss.std()) < 2.0
    uniform = a[:, :, 900:]
    assert float(uniform.std()) > 8.0  # the uniform share spreads over the box
    assert s.last is not None and s.last["features"].shape == (256,)
    # seeded: the same draws again
    s.seed(3)
    torch.testing.assert_close(s.sample(1000, 3, _context()), a)


def _narrow_policy(mean: float = 0.5) -> SamplerPolicy:
    pol = SamplerPolicy(SamplerConfig(max_acceleration=20.0, uniform_share=0.1))
    with torch.no_grad():  # mean `mean` on every axis, std at the floor
        pol.mean.weight.zero_()
        pol.mean.bias.fill_(math.atanh(mean))
        pol.std.weight.zero_()
        pol.std.bias.fill_(-50.0)
    return pol


def test_policy_samples_caps_the_policys_share_the_rest_uniform():
    pol = _narrow_policy()
    capped = LearnedSampler(pol, seed=3, policy_samples=10)
    a = capped.sample(1000, 3, _context())
    assert a.shape == (3, 3, 1000) and float(a.abs().max()) <= 20.0 + 1e-6
    # 9 Gaussian sequences (the mean first) and 1 uniform of the policy's 10, then uniform
    near = (a - 10.0).abs().amax(dim=(0, 1)) < 5.0  # within 5 std floors (1 m/s^2) of the mean
    assert bool(near[:9].all())
    assert int(near[9:].sum()) == 0  # a uniform sequence lands there with p ~ 4e-6
    assert float(a[:, :, 10:].std()) > 10.0  # uniform over [-20, 20]: std 11.5
    # at N <= the cap it draws exactly what the uncapped sampler draws
    free = LearnedSampler(pol, seed=5)
    capped.seed(5)
    torch.testing.assert_close(capped.sample(10, 3, _context()), free.sample(10, 3, _context()))
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="policy_samples"):
            LearnedSampler(pol, policy_samples=bad)


def test_trained_n_samples_reads_the_sampler_run(tmp_path):
    from vreact.plan.learned_sampler import trained_n_samples

    save_sampler(
        SamplerPolicy(SamplerConfig()), tmp_path, extra={"train_config": {"n_samples": 10}}
    )
    assert trained_n_samples(tmp_path) == 10
    save_sampler(SamplerPolicy(SamplerConfig()), tmp_path / "old")  # no training record
    assert trained_n_samples(tmp_path / "old") is None
    assert trained_n_samples(tmp_path / "missing") is None


def test_missing_features_are_a_clear_error():
    s = LearnedSampler(SamplerPolicy(SamplerConfig()))
    ctx = _context()
    ctx.extras = {}
    with pytest.raises(ValueError, match="features"):
        s.sample(10, 3, ctx)


def test_log_prob_is_the_mixture_density():
    cfg = SamplerConfig(uniform_share=0.2)
    pol = SamplerPolicy(cfg)
    mean, std = torch.zeros(1, 3), torch.full((1, 3), 0.1)
    near, far = torch.zeros(1, 3), torch.full((1, 3), 0.9)
    gauss = torch.distributions.Normal(mean, std).log_prob(near).sum(-1)
    want = torch.log(0.8 * gauss.exp() + 0.2 / 8.0)
    torch.testing.assert_close(pol.log_prob(mean, std, near), want)
    # far from the mean the uniform part dominates: bounded below by log(0.2 / 8)
    assert float(pol.log_prob(mean, std, far)) >= math.log(0.2 / 8.0) - 1e-6


def test_checkpoint_round_trip_and_errors(tmp_path):
    pol = SamplerPolicy(SamplerConfig(horizon=4, forecaster_id="abc"))
    save_sampler(pol, tmp_path)
    back = load_sampler(tmp_path)
    assert back.cfg == pol.cfg
    x, f = torch.randn(2, 18), torch.randn(2, 256)
    for a, b in zip(pol.eval()(x, f), back(x, f), strict=True):
        torch.testing.assert_close(a, b)
    (tmp_path / "sampler.safetensors").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="corrupt"):
        load_sampler(tmp_path)
    with pytest.raises(FileNotFoundError, match="vreact train sampler"):
        load_sampler(tmp_path / "nowhere")


def test_fingerprint_tells_forecasters_apart():
    from vreact.forecast.model import Forecaster, ForecasterConfig

    torch.manual_seed(0)
    a = Forecaster(ForecasterConfig(image_size=16))
    torch.manual_seed(1)
    b = Forecaster(ForecasterConfig(image_size=16))
    assert forecaster_fingerprint(a) == forecaster_fingerprint(a)
    assert forecaster_fingerprint(a) != forecaster_fingerprint(b)


def test_bad_configs_are_refused():
    for kw in ({"horizon": 0}, {"std_floor": 0.0}, {"uniform_share": 1.0}, {"max_acceleration": 0}):
        with pytest.raises(ValueError):
            SamplerConfig(**kw)
