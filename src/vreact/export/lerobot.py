"""Recorded episodes as a LeRobot dataset (codebase v3.0, the layout lerobot's
``LeRobotDataset`` reads; see lerobot's ``datasets/utils.py`` and ``dataset_writer.py``)::

    meta/info.json                  codebase_version v3.0, fps 50, features, path templates,
                                    totals, splits (train first, then valid)
    meta/stats.json                 min, max, mean, std, count per feature (images: per
                                    channel, in [0, 1])
    meta/tasks.parquet              one task per object category ("catch the thrown ...")
    meta/episodes/chunk-000/file-000.parquet   one row per episode: length, tasks, where its
                                    rows and its video are, the vreact episode and throw
    data/chunk-000/file-{e:03d}.parquet        one file per episode, one row per decision:
                                    observation.state, observation.environment_state,
                                    action, next.reward, next.done, timestamp, frame_index,
                                    episode_index, index, task_index
    videos/observation.images.ego/chunk-000/file-{e:03d}.mp4   one per episode, H.264 at
                                    50 fps (one frame per 0.02 s control step)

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

CODEBASE_VERSION = "v3.0"
FPS = 50  # Hz: one frame per control step of 0.02 s
CHUNKS_SIZE = 1000  # files per chunk folder (lerobot's default)
GOP, CRF = 2, 10  # H.264: a keyframe every 2 frames (lerobot's: fast seeks), near-lossless
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)  # stats q01 ... q99, as lerobot's writer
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
        "video.fps": FPS,
        "video.channels": 3,
        "has_audio": False,
        "video.g": GOP,
        "video.crf": CRF,
        "is_depth_map": False,
    }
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


def export_lerobot(data: str | Path, out: str | Path, valid_fraction: float = 0.1) -> Path:
    """Write the episodes of ``data`` (``vreact generate --out``) as a LeRobot dataset in the
    directory ``out`` (built beside it, then renamed: a killed export leaves no half one)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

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
    stats = _Stats()
    image_size = None
    for ep in iter_episodes(data):  # one at a time: memory stays one episode's
        i, start = position[ep.index], int(starts[position[ep.index]])
        size = ep.frames.shape[1]
        if size % 2:
            raise UsageError(f"{size} px frames: H.264 (yuv420p) needs an even size")
        image_size = image_size or size
        task = task_of(str(ep.attrs["category"]))
        chunk, file = divmod(i, CHUNKS_SIZE)
        loc = {"chunk_index": chunk, "file_index": file}
        table = _episode_table(ep, i, tasks[task], start)
        path = tmp / DATA_PATH.format(**loc)
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, path)
        video = tmp / VIDEO_PATH.format(video_key=VIDEO_KEY, **loc)
        video.parent.mkdir(parents=True, exist_ok=True)
        _write_video(video, ep.frames[:-1])
        ep_stats = stats.add(ep, table)
        rows[i] = {
            "episode_index": i,
            "tasks": [task],
            "length": ep.length,
            "data/chunk_index": chunk,
            "data/file_index": file,
            "dataset_from_index": start,
            "dataset_to_index": start + ep.length,
            f"videos/{VIDEO_KEY}/chunk_index": chunk,
            f"videos/{VIDEO_KEY}/file_index": file,
            f"videos/{VIDEO_KEY}/from_timestamp": 0.0,
            f"videos/{VIDEO_KEY}/to_timestamp": ep.length / FPS,
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
            "vreact/episode": ep.index,
            "vreact/throw_id": int(ep.attrs["throw_id"]),
            "vreact/termination_reason": str(ep.attrs["termination_reason"]),
            **{f"stats/{k}/{s}": v for k, d in ep_stats.items() for s, v in d.items()},
        }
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
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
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
    """tasks.parquet as pandas writes it (lerobot reads it with pandas): the task string is
    the index, task_index the column."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = sorted(tasks, key=tasks.get)
    pandas_meta = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {
                "name": "task",
                "field_name": "task",
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": None,
            },
        ],
        "creator": {"library": "vreact"},
        "pandas_version": "2.0.0",
    }
    table = pa.table(
        {
            "task_index": pa.array([tasks[n] for n in names], pa.int64()),
            "task": pa.array(names, pa.string()),
        }
    )
    table = table.replace_schema_metadata({"pandas": json.dumps(pandas_meta)})
    pq.write_table(table, path)


class _Stats:
    """Per-feature min, max, mean, std, quantiles and count, per episode and over all
    episodes (the quantiles of all episodes: the count-weighted mean of the episodes', as
    lerobot aggregates them)."""

    def __init__(self):
        self.parts: dict[str, list[tuple[int, dict]]] = {}

    def add(self, ep: Episode, table) -> dict:
        vectors = ("observation.state", "observation.environment_state", "action")
        scalars = ("next.reward", "next.done", "timestamp", "frame_index", "episode_index")
        scalars += ("index", "task_index")
        arrays = {k: np.stack(table.column(k).to_numpy(zero_copy_only=False)) for k in vectors}
        for k in scalars:
            arrays[k] = table.column(k).to_numpy(zero_copy_only=False).reshape(-1, 1)
        arrays[VIDEO_KEY] = ep.frames[:-1].reshape(-1, 3) / 255.0
        out = {}
        for k, a in arrays.items():
            st = _describe(a.astype(np.float64))
            self.parts.setdefault(k, []).append((a.shape[0], st))
            out[k] = _fmt(st, k == VIDEO_KEY)
        return out

    def total(self) -> dict:
        out = {}
        for key, parts in self.parts.items():
            n = np.array([p[0] for p in parts], dtype=np.float64)
            w = (n / n.sum())[:, None]
            st = {"count": int(n.sum())}
            st["min"] = np.min([p[1]["min"] for p in parts], axis=0)
            st["max"] = np.max([p[1]["max"] for p in parts], axis=0)
            mean = (w * np.array([p[1]["mean"] for p in parts])).sum(0)
            second = (w * np.array([p[1]["std"] ** 2 + p[1]["mean"] ** 2 for p in parts])).sum(0)
            st["mean"], st["std"] = mean, np.sqrt(np.maximum(second - mean**2, 0.0))
            for q in _qnames():
                st[q] = (w * np.array([p[1][q] for p in parts])).sum(0)
            out[key] = _fmt(st, key == VIDEO_KEY)
        return out


def _qnames() -> list[str]:
    return [f"q{round(q * 100):02d}" for q in QUANTILES]


def _describe(a: np.ndarray) -> dict:
    st = {"count": a.shape[0], "min": a.min(0), "max": a.max(0), "mean": a.mean(0)}
    st["std"] = a.std(0)
    for name, v in zip(_qnames(), np.quantile(a, QUANTILES, axis=0), strict=True):
        st[name] = v
    return st


def _fmt(st: dict, image: bool) -> dict:
    """JSON-ready stats; images per channel with shape (3, 1, 1), as lerobot keeps them."""
    out = {"count": [int(st["count"])]}
    for k, v in st.items():
        if k != "count":
            out[k] = np.asarray(v).reshape(3, 1, 1).tolist() if image else np.asarray(v).tolist()
    return out
