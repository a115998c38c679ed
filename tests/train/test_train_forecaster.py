"""Forecaster training: it learns, checkpoints, resumes, and refuses to mix runs."""

import json

import pytest

from vreact.data.generate import main as generate
from vreact.forecast.checkpoint import load_forecaster
from vreact.train.forecaster import main as train


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    generate(
        {
            "out": str(out),
            "split": "train",
            "episodes": 6,
            "image_size": 16,
            "workers": 1,
            "progress": False,
            "n_samples": 100,
        }
    )
    return out


def _cfg(data, out, **kw):
    return {
        "data": str(data),
        "out": str(out),
        "image_size": 16,
        "batch_size": 16,
        "val_every": 10,
        "val_batches": 2,
        **kw,
    }


def test_training_reduces_the_loss_and_saves_a_loadable_best(data, tmp_path):
    summary = train(_cfg(data, tmp_path / "run", iterations=60, frame="world"))
    log = [json.loads(x) for x in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in log] == [10, 20, 30, 40, 50, 60]
    assert log[-1]["val_l2_position"] < log[0]["val_l2_position"]
    net = load_forecaster(tmp_path / "run")
    assert net.cfg.image_size == 16
    assert summary["best_val_l2_position"] == min(r["val_l2_position"] for r in log)
    assert (tmp_path / "run" / "tb").is_dir()


def test_resume_continues_where_it_stopped(data, tmp_path):
    run = tmp_path / "run"
    train(_cfg(data, run, iterations=20))
    train(_cfg(data, run, iterations=40))  # resume: 20 more, not 40
    log = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in log] == [10, 20, 30, 40]


def test_same_seed_and_thread_count_give_the_same_weights(data, tmp_path):
    import torch
    from safetensors.torch import load_file

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        a = train(_cfg(data, tmp_path / "a", iterations=10, seed=3))
        b = train(_cfg(data, tmp_path / "b", iterations=10, seed=3))
        train(_cfg(data, tmp_path / "c", iterations=10, seed=4))
    finally:
        torch.set_num_threads(before)
    assert a["torch_threads"] == b["torch_threads"] == 1
    wa, wb, wc = (load_file(tmp_path / r / "last.safetensors") for r in "abc")
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert not all(torch.equal(wa[k], wc[k]) for k in wa)  # the seed matters


def test_resuming_on_another_thread_count_warns(data, tmp_path):
    import torch

    before = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        train(_cfg(data, tmp_path / "run", iterations=10))
        torch.set_num_threads(2)
        with pytest.warns(UserWarning, match="trained on 1 torch threads and resumes on 2"):
            train(_cfg(data, tmp_path / "run", iterations=20))
    finally:
        torch.set_num_threads(before)


def test_cpp_heads_and_config_refusal(data, tmp_path):
    run = tmp_path / "cpp"
    train(_cfg(data, run, iterations=10, heads="position"))
    assert load_forecaster(run).cfg.heads == ("position",)
    with pytest.raises(ValueError, match="different config, differing in heads, lr"):
        train(_cfg(data, run, iterations=10, lr=0.5))


def test_bad_input(tmp_path):
    with pytest.raises(FileNotFoundError, match="vreact generate"):
        train({"data": str(tmp_path / "nope"), "out": str(tmp_path / "r")})
    with pytest.raises(ValueError, match="unknown training options"):
        train({"data": str(tmp_path), "out": str(tmp_path / "r"), "learning_rate": 1})


def test_init_starts_from_the_given_weights(data, tmp_path):
    import torch

    train(_cfg(data, tmp_path / "a", iterations=10))
    train(_cfg(data, tmp_path / "b", iterations=1, val_every=1, lr=1e-12, init=str(tmp_path / "a")))
    a, b = load_forecaster(tmp_path / "a"), load_forecaster(tmp_path / "b")
    for (name, pa), (_, pb) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        if pa.dtype.is_floating_point and "running" not in name:
            torch.testing.assert_close(pa, pb, atol=1e-6, rtol=0)


def test_too_little_data_for_one_batch_is_a_clear_error(data, tmp_path):
    with pytest.raises(ValueError, match="fewer than one batch"):
        train(_cfg(data, tmp_path / "r", iterations=10, batch_size=100000))


