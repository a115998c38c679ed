"""`vreact export --format lerobot` against LeRobot's documented v3.0 layout (lerobot's
``datasets/utils.py``: INFO_PATH, DEFAULT_DATA_PATH, DEFAULT_VIDEO_PATH, DEFAULT_EPISODES_PATH,
DEFAULT_TASKS_PATH; the episode columns of its writer), read back file by file: many
episodes per data and video file, split at the size limits. lerobot itself cannot share this
project's torch; test_lerobot_writer_layout.py compares an export with a dataset its writer
made, and tests/export/lerobot_load_check.py loads one with LeRobotDataset in a separate
venv."""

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
    locs = check_export(exported, shard_frames)
    # lerobot's default limits (100 / 200 MB): every episode in one data and one video file
    assert set(locs) == {((0, 0), (0, 0))}


def test_files_split_at_their_size_limit(recorded, shard_frames, tmp_path, monkeypatch):
    """Limits below one episode's size: each episode opens the next file, and after
    CHUNKS_SIZE files the next chunk (lerobot's update_chunk_file_indices)."""
    from vreact.export import lerobot

    monkeypatch.setattr(lerobot, "CHUNKS_SIZE", 2)
    out = tmp_path / "split"
    argv = ["export", "--format", "lerobot", str(recorded), str(out)]
    assert main(argv + ["--data-file-mb", "0.000001", "--video-file-mb", "0.000001"]) == 0
    locs = check_export(out, shard_frames)
    want = [(0, 0), (0, 1), (1, 0)]
    assert locs == [(w, w) for w in want]
    info = json.loads((out / "meta/info.json").read_text())
    assert info["data_files_size_in_mb"] == 1e-6 and info["chunks_size"] == 2
    # a limit of about two episodes' encoded video: files of two episodes, then one
    sizes = [(out / _video_path(info, e)).stat().st_size for e in _episodes(out)]
    out2 = tmp_path / "two"
    limit = (sizes[0] + sizes[1] + sizes[2] / 2) / 1024**2
    assert main(argv[:-1] + [str(out2), "--video-file-mb", str(limit)]) == 0
    locs = check_export(out2, shard_frames)
    assert [v for _, v in locs] == [(0, 0), (0, 0), (0, 1)]


def _episodes(root):
    return pq.read_table(root / "meta/episodes/chunk-000/file-000.parquet").to_pylist()


def _video_path(info, e):
    return info["video_path"].format(
        video_key="observation.images.ego",
        chunk_index=e["videos/observation.images.ego/chunk_index"],
        file_index=e["videos/observation.images.ego/file_index"],
    )


def test_bad_file_size_refused(recorded, tmp_path, capsys):
    out = tmp_path / "bad"
    argv = ["export", "--format", "lerobot", str(recorded), str(out), "--video-file-mb", "0"]
    assert main(argv) == 2
    assert "--video-file-mb must be a size in MB > 0" in capsys.readouterr().err
    assert not out.exists()


def check_export(exported, shard_frames) -> list[tuple]:
    """Every episode's rows and frames read back from the files its episode row names;
    [(data (chunk, file), video (chunk, file))] per episode."""
    info = json.loads((exported / "meta/info.json").read_text())
    eps = _episodes(exported)
    assert EPISODE_COLUMNS <= set(eps[0])
    assert [e["episode_index"] for e in eps] == list(range(EPISODES))
    tasks = pq.read_table(exported / "meta/tasks.parquet")
    pandas_meta = json.loads(tasks.schema.metadata[b"pandas"])
    assert pandas_meta["index_columns"] == ["__index_level_0__"]  # read with pandas
    task_index = dict(zip(tasks.column("__index_level_0__").to_pylist(),
                          tasks.column("task_index").to_pylist(), strict=True))  # fmt: skip
    start, locs, videos, video_end = 0, [], {}, {}
    files = sorted((exported / "data").rglob("*.parquet"))
    seen_rows = sum(pq.read_metadata(f).num_rows for f in files)
    assert seen_rows == info["total_frames"]  # no row twice, none left out
    for e in eps:
        assert e["dataset_from_index"] == start
        start = e["dataset_to_index"]
        n, loc = e["length"], {"chunk_index": e["data/chunk_index"],
                               "file_index": e["data/file_index"]}  # fmt: skip
        table = pq.read_table(exported / info["data_path"].format(**loc))
        assert {f.name: str(f.type) for f in table.schema} == DATA_COLUMNS
        all_rows = table.to_pydict()
        mine = [i for i, x in enumerate(all_rows["episode_index"]) if x == e["episode_index"]]
        assert mine == list(range(mine[0], mine[0] + n))  # contiguous, in frame order
        rows = {k: v[mine[0] : mine[0] + n] for k, v in all_rows.items()}
        assert rows["frame_index"] == list(range(n))
        assert rows["index"] == list(range(e["dataset_from_index"], e["dataset_to_index"]))
        assert set(rows["task_index"]) == {task_index[e["tasks"][0]]}
        np.testing.assert_allclose(rows["timestamp"], np.arange(n) / 50, atol=1e-6)
        assert rows["next.done"][-1] and not any(rows["next.done"][:-1])
        # the action of row t is the one recorded at decision t of that vreact episode
        np.testing.assert_array_equal(
            np.asarray(rows["action"], np.float32), shard_frames[e["vreact/episode"], "actions"]
        )
        video = exported / _video_path(info, e)
        if video not in videos:
            videos[video] = iio.imread(video)  # imageio-ffmpeg (or pyav where installed)
            assert iio.immeta(video)["fps"] == 50
        t0 = e["videos/observation.images.ego/from_timestamp"]
        t1 = e["videos/observation.images.ego/to_timestamp"]
        # episodes follow each other in their file, frame for frame
        assert t0 == pytest.approx(video_end.get(video, 0.0)) and t1 == pytest.approx(t0 + n / 50)
        video_end[video] = t1
        frames = videos[video][round(t0 * 50) : round(t1 * 50)]
        assert frames.shape == (n, IMAGE, IMAGE, 3)
        # frame t is the latest frame of observation t (recorded frame t + 2), up to H.264
        want = shard_frames[e["vreact/episode"]][2 : 2 + n].astype(np.float64)
        err = np.abs(frames.astype(np.float64) - want).mean(axis=(1, 2, 3))
        shifted = np.abs(frames[1:].astype(np.float64) - want[:-1]).mean(axis=(1, 2, 3))
        # (levels of 255; 32 px yuv420p loses much of the colour: ~3 on average here)
        assert err.mean() < 5.0 and err.max() < 10.0, (err.mean(), err.max())
        assert err.mean() < shifted.mean() / 3  # the alignment, not just a similar frame
        locs.append(((loc["chunk_index"], loc["file_index"]), _video_loc(e)))
    assert start == info["total_frames"]
    for video, frames in videos.items():
        assert len(frames) == round(video_end[video] * 50)  # nothing after the last episode
    assert not (exported / ".episode-videos").exists()
    return locs


def _video_loc(e) -> tuple[int, int]:
    k = "videos/observation.images.ego/"
    return (e[k + "chunk_index"], e[k + "file_index"])
