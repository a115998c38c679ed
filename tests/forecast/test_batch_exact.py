"""batch_exact: a batched forward of the shipped networks equals, row by row and bit for bit,
one-row forwards (what lockstep evaluation's independence from the batch size rests on)."""

from __future__ import annotations

import pytest
import torch

from vreact.agents import DEFAULT_RUNS
from vreact.forecast.batch_exact import batch_exact
from vreact.forecast.checkpoint import load_forecaster
from vreact.forecast.inference import inference_form
from vreact.jobs import one_torch_thread
from vreact.plan.learned_sampler import load_sampler


@pytest.fixture(scope="module", params=["training", "inference"])
def forecaster(request):
    """The shipped forecaster as trained and in the inference form the agents run."""
    net = load_forecaster(DEFAULT_RUNS["forecaster"], device="cpu")
    return net if request.param == "training" else inference_form(net)


def _rows_equal(full, singles) -> dict:
    """Per output key, how many rows differ from the one-row forwards."""
    if isinstance(full, dict):
        return {
            k: sum(not torch.equal(full[k][i], s[k][0]) for i, s in enumerate(singles))
            for k in full
        }
    return {
        j: sum(not torch.equal(full[j][i], s[j][0]) for i, s in enumerate(singles))
        for j in range(len(full))
    }


@pytest.mark.parametrize("b", [2, 7, 16, 33])
def test_batched_forecaster_rows_equal_one_row_forwards(forecaster, b):
    g = torch.Generator().manual_seed(b)
    frames = (torch.rand(b, 9, 64, 64, generator=g) * 255).to(torch.uint8)
    state = torch.randn(b, 11, generator=g)
    view = batch_exact(forecaster)
    with torch.no_grad(), one_torch_thread():  # as in an evaluation worker
        full = view(frames, state)
        singles = [forecaster(frames[i : i + 1], state[i : i + 1]) for i in range(b)]
        plain = forecaster(frames, state)  # what the view exists for: this one differs
    assert set(full) == set(singles[0])
    assert all(v == 0 for v in _rows_equal(full, singles).values()), _rows_equal(full, singles)
    assert any(v > 0 for v in _rows_equal(plain, singles).values())


@pytest.mark.parametrize("b", [2, 16, 40])
def test_batched_sampler_policy_rows_equal_one_row_forwards(b):
    policy = load_sampler(DEFAULT_RUNS["sampler"])
    g = torch.Generator().manual_seed(b)
    inputs, feats = torch.randn(b, 15, generator=g), torch.rand(b, 256, generator=g)
    with torch.no_grad(), one_torch_thread():
        full = batch_exact(policy)(inputs, feats)
        singles = [policy(inputs[i : i + 1], feats[i : i + 1]) for i in range(b)]
    assert all(v == 0 for v in _rows_equal(full, singles).values())


def test_the_view_shares_the_parameters_of_the_network():
    policy = load_sampler(DEFAULT_RUNS["sampler"])
    view = batch_exact(policy)
    x, f = torch.randn(3, 15), torch.rand(3, 256)
    with torch.no_grad():
        before = view(x, f)[2].clone()
        policy.value.bias.add_(1.0)  # a training update of the original
        after = view(x, f)[2]
    assert torch.allclose(after, before + 1.0)
    assert sum(p.numel() for p in view.parameters()) == sum(p.numel() for p in policy.parameters())


def test_the_inference_form_folds_batch_norms_and_keeps_the_fingerprint():
    from torch import nn

    from vreact.plan.learned_sampler import forecaster_fingerprint

    net = load_forecaster(DEFAULT_RUNS["forecaster"], device="cpu")
    inf = inference_form(net)
    assert not any(isinstance(m, nn.BatchNorm2d) for m in inf.modules())
    assert sum(isinstance(m, nn.BatchNorm2d) for m in net.modules()) == 6  # left as it was
    assert forecaster_fingerprint(inf) == forecaster_fingerprint(net)
    g = torch.Generator().manual_seed(0)
    frames = (torch.rand(4, 9, 64, 64, generator=g) * 255).to(torch.uint8)
    state = torch.randn(4, 11, generator=g)
    with torch.no_grad():
        a, b = net(frames, state), inf(frames, state)
    for k in a:  # the same function, up to float rounding
        assert torch.allclose(a[k], b[k], rtol=1e-4, atol=1e-4), k
