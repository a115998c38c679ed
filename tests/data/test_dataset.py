"""ThrowWindows: one sample per action of every episode, shapes and dtypes, targets equal to
the recorded steps, lazy files that work in DataLoader workers."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
import torch
from datahelpers import EPISODES

from vreact.data import shards
from vreact.data.dataset import ThrowWindows


@pytest.fixture(scope="module")
def recorded(reference):
    with h5py.File(reference / "shard_0.h5", "r") as f:
        return {int(g.attrs["episode"]): shards.read_episode(g) for g in f["data"].values()}


def test_one_window_per_action_with_the_right_shapes(reference, recorded):
    ds = ThrowWindows(reference)
    assert ds.num_episodes == EPISODES
    assert len(ds) == sum(len(r["actions"]) for r in recorded.values())
    x = ds[0]
    assert x["frames"].shape == (9, 16, 16) and x["frames"].dtype == torch.uint8
    assert x["drone_state"].shape == (11,) and x["drone_state"].dtype == torch.float32
    for k in ("object_pos", "object_vel", "object_acc"):
        assert x[k].shape == (3,) and x[k].dtype == torch.float32
    assert "future_pos" not in x
    with pytest.raises(IndexError):
        ds[len(ds)]


def test_targets_match_the_recorded_steps(reference, recorded):
    ds = ThrowWindows(reference, horizon=3)
    seen = set()
    for i in range(len(ds)):
        x = ds[i]
        _, k, t = ds.locate(i)
        assert (int(x["episode"]), int(x["t"])) == (k, t)
        seen.add((k, t))
        r = recorded[k]
        np.testing.assert_array_equal(
            x["frames"].numpy(), r["obs/frames"][t : t + 3].reshape(9, 16, 16)
        )
        want = np.concatenate(
            [
                r["obs/drone_pos_dr"][t],
                r["obs/drone_vel_dr"][t],
                r["obs/drone_acc_dr"][t],
                r["obs/camera"][t],
            ]
        ).astype(np.float32)
        np.testing.assert_array_equal(x["drone_state"].numpy(), want)
        np.testing.assert_array_equal(x["object_pos"].numpy(), r["obs/object_pos"][t].astype("f4"))
        np.testing.assert_array_equal(x["object_vel"].numpy(), r["obs/object_vel"][t].astype("f4"))
        np.testing.assert_array_equal(x["object_acc"].numpy(), r["obs/object_acc"][t].astype("f4"))
        np.testing.assert_array_equal(
            x["drone_pos_true"].numpy(), r["obs/drone_pos"][t].astype("f4")
        )
        n_obs = len(r["obs/object_pos"])
        for h in range(3):
            j = t + 1 + h
            assert bool(x["future_mask"][h]) == (j < n_obs)
            np.testing.assert_array_equal(
                x["future_pos"][h].numpy(), r["obs/object_pos"][min(j, n_obs - 1)].astype("f4")
            )
    assert seen == {(k, t) for k, r in recorded.items() for t in range(len(r["actions"]))}
    ds.close()


def test_filters_and_dataloader_workers(reference):
    some = ThrowWindows(reference, episodes=[0, 2])
    assert {some.locate(i)[1] for i in range(len(some))} == {0, 2}
    ds = ThrowWindows(reference)
    cat0 = ds.records[0]["category"]
    only = ThrowWindows(reference, categories=[cat0])
    assert {r["category"] for r in only.records} == {cat0}
    loader = torch.utils.data.DataLoader(ds, batch_size=8, shuffle=True, num_workers=2)
    n = 0
    for batch in loader:
        assert batch["frames"].shape[1:] == (9, 16, 16)
        assert batch["drone_state"].dtype == torch.float32
        n += len(batch["frames"])
    assert n == len(ds)


def test_bad_arguments(reference, tmp_path):
    with pytest.raises(FileNotFoundError, match="no shards"):
        ThrowWindows(tmp_path)
    with pytest.raises(ValueError, match="horizon"):
        ThrowWindows(reference, horizon=-1)
