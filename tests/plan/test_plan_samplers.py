"""Action samplers: layout (H, 3, N), ranges, levels, seeding."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from vreact.plan.samplers import (
    N_LEVELS,
    DiscreteSampler,
    PlanContext,
    UniformSampler,
    make_sampler,
)

AMAX = 25.0
H, N = 4, 5000


def _ctx(h: int = H) -> PlanContext:
    return PlanContext(torch.zeros(3), torch.zeros(3), torch.zeros(h, 3))


def _draw(sampler, n=N, h=H) -> np.ndarray:
    # clone: a sampler may hand out a reused buffer
    return sampler.sample(n, h, _ctx(h)).clone().cpu().numpy()


@pytest.mark.parametrize("amax", [AMAX, 10.0])
def test_uniform_shape_range_and_spread(amax):
    a = _draw(make_sampler("uniform", amax, seed=1))
    assert a.shape == (H, 3, N)
    assert a.min() >= -amax and a.max() <= amax
    assert abs(a.mean()) < 0.02 * amax
    # every (step, axis) covers the box and has the uniform's std a / sqrt(3)
    assert (a.min(axis=2) < -0.98 * amax).all() and (a.max(axis=2) > 0.98 * amax).all()
    np.testing.assert_allclose(a.std(axis=2), amax / np.sqrt(3), rtol=0.05)


def test_uniform_samples_are_independent_across_axes_and_steps():
    a = _draw(make_sampler("uniform", AMAX, seed=2)).reshape(H * 3, N)
    corr = np.corrcoef(a)
    off = corr[~np.eye(H * 3, dtype=bool)]
    assert np.abs(off).max() < 0.1


def test_discrete_takes_only_the_21_levels():
    levels = np.linspace(-AMAX, AMAX, 21)
    assert N_LEVELS == 21
    a = _draw(make_sampler("discrete", AMAX, seed=0))
    dist = np.abs(a.reshape(-1, 1) - levels[None, :]).min(axis=1)
    assert dist.max() < 1e-5
    # all levels occur, about equally often
    counts = np.bincount(np.abs(a.reshape(-1, 1) - levels).argmin(axis=1), minlength=21)
    assert (counts > 0).all()
    assert counts.max() < 1.3 * counts.min()


def test_discrete_layout_is_h_3_n():
    a = make_sampler("discrete", AMAX, seed=0).sample(7, 3, _ctx(3))
    assert tuple(a.shape) == (3, 3, 7)


@pytest.mark.parametrize("name", ["uniform", "discrete"])
def test_seeding_reproducible(name):
    a = _draw(make_sampler(name, AMAX, seed=5))
    b = _draw(make_sampler(name, AMAX, seed=5))
    c = _draw(make_sampler(name, AMAX, seed=6))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # reseeding restarts the stream; successive draws differ
    s = make_sampler(name, AMAX, seed=0)
    first, second = _draw(s), _draw(s)
    assert not np.array_equal(first, second)
    s.seed(5)
    np.testing.assert_array_equal(_draw(s), a)


def test_seed_accepts_any_python_int():
    s = make_sampler("uniform", AMAX)
    s.seed(2**64 + 3)
    x = _draw(s)
    s.seed(-1)
    assert np.isfinite(_draw(s)).all() and np.isfinite(x).all()


def test_make_sampler_types_and_unknown_name():
    assert isinstance(make_sampler("uniform", AMAX), UniformSampler)
    d = make_sampler("discrete", 12.5)
    assert isinstance(d, DiscreteSampler)
    assert d.max_acceleration == 12.5
    with pytest.raises(ValueError, match="gaussian") as e:
        make_sampler("gaussian", AMAX)
    assert "uniform" in str(e.value) and "discrete" in str(e.value)
