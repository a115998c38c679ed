"""Our LeRobot export against a dataset written by LeRobot's own writer (lerobot-dataset
0.4.4's LeRobotDataset.create / add_frame / save_episode / finalize, with our features;
tests/export/data/lerobot_writer/, made by tools/lerobot_fixture.py). lerobot cannot be
installed beside this project's torch, so its files stand in for it: every file the writer
makes, its columns, Arrow types and metadata, info.json's keys and types, the stats' keys
and shapes, and the packing of episodes into one data file and one video file."""

from __future__ import annotations

import json
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pyarrow.parquet as pq
import pytest

from vreact.cli import main

WRITER = Path(__file__).parent / "data" / "lerobot_writer"
EPISODES_FILE = "meta/episodes/chunk-000/file-000.parquet"
DATA_FILE = "data/chunk-000/file-000.parquet"
VIDEO_FILE = "videos/observation.images.ego/chunk-000/file-000.mp4"


@pytest.fixture(scope="module")
def ours(recorded, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lerobot-layout") / "throws"
    assert main(["export", "--format", "lerobot", str(recorded), str(out)]) == 0
    return out


def _files(root: Path) -> set[str]:
    skip = {"WRITER.json", "meta/vreact.json"}  # the fixture's provenance; our env id
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()} - skip


def _types(path: Path) -> dict[str, str]:
    return {f.name: str(f.type) for f in pq.read_schema(path)}


def test_the_same_files(ours):
    assert _files(ours) == _files(WRITER)
    assert json.loads((WRITER / "WRITER.json").read_text())["version"] == "0.4.4"


def test_info_json(ours):
    mine = json.loads((ours / "meta/info.json").read_text())
    theirs = json.loads((WRITER / "meta/info.json").read_text())
    assert list(mine) == list(theirs)
    for k, v in theirs.items():
        assert type(mine[k]) is type(v), k
    for k in ("codebase_version", "chunks_size", "data_files_size_in_mb", "fps"):
        assert mine[k] == theirs[k], k
    for k in ("video_files_size_in_mb", "data_path", "video_path", "robot_type"):
        assert mine[k] == theirs[k], k
    assert mine["features"] == theirs["features"]  # names, dtypes, shapes, video info


def test_episodes_parquet(ours):
    mine, theirs = _types(ours / EPISODES_FILE), _types(WRITER / EPISODES_FILE)
    assert {k: mine.get(k) for k in theirs} == theirs  # every writer column, same type
    assert set(mine) - set(theirs) == {
        "vreact/episode", "vreact/throw_id", "vreact/termination_reason"
    }  # fmt: skip
    rows = pq.read_table(WRITER / EPISODES_FILE).to_pylist()
    # the writer packs episodes one after another into one data and one video file
    assert {(r["data/chunk_index"], r["data/file_index"]) for r in rows} == {(0, 0)}
    k = "videos/observation.images.ego/"
    assert rows[0][k + "from_timestamp"] == 0.0
    for a, b in zip(rows, rows[1:], strict=False):
        assert b[k + "from_timestamp"] == pytest.approx(a[k + "to_timestamp"])
        assert b["dataset_from_index"] == a["dataset_to_index"]
    ours_rows = pq.read_table(ours / EPISODES_FILE).to_pylist()
    for r in ours_rows:
        for s in ("min", "max"):
            assert type(r[f"stats/next.done/{s}"][0]) is bool
            assert type(r[f"stats/frame_index/{s}"][0]) is int


def test_data_parquet(ours):
    assert _types(ours / DATA_FILE) == _types(WRITER / DATA_FILE)
    meta = {p: pq.read_schema(p).metadata for p in (ours / DATA_FILE, WRITER / DATA_FILE)}
    feats = [json.loads(m[b"huggingface"])["info"]["features"] for m in meta.values()]
    assert feats[0] == feats[1]
    f = pq.ParquetFile(WRITER / DATA_FILE)
    n_eps = len(pq.read_table(WRITER / EPISODES_FILE))
    assert f.metadata.num_row_groups == n_eps  # a row group per episode, as ours
    assert pq.ParquetFile(ours / DATA_FILE).metadata.num_row_groups == len(
        pq.read_table(ours / EPISODES_FILE)
    )


def test_tasks_parquet(ours):
    path = "meta/tasks.parquet"
    assert _types(ours / path) == _types(WRITER / path)
    pm = [json.loads(pq.read_schema(p).metadata[b"pandas"]) for p in (ours / path, WRITER / path)]
    assert pm[0]["index_columns"] == pm[1]["index_columns"]
    assert pm[0]["columns"] == pm[1]["columns"]


def test_stats_json(ours):
    mine = json.loads((ours / "meta/stats.json").read_text())
    theirs = json.loads((WRITER / "meta/stats.json").read_text())
    assert set(mine) == set(theirs)
    for k in theirs:
        assert set(mine[k]) == set(theirs[k]), k
        for s in theirs[k]:
            assert np.shape(mine[k][s]) == np.shape(theirs[k][s]), (k, s)


def test_video(ours):
    for root in (ours, WRITER):
        meta = iio.immeta(root / VIDEO_FILE)
        assert meta["codec"] == "h264" and meta["fps"] == 50
        info = json.loads((root / "meta/info.json").read_text())
        assert len(iio.imread(root / VIDEO_FILE)) == info["total_frames"]
