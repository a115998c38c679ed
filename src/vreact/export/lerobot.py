"""Recorded episodes as a LeRobot dataset (codebase v3.0, the layout lerobot's
``LeRobotDataset`` reads and its writer produces; see lerobot's ``datasets/utils.py`` and
``lerobot_dataset.py`` of lerobot 0.4.4)::

    meta/info.json                  codebase_version v3.0, fps 50, features, path templates,
                                    totals, file-size limits, splits (train first, then valid)
    meta/stats.json                 min, max, mean, std, quantiles, count per feature
                                    (images: per channel, in [0, 1])
    meta/tasks.parquet              one task per object category ("catch the thrown ...")
    meta/episodes/chunk-000/file-000.parquet   one row per episode: length, tasks, where its
                                    rows and its video are, the vreact episode and throw
    data/chunk-{c:03d}/file-{f:03d}.parquet    many episodes per file, one row group per
                                    episode, one row per decision: observation.state,
                                    observation.environment_state, action, next.reward,
                                    next.done, timestamp, frame_index, episode_index, index,
                                    task_index
    videos/observation.images.ego/chunk-{c:03d}/file-{f:03d}.mp4   many episodes per file,
                                    one after another (H.264 at 50 fps: one frame per 0.02 s
                                    control step); an episode's frames lie between its
                                    from_timestamp and to_timestamp

Files fill as lerobot's writer fills them: an episode goes into the current file unless
that would take the file to its size limit (``data_files_size_in_mb``, 100 MB, and
``video_files_size_in_mb``, 200 MB, lerobot's defaults; ``--data-file-mb`` /
``--video-file-mb``), in which case it opens the next file; after ``chunks_size`` (1,000)
files the next chunk folder. A data file's size is counted as its rows' Arrow size
(deterministic, unlike a half-written parquet's size on disk); a video file's as the sum of
its episodes' encoded sizes. Each episode is encoded on its own (a keyframe first, so the
file's episodes are independent) and a file's episodes are joined by stream copy, as
lerobot's ``concatenate_video_files`` does.

Row ``t`` of an episode is decision ``t``: the latest ego frame the drone saw when it chose
``action`` (see :mod:`vreact.export.episodes`), ``observation.state`` what the agent knows
then (dead-reckoned drone position, velocity, acceleration from its commands; camera pitch
and yaw, rad), ``observation.environment_state`` the true object position and velocity
(privileged), and ``next.reward`` / ``next.done`` the step's outcome.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from vreact import ENV_ID
from vreact.errors import UsageError
from vreact.export.episodes import Episode, episode_indices, iter_episodes, valid_episodes
from vreact.export.lerobot_stats import Stats

CODEBASE_VERSION = "v3.0"
FPS = 50  # Hz: one frame per control step of 0.02 s
CHUNKS_SIZE = 1000  # files per chunk folder (lerobot's default)
DATA_FILE_MB = 100  # MB: a data parquet's size limit (lerobot's default)
VIDEO_FILE_MB = 200  # MB: a video file's size limit (lerobot's default)
MB = 1024**2  # bytes per MB (lerobot's get_file_size_in_mb)
GOP, CRF = 2, 10  # H.264: a keyframe every 2 frames (lerobot's: fast seeks), near-lossless
VIDEO_KEY = "observation.images.ego"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-000/file-000.parquet"
STATE = {  # observation.state: (name, shard state, columns)
    "drone_pos_dr": ("x", "y", "z"),
    "drone_vel_dr": ("vx", "vy", "vz"),
    "drone_acc_dr": ("ax", "ay", "az"),
    "camera": ("camera_pitch", "camera_yaw"),
}
ENV_STATE = {
    "object_pos": ("object_x", "object_y", "object_z"),
    "object_vel": ("object_vx", "object_vy", "object_vz"),
}
ACTION_NAMES = ["ax", "ay", "az", "camera_pitch", "camera_yaw"]


def _names(spec: dict) -> list[str]:
    return [n for cols in spec.values() for n in cols]


def features(image_size: int) -> dict:
    """The ``features`` of info.json."""
    scalar = {"shape": [1], "names": None}
    video_info = {
        "video.height": image_size,
        "video.width": image_size,
        "video.codec": "h264",
        "video.pix_fmt": "yuv420p",
        "video.is_depth_map": False,
        "video.fps": FPS,
        "video.channels": 3,
        "has_audio": False,
    }  # the keys and order lerobot 0.4.4's writer gives (update_video_info)
    return {
        VIDEO_KEY: {
            "dtype": "video",
            "shape": [image_size, image_size, 3],
            "names": ["height", "width", "channels"],
            "info": video_info,
        },
        "observation.state": {
            "dtype": "float32",
            "shape": [len(_names(STATE))],
            "names": _names(STATE),
        },
        "observation.environment_state": {
            "dtype": "float32",
            "shape": [len(_names(ENV_STATE))],
            "names": _names(ENV_STATE),
        },
        "action": {"dtype": "float32", "shape": [len(ACTION_NAMES)], "names": ACTION_NAMES},
        "next.reward": {"dtype": "float32", **scalar},
        "next.done": {"dtype": "bool", **scalar},
        "timestamp": {"dtype": "float32", **scalar},
        "frame_index": {"dtype": "int64", **scalar},
        "episode_index": {"dtype": "int64", **scalar},
        "index": {"dtype": "int64", **scalar},
        "task_index": {"dtype": "int64", **scalar},
    }


def task_of(category: str) -> str:
    return f"catch the thrown {category.replace('_', ' ')} in the drone's basket"


def export_lerobot(
    data: str | Path,
    out: str | Path,
    valid_fraction: float = 0.1,
    data_file_mb: float = DATA_FILE_MB,
    video_file_mb: float = VIDEO_FILE_MB,
) -> Path:
    """Write the episodes of ``data`` (``vreact generate --out``) as a LeRobot dataset in the
    directory ``out`` (built beside it, then renamed: a killed export leaves no half one),
    packing episodes into data and video files of at most ``data_file_mb`` and
    ``video_file_mb`` MB (an episode larger than the limit gets a file of its own)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    for name, v in (("--data-file-mb", data_file_mb), ("--video-file-mb", video_file_mb)):
        if not float(v) > 0:
            raise UsageError(f"{name} must be > 0 MB, got {v}")
    out = Path(out)
    records = {e: rec for e, _, _, rec in episode_indices(data)}
    valid = valid_episodes(list(records), valid_fraction)
    order = [e for e in records if e not in valid] + [e for e in records if e in valid]
    position = {e: i for i, e in enumerate(order)}  # vreact episode -> LeRobot episode_index
    starts = np.concatenate([[0], np.cumsum([records[e]["num_samples"] for e in order])])
    tasks: dict[str, int] = {}
    for e in order:
        tasks.setdefault(task_of(str(records[e]["category"])), len(tasks))
    tmp = out.with_name(out.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    (tmp / "meta").mkdir(parents=True)
    rows: list[dict] = [{}] * len(order)
    stats = Stats(VIDEO_KEY)
    image_size = None
    parquet = _DataFiles(tmp, float(data_file_mb) * MB)
    videos = _VideoFiles(tmp, float(video_file_mb) * MB)
    # episodes in LeRobot order (train, then valid), one in memory at a time
    for ep in iter_episodes(data, order=order):
        i, start = position[ep.index], int(starts[position[ep.index]])
        size = ep.frames.shape[1]
        if size % 2:
            raise UsageError(f"{size} px frames: H.264 (yuv420p) needs an even size")
        image_size = image_size or size
        task = task_of(str(ep.attrs["category"]))
        table = _episode_table(ep, i, tasks[task], start)
        data_loc = parquet.add(table)
        video_loc = videos.add(ep.frames[:-1])
        ep_stats = stats.add(ep, table)
        rows[i] = {
            "episode_index": i,
            "tasks": [task],
            "length": ep.length,
            "data/chunk_index": data_loc["chunk_index"],
            "data/file_index": data_loc["file_index"],
            "dataset_from_index": start,
            "dataset_to_index": start + ep.length,
            f"videos/{VIDEO_KEY}/chunk_index": video_loc["chunk_index"],
            f"videos/{VIDEO_KEY}/file_index": video_loc["file_index"],
            f"videos/{VIDEO_KEY}/from_timestamp": video_loc["from_timestamp"],
            f"videos/{VIDEO_KEY}/to_timestamp": video_loc["from_timestamp"] + ep.length / FPS,
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
            "vreact/episode": ep.index,
            "vreact/throw_id": int(ep.attrs["throw_id"]),
            "vreact/termination_reason": str(ep.attrs["termination_reason"]),
            **{f"stats/{k}/{s}": v for k, d in ep_stats.items() for s, v in d.items()},
        }
    parquet.close()
    videos.close()
    start = int(starts[-1])
    epath = tmp / EPISODES_PATH
    epath.parent.mkdir(parents=True)
    pq.write_table(pa.Table.from_pylist(rows), epath)
    _write_tasks(tmp / "meta" / "tasks.parquet", tasks)
    n_train = len(order) - len(valid)
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": "vreact_drone",
        "total_episodes": len(order),
        "total_frames": start,
        "total_tasks": len(tasks),
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": _mb(data_file_mb),
        "video_files_size_in_mb": _mb(video_file_mb),
        "fps": FPS,
        "splits": {
            "train": f"0:{n_train}",
            **({"valid": f"{n_train}:{len(order)}"} if valid else {}),
        },
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH,
        "features": features(image_size),
    }
    (tmp / "meta" / "info.json").write_text(json.dumps(info, indent=2))
    (tmp / "meta" / "stats.json").write_text(json.dumps(stats.total(), indent=2))
    (tmp / "meta" / "vreact.json").write_text(json.dumps({"env_id": ENV_ID}, indent=2))
    if out.exists():
        shutil.rmtree(out)
    tmp.replace(out)
    return out


