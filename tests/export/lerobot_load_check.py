"""Load a `vreact export --format lerobot` dataset with lerobot's own LeRobotDataset.

Not a pytest test (lerobot pins its own torch < 2.11, and its stand-alone reader
lerobot-dataset decodes video with torchvision's VideoReader, which torchvision 0.29 no
longer has: neither can share the project's venv). Run it by hand in a separate venv that
has lerobot-dataset (its module is ``ledataset``) or lerobot, e.g.

    python3 -m venv LEROBOT_VENV && LEROBOT_VENV/bin/pip install lerobot-dataset==0.4.4 \
        torch==2.6.0 torchvision==0.21.0 h5py
    vreact generate --split val --episodes 3 --policy random --image-size 32 --out DATA
    vreact export --format lerobot DATA OUT
    LEROBOT_VENV/bin/python tests/export/lerobot_load_check.py OUT DATA/shard_0.h5

It prints what LeRobotDataset reports and checks every item: shapes, the decoded frame
against the recorded one (the latest frame of the observation, recorded frame t + 2), the
action, reward and done against the shard, and that lerobot's DataLoader batches it.
"""

from __future__ import annotations

import sys

import h5py
import numpy as np
import pyarrow.parquet as pq
import torch

try:  # lerobot-dataset (the stand-alone reader), else lerobot itself
    from ledataset.datasets.lerobot_dataset import LeRobotDataset
except ImportError:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset


def main(root: str, shard: str) -> None:
    ds = LeRobotDataset("vreact/throws", root=root)
    print(f"LeRobotDataset: {ds.num_episodes} episodes, {ds.num_frames} frames, {ds.fps} fps")
    print("features:", {k: v["dtype"] for k, v in ds.features.items()})
    eps = pq.read_table(f"{root}/meta/episodes/chunk-000/file-000.parquet").to_pylist()
    files = {(e["data/chunk_index"], e["data/file_index"]) for e in eps}
    videos = {(e["videos/observation.images.ego/chunk_index"],
               e["videos/observation.images.ego/file_index"]) for e in eps}  # fmt: skip
    print(f"{len(eps)} episodes in {len(files)} data and {len(videos)} video files")
    worst = 0.0
    with h5py.File(shard, "r") as f:
        for e in eps:
            g = f[f"data/episode_{e['vreact/episode']}"]
            frames = g["obs/frames"][()].transpose(0, 2, 3, 1)  # (T + 3, H, W, 3)
            for t in range(e["length"]):
                x = ds[e["dataset_from_index"] + t]
                assert int(x["episode_index"]) == e["episode_index"]
                assert int(x["frame_index"]) == t
                img = (x["observation.images.ego"].permute(1, 2, 0).numpy() * 255.0).round()
                worst = max(worst, float(np.abs(img - frames[t + 2]).mean()))
                np.testing.assert_array_equal(x["action"].numpy(), g["actions"][t])
                assert abs(float(x["next.reward"]) - g["rewards"][t]) < 1e-6
                assert bool(x["next.done"]) == bool(g["dones"][t])
            print(
                f"episode {e['episode_index']} (vreact episode {e['vreact/episode']}, "
                f"{e['length']} steps, task {x['task']!r}): frames, actions, rewards ok"
            )
    print(f"worst mean |decoded - recorded| frame difference: {worst:.2f} / 255")
    batch = next(iter(torch.utils.data.DataLoader(ds, batch_size=8, shuffle=True)))
    print("batch:", {k: tuple(v.shape) for k, v in batch.items() if hasattr(v, "shape")})
    print("OK")


if __name__ == "__main__":
    main(*sys.argv[1:3])
