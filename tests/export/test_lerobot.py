"""`vreact export --format lerobot` against LeRobot's documented v3.0 layout (lerobot's
``datasets/utils.py``: INFO_PATH, DEFAULT_DATA_PATH, DEFAULT_VIDEO_PATH, DEFAULT_EPISODES_PATH,
DEFAULT_TASKS_PATH; the episode columns of its ``dataset_writer.py``). lerobot itself pins
its own torch and Python and is not installed here; tests/export/lerobot_load_check.py loads
the export with LeRobotDataset in a separate venv."""

from __future__ import annotations

import json

import h5py
import imageio.v3 as iio
import numpy as np
import pyarrow.parquet as pq
import pytest
from exporthelpers import EPISODES, IMAGE

from vreact.cli import main
from vreact.data import shards

EPISODE_COLUMNS = {
    "episode_index", "tasks", "length", "data/chunk_index", "data/file_index",
    "dataset_from_index", "dataset_to_index",
    "videos/observation.images.ego/chunk_index", "videos/observation.images.ego/file_index",
    "videos/observation.images.ego/from_timestamp", "videos/observation.images.ego/to_timestamp",
    "meta/episodes/chunk_index", "meta/episodes/file_index",
}  # fmt: skip
DATA_COLUMNS = {
    "observation.state": "fixed_size_list<element: float>[11]",
    "observation.environment_state": "fixed_size_list<element: float>[6]",
    "action": "fixed_size_list<element: float>[5]",
    "next.reward": "float",
    "next.done": "bool",
    "timestamp": "float",
    "frame_index": "int64",
    "episode_index": "int64",
    "index": "int64",
    "task_index": "int64",
}


@pytest.fixture(scope="module")
def exported(recorded, tmp_path_factory):
    out = tmp_path_factory.mktemp("lerobot") / "throws"
    assert main(["export", "--format", "lerobot", str(recorded), str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def shard_frames(recorded):
    """{vreact episode: (T + 3, H, W, 3) every recorded frame, channels-last}."""
    out = {}
    with h5py.File(shards.shard_paths(recorded)[0], "r") as f:
        for g in f["data"].values():
            out[int(g.attrs["episode"])] = g["obs/frames"][()].transpose(0, 2, 3, 1)
            out[int(g.attrs["episode"]), "actions"] = g["actions"][()]
    return out


def test_info_json(exported):
    info = json.loads((exported / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 50
    assert info["total_episodes"] == EPISODES
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    assert info["video_path"] == (
        "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
    )
    feats = info["features"]
    assert set(feats) == set(DATA_COLUMNS) | {"observation.images.ego"}
    ego = feats["observation.images.ego"]
    assert ego["dtype"] == "video" and ego["shape"] == [IMAGE, IMAGE, 3]
    assert ego["info"]["video.fps"] == 50
    assert feats["action"]["shape"] == [5] and len(feats["action"]["names"]) == 5
    assert info["splits"]["train"] == f"0:{EPISODES - 1}"
    assert info["splits"]["valid"] == f"{EPISODES - 1}:{EPISODES}"
    stats = json.loads((exported / "meta/stats.json").read_text())
    assert set(stats) == set(feats)
    assert stats["next.done"]["count"] == [info["total_frames"]]
    assert np.asarray(stats["observation.images.ego"]["mean"]).shape == (3, 1, 1)


def test_episodes_data_and_videos(exported, shard_frames):
    info = json.loads((exported / "meta/info.json").read_text())
    eps = pq.read_table(exported / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert EPISODE_COLUMNS <= set(eps[0])
    assert [e["episode_index"] for e in eps] == list(range(EPISODES))
    tasks = pq.read_table(exported / "meta/tasks.parquet")
    pandas_meta = json.loads(tasks.schema.metadata[b"pandas"])
    assert pandas_meta["index_columns"] == ["task"]  # lerobot reads it with pandas
    task_index = dict(zip(tasks.column("task").to_pylist(),
                          tasks.column("task_index").to_pylist(), strict=True))  # fmt: skip
    start = 0
    for e in eps:
        assert e["dataset_from_index"] == start
        start = e["dataset_to_index"]
        n, loc = e["length"], {"chunk_index": e["data/chunk_index"],
                               "file_index": e["data/file_index"]}  # fmt: skip
        table = pq.read_table(exported / info["data_path"].format(**loc))
        assert {f.name: str(f.type) for f in table.schema} == DATA_COLUMNS
        rows = table.to_pydict()
        assert rows["frame_index"] == list(range(n))
        assert rows["index"] == list(range(e["dataset_from_index"], e["dataset_to_index"]))
        assert set(rows["episode_index"]) == {e["episode_index"]}
        assert set(rows["task_index"]) == {task_index[e["tasks"][0]]}
        np.testing.assert_allclose(rows["timestamp"], np.arange(n) / 50, atol=1e-6)
        assert rows["next.done"][-1] and not any(rows["next.done"][:-1])
        # the action of row t is the one recorded at decision t of that vreact episode
        np.testing.assert_array_equal(
            np.asarray(rows["action"], np.float32), shard_frames[e["vreact/episode"], "actions"]
        )
        video = exported / info["video_path"].format(
            video_key="observation.images.ego",
            chunk_index=e["videos/observation.images.ego/chunk_index"],
            file_index=e["videos/observation.images.ego/file_index"],
        )
        frames = iio.imread(video)  # imageio-ffmpeg (or pyav where installed)
        assert frames.shape == (n, IMAGE, IMAGE, 3)
        assert iio.immeta(video)["fps"] == 50
        assert e["videos/observation.images.ego/to_timestamp"] == pytest.approx(n / 50)
        # frame t is the latest frame of observation t (recorded frame t + 2), up to H.264
        want = shard_frames[e["vreact/episode"]][2 : 2 + n].astype(np.float64)
        err = np.abs(frames.astype(np.float64) - want).mean(axis=(1, 2, 3))
        shifted = np.abs(frames[1:].astype(np.float64) - want[:-1]).mean(axis=(1, 2, 3))
        # (levels of 255; 32 px yuv420p loses much of the colour: ~3 on average here)
        assert err.mean() < 5.0 and err.max() < 10.0, (err.mean(), err.max())
        assert err.mean() < shifted.mean() / 3  # the alignment, not just a similar frame
    assert start == info["total_frames"]