def _mb(v: float) -> int | float:
    """A size limit as info.json holds it: an int where it is one (lerobot's are)."""
    return int(v) if float(v).is_integer() else float(v)


def _next_file(chunk: int, file: int) -> tuple[int, int]:
    """lerobot's ``update_chunk_file_indices``: the next file, and after ``CHUNKS_SIZE``
    files the next chunk."""
    return (chunk + 1, 0) if file == CHUNKS_SIZE - 1 else (chunk, file + 1)


class _DataFiles:
    """The data parquet files: episodes appended as row groups to the current file until the
    next would take it to ``limit`` bytes (of Arrow data)."""

    def __init__(self, root: Path, limit: float):
        self.root, self.limit = root, limit
        self.loc = (0, 0)
        self.writer = None
        self.size = 0

    def add(self, table) -> dict:
        import pyarrow.parquet as pq

        if self.writer is not None and self.size + table.nbytes >= self.limit:
            self.close()
            self.loc = _next_file(*self.loc)
        if self.writer is None:
            path = self.root / DATA_PATH.format(chunk_index=self.loc[0], file_index=self.loc[1])
            path.parent.mkdir(parents=True, exist_ok=True)
            schema = table.schema.with_metadata({"huggingface": json.dumps(_hf_features(table))})
            self.writer = pq.ParquetWriter(path, schema, compression="snappy")
            self.size = 0
        self.writer.write_table(table.replace_schema_metadata(self.writer.schema.metadata))
        self.size += table.nbytes
        return {"chunk_index": self.loc[0], "file_index": self.loc[1]}

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


