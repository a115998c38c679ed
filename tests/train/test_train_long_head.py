"""The long head (ours-long's learned rollout correction): fit, determinism, checkpoint
safety, the recorder's targets and resume, the agent and planner that use it."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from vreact.errors import UsageError
from vreact.forecast.long_head import (
    CONFIG,
    WEIGHTS,
    LongHead,
    LongHeadConfig,
    load_long_head,
    save_long_head,
)
from vreact.train.long_head import DEFAULTS, fit, load_chunks

H, D = 6, 8


def synthetic(n: int, seed: int) -> dict:
    """Residuals the head can learn: a drag-like offset growing with k, set by input 0."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, D)).astype(np.float32)
    k = np.arange(1, H + 1, dtype=np.float32)
    res = np.zeros((n, H, 3), dtype=np.float32)
    res[..., 0] = 0.05 * k[None] * x[:, :1]
    res[..., 2] = -0.02 * k[None] ** 1.5
    res += rng.normal(0, 0.01, res.shape).astype(np.float32)
    mask = np.ones((n, H), dtype=bool)
    mask[: n // 4, H // 2 :] = False
    return {"x": x, "residual": res, "mask": mask, "episode": np.arange(n)}


def cfg(**kw) -> dict:
    c = {**DEFAULTS, "horizon": H, "hidden": 32, "iterations": 300, "batch_size": 64}
    return {**c, "val_every": 100, "lr": 3e-3, "progress": False, **kw}


def test_fit_learns_the_residual_and_the_same_seed_gives_the_same_weights(tmp_path):
    train, val = synthetic(512, 0), synthetic(128, 1)
    s1 = fit(cfg(), train, val, tmp_path / "a")
    assert s1["val_position_l2"] < 0.3 * s1["val_ballistic_l2"]
    fit(cfg(), train, val, tmp_path / "b")
    fit(cfg(seed=1), train, val, tmp_path / "c")
    a, b, c = (torch.load(tmp_path / d / "state.pt", weights_only=True) for d in "abc")
    for k, v in a["best_state"].items():
        assert torch.equal(v, b["best_state"][k]), k
    assert any(not torch.equal(v, c["best_state"][k]) for k, v in a["best_state"].items())


def test_a_killed_fit_resumes_to_the_same_weights(tmp_path):
    train, val = synthetic(256, 0), synthetic(64, 1)
    fit(cfg(), train, val, tmp_path / "full")
    st = torch.load(tmp_path / "full" / "state.pt", weights_only=True)
    part = tmp_path / "part"
    import vreact.train.long_head as lh

    calls = {"n": 0}
    real = lh.write_state

    def write_then_die(path, state):  # killed right after its commit at iteration 200
        real(path, state)
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt

    lh.write_state = write_then_die
    try:
        with pytest.raises(KeyboardInterrupt):
            fit(cfg(), train, val, part)
    finally:
        lh.write_state = real
    assert torch.load(part / "state.pt", weights_only=True)["step"] == 200
    fit(cfg(), train, val, part)
    again = torch.load(part / "state.pt", weights_only=True)
    for k, v in st["best_state"].items():
        assert torch.equal(v, again["best_state"][k]), k


def test_an_untrained_head_is_the_ballistic_rollout_and_checkpoints_are_checked(tmp_path):
    model = LongHead(LongHeadConfig(horizon=H, hidden=16, inputs=D))
    res, sigma = model(torch.randn(5, D))
    assert res.shape == (5, H, 3) and torch.all(res == 0) and torch.all(sigma > 0)
    with torch.no_grad():
        model.net[-1].bias[:3] = 1.0
    save_long_head(model, tmp_path, {"note": "x"})
    meta = json.loads((tmp_path / CONFIG).read_text())
    assert WEIGHTS in meta["weights_sha256"]
    back = load_long_head(tmp_path)
    x = torch.randn(3, D)
    torch.testing.assert_close(back(x)[0], model(x)[0])
    raw = bytearray((tmp_path / WEIGHTS).read_bytes())
    raw[-1] ^= 0xFF
    (tmp_path / WEIGHTS).write_bytes(bytes(raw))
    with pytest.raises(UsageError, match="sha256|corrupt"):
        load_long_head(tmp_path)
    with pytest.raises(UsageError, match="--long-head none"):
        load_long_head(tmp_path / "missing")


def test_damaged_recordings_are_named(tmp_path):
    bad = tmp_path / "train_0000.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(UsageError, match="train_0000.npz"):
        load_chunks([bad])


def test_recordings_throw_only_the_categories_asked_for(tmp_path):
    from vreact.eval.evaluate import episode_throw
    from vreact.task.splits import UNSEEN_CATEGORIES
    from vreact.train.long_head import main, record

    run = {**DEFAULTS, "categories": "unseen", "chunk": 3, "progress": False}
    (path,) = record(run, tmp_path / "unseen", "val", 3)
    rec = np.load(path)
    got, episode = rec["category"], rec["episode"]
    assert len(got) > 3 and set(got) <= set(UNSEEN_CATEGORIES)
    # the same throws as `vreact evaluate --categories unseen` draws for the same seed
    want = [episode_throw(0, i, "val", "unseen")["category"] for i in range(3)]
    assert [str(got[list(episode).index(i)]) for i in range(3)] == want
    with pytest.raises(UsageError, match="--categories 'plate'"):
        main({"out": str(tmp_path / "bad"), "categories": "plate"})
    assert not (tmp_path / "bad").exists()  # refused before anything was written


def test_one_set_of_categories_is_one_run_however_it_is_spelled(tmp_path):
    from vreact.task.splits import UNSEEN_CATEGORIES
    from vreact.train.long_head import main

    def saved(cats) -> object:
        out = tmp_path / str(abs(hash(str(cats))))
        with pytest.raises(FileNotFoundError):  # stops at the missing forecaster after
            main({"out": str(out), "categories": cats, "forecaster": str(tmp_path / "no")})
        return json.loads((out / "train_config.json").read_text())["categories"]

    assert saved("unseen") == saved(",".join(reversed(UNSEEN_CATEGORIES))) == "unseen"
    assert saved("all") is None
    assert saved("mug,apple") == "apple,mug"
