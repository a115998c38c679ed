"""`vreact export --format robomimic`: robomimic's own SequenceDataset loads it, and every
image is the frame the drone saw when it chose the action beside it."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from exporthelpers import EPISODES, IMAGE, replay_latest_frames

from vreact.cli import main

LOW_DIM = ["drone_pos_dr", "drone_vel_dr", "drone_acc_dr", "camera", "object_pos"]


@pytest.fixture(scope="module")
def exported(recorded, tmp_path_factory):
    out = tmp_path_factory.mktemp("robomimic") / "throws.hdf5"
    assert main(["export", "--format", "robomimic", str(recorded), str(out)]) == 0
    return out


def test_layout_is_robomimics(exported):
    with h5py.File(exported, "r") as f:
        demos = sorted(f["data"].keys(), key=lambda n: int(n.split("_")[1]))
        assert demos == [f"demo_{k}" for k in range(EPISODES)]
        lengths = [int(f[f"data/{d}"].attrs["num_samples"]) for d in demos]
        assert f["data"].attrs["total"] == sum(lengths)
        env_args = json.loads(f["data"].attrs["env_args"])
        assert env_args["env_name"] == "vreact/DroneCatch-v0" and env_args["type"] == 2
        assert env_args["env_kwargs"]["image_size"] == IMAGE
        train = [n.decode() for n in f["mask/train"][()]]
        valid = [n.decode() for n in f["mask/valid"][()]]
        assert sorted(train + valid, key=lambda n: int(n[5:])) == demos and valid
        g = f["data/demo_0"]
        assert g["obs/ego_image"].shape == (lengths[0], IMAGE, IMAGE, 3)
        assert g["obs/ego_image"].dtype == np.uint8
        assert g["next_obs/ego_image"].shape == g["obs/ego_image"].shape
        assert g["actions"].shape == (lengths[0], 5)
        assert g["dones"][-1] == 1 and not g["dones"][:-1].any()


def test_frames_are_aligned_with_their_actions(exported):
    with h5py.File(exported, "r") as f:
        g = f["data/demo_1"]
        attrs = {k: g.attrs[k] for k in ("split", "env_seed")}
        attrs["throw"] = json.loads(g.attrs["throw"])
        actions = g["actions"][()]
        latest = replay_latest_frames(attrs, actions)
        assert len(latest) == len(actions) + 1
        np.testing.assert_array_equal(g["obs/ego_image"][()], np.stack(latest[:-1]))
        np.testing.assert_array_equal(g["next_obs/ego_image"][()], np.stack(latest[1:]))
        # the states are those of the same decision
        cam = g["obs/camera"][()]
        assert not np.array_equal(cam[1:], cam[:-1])  # the random camera moves


def test_robomimic_sequence_dataset_loads_it(exported):
    import robomimic.utils.obs_utils as ObsUtils
    from robomimic.utils.dataset import SequenceDataset

    ObsUtils.initialize_obs_utils_with_obs_specs(
        {"obs": {"low_dim": LOW_DIM, "rgb": ["ego_image"]}}
    )
    ds = SequenceDataset(
        hdf5_path=str(exported),
        obs_keys=("ego_image", *LOW_DIM),
        dataset_keys=("actions", "rewards", "dones"),
        frame_stack=3,
        seq_length=1,
        pad_frame_stack=True,
        pad_seq_length=True,
        get_pad_mask=False,
        goal_mode=None,
        hdf5_cache_mode="low_dim",
        hdf5_use_swmr=True,
        hdf5_normalize_obs=False,
        filter_by_attribute="train",
    )
    with h5py.File(exported, "r") as f:
        train = [n.decode() for n in f["mask/train"][()]]
        n = sum(int(f[f"data/{d}"].attrs["num_samples"]) for d in train)
        first = train[0]
        img = f[f"data/{first}/obs/ego_image"][()]
        act = f[f"data/{first}/actions"][()]
    assert len(ds) == n
    item = ds[5]  # decision 5 of the first train demo, with the 2 before it stacked
    np.testing.assert_array_equal(item["obs"]["ego_image"], img[3:6])  # (stack, H, W, C)
    np.testing.assert_array_equal(item["actions"], act[3:6])  # stacked like the frames
    assert item["obs"]["drone_pos_dr"].shape == (3, 3)
    # robomimic's own image processing (what its models see): CHW floats in [0, 1]
    seen = ObsUtils.process_obs_dict({"ego_image": item["obs"]["ego_image"]})["ego_image"]
    want = img[3:6].transpose(0, 3, 1, 2).astype(np.float32) / 255.0
    np.testing.assert_allclose(seen, want, atol=1e-6)


def test_bad_input_is_a_clear_error(exported, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    empty = str(tmp_path / "empty")
    assert main(["export", "--format", "robomimic", empty, str(tmp_path / "x.hdf5")]) == 2
    assert "no shards" in capsys.readouterr().err
    # an output inside the input is refused before anything is read or written
    assert main(["export", "--format", "robomimic", empty, f"{empty}/x.hdf5"]) == 2
    assert "is inside the input DATA" in capsys.readouterr().err
    assert main(["export", "--format", "robomimic", str(tmp_path), str(exported)]) == 2
    assert "--overwrite" in capsys.readouterr().err