class _VideoFiles:
    """The video files: each episode encoded on its own, its episodes joined by stream copy
    when the file closes; the next episode opens a new file when the encoded sizes would
    reach ``limit`` bytes."""

    def __init__(self, root: Path, limit: float):
        self.root, self.limit = root, limit
        self.parts = root / ".episode-videos"
        self.loc = (0, 0)
        self.files: list[Path] = []
        self.size = 0
        self.frames = 0  # frames already in the current file
        self.count = 0  # episodes encoded

    def add(self, frames: np.ndarray) -> dict:
        self.parts.mkdir(exist_ok=True)
        part = self.parts / f"{self.count:06d}.mp4"
        self.count += 1
        _write_video(part, frames)
        size = part.stat().st_size
        if self.files and self.size + size >= self.limit:
            self.close()
            self.loc = _next_file(*self.loc)
        self.files.append(part)
        loc = {"chunk_index": self.loc[0], "file_index": self.loc[1]}
        loc["from_timestamp"] = self.frames / FPS
        self.size += size
        self.frames += len(frames)
        return loc

    def close(self) -> None:
        if not self.files:
            return
        path = self.root / VIDEO_PATH.format(
            video_key=VIDEO_KEY, chunk_index=self.loc[0], file_index=self.loc[1]
        )
        path.parent.mkdir(parents=True, exist_ok=True)
        _concat_videos(self.files, path)
        for f in self.files:
            f.unlink()
        self.files, self.size, self.frames = [], 0, 0
        if self.parts.exists() and not any(self.parts.iterdir()):
            self.parts.rmdir()


