"""batch_invariant: one arithmetic at every batch size. A row's outputs are the same bits
alone, in any batch and at any position of it; the arithmetic is not torch's own one-row
call's (that is batch_exact's job); the episodes of an agent in this form (the default) are
the same at B = 1 and in lockstep, and a record made before the option replays with torch's
own arithmetic."""

from __future__ import annotations

import json

import pytest
import torch

from vreact.agents import DEFAULT_RUNS, default_config
from vreact.agents.options import forward_of
from vreact.agents.registry import from_record, normalized_record
from vreact.agents.zoo.learned import forecaster_net
from vreact.config import EnvConfig
from vreact.eval.batch import BatchRunner
from vreact.eval.evaluate import EpisodeRunner, make_tasks
from vreact.forecast.batch_invariant import (
    MIN_OUT,
    MIN_ROWS,
    ROW_PAD,
    batch_invariant,
    linear_padded,
    row_padded,
)
from vreact.forecast.checkpoint import load_forecaster
from vreact.forecast.inference import inference_form
from vreact.jobs import one_torch_thread


@pytest.fixture(scope="module")
def forecaster():
    return inference_form(load_forecaster(DEFAULT_RUNS["forecaster"], device="cpu"))


def _inputs(b: int, seed: int):
    g = torch.Generator().manual_seed(seed)
    frames = (torch.rand(b, 9, 64, 64, generator=g) * 255).to(torch.uint8)
    return frames, torch.randn(b, 11, generator=g)


def _differing_rows(full: dict, singles: list[dict]) -> dict:
    return {
        k: sum(not torch.equal(full[k][i], s[k][0]) for i, s in enumerate(singles)) for k in full
    }


@pytest.mark.parametrize("b", [2, 3, 7, 16, 33])
def test_rows_are_the_same_bits_alone_and_in_a_batch(forecaster, b):
    frames, state = _inputs(b, b)
    net = batch_invariant(forecaster)
    with torch.inference_mode(), one_torch_thread():
        full = net(frames, state)
        singles = [net(frames[i : i + 1], state[i : i + 1]) for i in range(b)]
    assert set(full) == set(singles[0])
    assert all(v == 0 for v in _differing_rows(full, singles).values()), _differing_rows(
        full, singles
    )


def test_a_row_keeps_its_bits_at_another_position_among_other_rows(forecaster):
    frames, state = _inputs(12, 5)
    net = batch_invariant(forecaster)
    order = torch.tensor([7, 3, 11, 0, 5, 9, 1, 10, 2, 8, 4, 6])
    with torch.inference_mode(), one_torch_thread():
        a = net(frames, state)
        b = net(frames[order], state[order])
        c = net(frames[:5], state[:5])  # another batch size, other neighbours
    for k in a:
        assert torch.equal(a[k][order], b[k]), k
        assert torch.equal(a[k][:5], c[k]), k


def test_its_arithmetic_differs_from_torch_one_row_calls_only_in_the_last_bits(forecaster):
    frames, state = _inputs(4, 0)
    net = batch_invariant(forecaster)
    with torch.inference_mode(), one_torch_thread():
        mine = [net(frames[i : i + 1], state[i : i + 1]) for i in range(4)]
        torch_own = [forecaster(frames[i : i + 1], state[i : i + 1]) for i in range(4)]
    diffs = [
        (m[k] - t[k]).abs().max().item() for m, t in zip(mine, torch_own, strict=True) for k in m
    ]
    assert max(diffs) < 1e-3  # the same network
    assert max(diffs) > 0  # but not torch's one-row arithmetic: why records name the form


def test_it_shares_the_parameters_and_reads_as_the_network(forecaster):
    net = batch_invariant(forecaster)
    assert net.cfg is forecaster.cfg
    assert net.weights_fingerprint == forecaster.weights_fingerprint
    assert all(p is q for p, q in zip(net.parameters(), forecaster.parameters(), strict=True))


def test_padded_linear_and_row_functions_give_what_the_plain_calls_give_to_rounding():
    g = torch.Generator().manual_seed(0)
    for out in (1, MIN_OUT - 1, 64):
        layer = torch.nn.Linear(37, out)
        for n in (1, MIN_ROWS - 1, 9):
            x = torch.randn(n, 37, generator=g)
            y = linear_padded(layer, x)
            assert y.shape == (n, out)
            torch.testing.assert_close(y, layer(x))
    x = torch.randn(5, 3, 7, generator=g)
    y = row_padded(torch.tanh, x)
    assert y.shape == x.shape and (3 * 7) % ROW_PAD != 0
    torch.testing.assert_close(y, torch.tanh(x))


ENV = EnvConfig(split="val")


@pytest.mark.parametrize(("agent", "n"), [("ours-full", 1000), ("ours-long", 100)])
def test_an_agent_in_the_invariant_form_plays_the_same_episodes_at_b1_and_in_lockstep(agent, n):
    cfg = default_config(agent, n_samples=n, seed=0)
    assert cfg.forward == "invariant" and cfg.record()["forward"] == "invariant"  # the default
    tasks = make_tasks(0, 3, 1, ENV)
    alone = EpisodeRunner(agent, cfg, ENV)
    batched = BatchRunner(agent, cfg, ENV, 2)
    try:
        with one_torch_thread():
            one = {r["episode"]: r for r in map(alone.run, tasks)}
            lock = {r["episode"]: r for r in batched.run(tasks)}
    finally:
        alone.close()
        batched.close()
    assert one == lock


def test_a_record_made_before_the_option_reads_back_as_torch_own_arithmetic():
    recorded = default_config("ours-full", seed=0).record()
    del recorded["forward"]  # as every record made before the option
    cfg = from_record("ours-full", recorded)
    assert cfg.forward is None and forward_of(cfg) == "exact"
    assert normalized_record("ours-full", recorded) == recorded  # it resumes and replays as was
    net, _ = forecaster_net("ours-full", cfg)
    assert not getattr(net, "batch_invariant", False)
    net, _ = forecaster_net("ours-full", default_config("ours-full"))
    assert net.batch_invariant


def test_exact_is_recorded_as_the_records_before_the_option_so_they_resume():
    cfg = default_config("ours-full", forward="exact")
    assert cfg.forward is None and "forward" not in cfg.record()
    assert default_config("ours-long", forward="exact").forward is None


def test_recordings_keep_torch_own_arithmetic_and_record_no_forward(tmp_path):
    from vreact.data.generate import main as generate

    out = tmp_path / "ds"
    generate({"split": "val", "episodes": 1, "image_size": 16, "out": str(out), "progress": False})
    saved = json.loads((out / "config.json").read_text())
    assert "forward" not in saved["agent_config"]


def test_an_unknown_forward_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="invariant, exact"):
        default_config("ours-full", forward="fast")