def test_several_datasets_train_together(data, tmp_path):
    from vreact.train.forecaster import TrainConfig, _datasets

    both = f"{data},{data}"
    cfg = TrainConfig(data=both, out=str(tmp_path / "r"), val_data=str(data), image_size=16)
    train_set, val_set = _datasets(cfg)
    assert len(train_set) == 2 * len(val_set)  # the two datasets, concatenated
    with pytest.raises(ValueError, match="--val-data"):
        _datasets(TrainConfig(data=both, out=str(tmp_path / "r2"), image_size=16))
    with pytest.raises(FileNotFoundError, match="vreact generate"):
        train({"data": f"{data},{tmp_path / 'nope'}", "out": str(tmp_path / "r3")})
    summary = train(_cfg(both, tmp_path / "r4", val_data=str(data), iterations=10))
    assert summary["iterations"] == 10


def test_ray_forecaster_trains_its_heatmap_on_the_projected_object(data, tmp_path):
    import torch

    from vreact.data.dataset import ThrowWindows
    from vreact.forecast.model import (
        Forecaster,
        ForecasterConfig,
        camera_axes_torch,
        heatmap_target,
        project_to_image,
    )
    from vreact.train.forecaster import ray_losses, ray_targets

    ds = ThrowWindows(data)
    batch = torch.utils.data.default_collate([ds[i] for i in range(len(ds))])
    torch.manual_seed(0)
    net = Forecaster(ForecasterConfig(image_size=16, frame="ray"))
    uv, vis = ray_targets(net, batch)
    cam = batch["drone_pos_true"] + net.camera_offset
    st = batch["drone_state"]
    want_uv, _, want_vis = project_to_image(batch["object_pos"], cam, st[:, 9], st[:, 10])
    assert torch.equal(vis, want_vis) and 0 < int(vis.sum()) < len(vis)
    assert torch.allclose(uv[vis], want_uv[vis])
    target = heatmap_target(uv[vis], 4)  # 16 px frames: a 4 x 4 map
    entropy = float(-(target * target.log()).sum(1).mean())  # the lowest cross-entropy
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    first = None
    for _ in range(40):  # the heatmap can fit one batch: its KL to the target must fall
        terms = ray_losses(net, net(batch["frames"], st), batch)
        first = first if first is not None else float(terms["heatmap"].detach()) - entropy
        opt.zero_grad()
        sum(terms.values()).backward()
        opt.step()
    assert float(terms["heatmap"].detach()) - entropy < 0.5 * first
    behind = cam - 2.0 * camera_axes_torch(st[:, 9], st[:, 10])[:, :, 2]
    nothing = {**batch, "object_pos": behind}  # behind every camera: nothing in view
    none = ray_losses(net, net(batch["frames"], st), nothing)
    assert float(none["heatmap"].detach()) == float(none["position_ray"].detach()) == 0.0
    summary = train(_cfg(data, tmp_path / "ray", iterations=20, frame="ray"))
    assert "val_keypoint_px" in summary and summary["val_keypoint_px"] >= 0
    assert load_forecaster(tmp_path / "ray").cfg.frame == "ray"


def test_the_window_cache_serves_the_batches_the_per_sample_reader_collates(data, tmp_path):
    import numpy as np
    import torch
    from torch.utils.data import ConcatDataset, Subset, default_collate

    from vreact.data.cache import cache_windows
    from vreact.data.dataset import ThrowWindows

    ds = ThrowWindows(data)
    held = Subset(ds, list(range(len(ds) - 1, 0, -3)))  # out of order, as a held-out split
    for d in (ds, held, ConcatDataset([held, ds])):
        cache = cache_windows(d)
        assert len(cache) == len(d)
        idx = np.random.default_rng(0).choice(len(d), 24)
        ref, got = default_collate([d[int(i)] for i in idx]), cache.batch(idx)
        assert set(got) == set(ref)
        for k in ref:
            assert got[k].dtype == ref[k].dtype and torch.equal(got[k], ref[k]), k
    part = cache_windows(ds, range(5))  # only the windows validation reads
    assert len(part) == 5 and part.frames.shape[0] < cache_windows(ds).frames.shape[0]
    assert cache_windows(ds, max_bytes=10) is None  # too big: the caller keeps the reader


def test_cached_and_per_sample_pipelines_train_the_same_weights(data, tmp_path, monkeypatch):
    import torch
    from safetensors.torch import load_file

    from vreact.data import cache

    train(_cfg(data, tmp_path / "cached", iterations=20))
    monkeypatch.setattr(cache, "MAX_BYTES", 0)  # nothing fits: the DataLoader over the shards
    train(_cfg(data, tmp_path / "reader", iterations=20))
    a, b = (load_file(tmp_path / r / "last.safetensors") for r in ("cached", "reader"))
    assert all(torch.equal(a[k], b[k]) for k in a)
    logs = [(tmp_path / r / "log.jsonl").read_text() for r in ("cached", "reader")]
    assert logs[0] == logs[1]