def _concat_videos(parts: list[Path], path: Path) -> None:
    """Join H.264 mp4s of the same size and rate into ``path`` by stream copy (ffmpeg's
    concat demuxer, as lerobot's ``concatenate_video_files``), ``+faststart``."""
    import subprocess

    import imageio_ffmpeg

    if len(parts) == 1:
        shutil.copyfile(parts[0], path)
        return
    listing = path.with_suffix(".ffconcat")
    lines = ["ffconcat version 1.0"] + [f"file '{p.resolve()}'" for p in parts]
    listing.write_text("\n".join(lines) + "\n")
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-y", "-f", "concat", "-safe", "0"]
    cmd += ["-i", str(listing), "-c", "copy", "-movflags", "+faststart", str(path)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True)
    finally:
        listing.unlink()
    if done.returncode != 0:
        raise RuntimeError(f"ffmpeg could not join the episode videos into {path}: {done.stderr}")


def _episode_table(ep: Episode, episode_index: int, task_index: int, start: int):
    import pyarrow as pa

    t = ep.length

    def vec(spec: dict) -> np.ndarray:
        return np.concatenate([ep.states[k][:t].reshape(t, -1) for k in spec], axis=1)

    def fixed(a: np.ndarray):
        a = np.ascontiguousarray(a, dtype=np.float32)
        return pa.FixedSizeListArray.from_arrays(pa.array(a.reshape(-1)), a.shape[1])

    frame = np.arange(t, dtype=np.int64)
    return pa.table(
        {
            "observation.state": fixed(vec(STATE)),
            "observation.environment_state": fixed(vec(ENV_STATE)),
            "action": fixed(ep.actions),
            "next.reward": pa.array(ep.rewards.astype(np.float32)),
            "next.done": pa.array(ep.dones),
            "timestamp": pa.array((frame / FPS).astype(np.float32)),
            "frame_index": pa.array(frame),
            "episode_index": pa.array(np.full(t, episode_index, dtype=np.int64)),
            "index": pa.array(start + frame),
            "task_index": pa.array(np.full(t, task_index, dtype=np.int64)),
        }
    )


def _write_video(path: Path, frames: np.ndarray) -> None:
    import imageio.v2 as imageio

    with imageio.get_writer(
        path,
        fps=FPS,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=1,
        ffmpeg_log_level="error",
        ffmpeg_params=["-g", str(GOP), "-crf", str(CRF)],
    ) as w:
        for f in frames:
            w.append_data(f)


def _write_tasks(path: Path, tasks: dict[str, int]) -> None:
    """tasks.parquet as lerobot 0.4.4's writer leaves it (a pandas frame of task_index,
    indexed by the unnamed task strings; lerobot reads it with pandas)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = sorted(tasks, key=tasks.get)
    index = "__index_level_0__"
    pandas_meta = {
        "index_columns": [index],
        "column_indexes": [
            {
                "name": None,
                "field_name": None,
                "pandas_type": "unicode",
                "numpy_type": "str",
                "metadata": {"encoding": "UTF-8"},
            }
        ],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": None,
                "field_name": index,
                "pandas_type": "object",
                "numpy_type": "str",
                "metadata": None,
            },
        ],
        "attributes": {},
        "creator": {"library": "vreact"},
        "pandas_version": "3.1.2",
    }
    table = pa.table(
        {
            "task_index": pa.array([tasks[n] for n in names], pa.int64()),
            index: pa.array(names, pa.large_string()),
        }
    )
    table = table.replace_schema_metadata({"pandas": json.dumps(pandas_meta)})
    pq.write_table(table, path)


def _hf_features(table) -> dict:
    """The ``huggingface`` schema metadata the writer's data files carry (the Hugging
    Face ``datasets`` features of each column)."""
    import pyarrow as pa

    out = {}
    for f in table.schema:
        if pa.types.is_fixed_size_list(f.type):
            value = {"float": "float32", "double": "float64"}.get(str(f.type.value_type))
            item = {"dtype": value or str(f.type.value_type), "_type": "Value"}
            out[f.name] = {"feature": item, "length": f.type.list_size, "_type": "List"}
        else:
            dtype = {"float": "float32", "double": "float64"}.get(str(f.type), str(f.type))
            out[f.name] = {"dtype": dtype, "_type": "Value"}
    return {"info": {"features": out}}
