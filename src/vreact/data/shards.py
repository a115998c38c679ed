"""HDF5 shards of recorded episodes: layout, crash-safe writing, scanning and verification.

**Layout** (close to robomimic's, but not robomimic's: ``vreact export`` writes the
robomimic and LeRobot formats, frames aligned with their actions). One file per worker,
``shard_{w}.h5``::

    /                      attrs: format, format_version, config (JSON), shard
    /data                  attrs: env_args (JSON)
    /data/episode_{k}      one recorded episode; k = its index in the split (throw k of it)
        obs/frames         (T + 3, 3, H, W) uint8: every ego frame from the reset's first on,
                           so observation t is frames[t : t + 3] (oldest first); gzip,
                           chunks of 4 frames
        obs/<state>        (T + 1, ...) the state at observation t (t = 0: after the reset,
                           t = T: the last one), float64 unless noted:
                           camera (pitch, yaw; rad, of the latest frame), drone_pos,
                           drone_vel, drone_acc (true), drone_pos_dr, drone_vel_dr,
                           drone_acc_dr (dead-reckoned from the commands), object_pos,
                           object_vel, object_acc (finite differences, the paper's targets),
                           object_vel_true, collisions (int32, so far), caught (bool),
                           step (int32, the env's step counter)
        actions            (T, 5) float32, the normalized action taken at observation t
        rewards, dones     (T,) float64, (T,) bool
      attrs: episode, throw_id, split, scene, category, difficulty, collisions, caught,
             termination_reason (read under its old name outcome in older shards),
             num_samples (T), num_frames (T + 3), mode,
             env_seed, policy_seed, throw (JSON), record (JSON: the fields before, for fast
             scanning), crc32 (JSON: a CRC-32 per array), complete

Positions are in the drone-start frame (see :class:`vreact.env.DroneCatchEnv`).

**Crash safety.** An episode is written whole, flushed, and only then marked
``complete = True`` (and flushed again). Readers ignore groups without the mark; a writer
opening a shard deletes them first (they are what a kill left behind). HDF5 keeps unflushed
metadata in memory, so a process killed between flushes leaves the file as of its last
flush.
"""

from __future__ import annotations

import dataclasses
import errno
import json
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

FORMAT = "vreact-throw-trajectories"
FORMAT_VERSION = 1
FRAME_CHUNK = 4  # frames per HDF5 chunk of obs/frames (a 3-frame window spans <= 2 chunks)
COMPRESSION, COMPRESSION_LEVEL = "gzip", 4
SHARD_PATTERN = "shard_*.h5"

# array -> (dtype, length kind: "frames" = T + 3, "obs" = T + 1, "act" = T)
ARRAYS: dict[str, tuple[str, str]] = {
    "obs/frames": ("uint8", "frames"),
    "obs/camera": ("float64", "obs"),
    "obs/drone_pos": ("float64", "obs"),
    "obs/drone_vel": ("float64", "obs"),
    "obs/drone_acc": ("float64", "obs"),
    "obs/drone_pos_dr": ("float64", "obs"),
    "obs/drone_vel_dr": ("float64", "obs"),
    "obs/drone_acc_dr": ("float64", "obs"),
    "obs/object_pos": ("float64", "obs"),
    "obs/object_vel": ("float64", "obs"),
    "obs/object_acc": ("float64", "obs"),
    "obs/object_vel_true": ("float64", "obs"),
    "obs/collisions": ("int32", "obs"),
    "obs/caught": ("bool", "obs"),
    "obs/step": ("int32", "obs"),
    "actions": ("float32", "act"),
    "rewards": ("float64", "act"),
    "dones": ("bool", "act"),
}
STATE_ARRAYS = tuple(k for k in ARRAYS if k != "obs/frames")
RECORD_ATTRS = ("episode", "throw_id", "split", "scene", "category", "difficulty")
RECORD_ATTRS += ("collisions", "caught", "termination_reason", "num_samples", "num_frames")
RECORD_ATTRS += ("mode",)
RECORD_ATTRS += ("env_seed", "policy_seed")
# attributes renamed since shards were first written (old -> new); read under either name
RENAMED_ATTRS = {"outcome": "termination_reason"}


def renamed(attrs: dict) -> dict:
    """``attrs`` with the old attribute names of :data:`RENAMED_ATTRS` under the new ones."""
    out = dict(attrs)
    for old, new in RENAMED_ATTRS.items():
        if old in out and new not in out:
            out[new] = out.pop(old)
    return out


class CorruptShardError(ValueError):
    """A shard is truncated, unreadable or holds a damaged episode."""


class DiskFullError(ValueError):
    """Too little free disk to write another episode."""


@dataclass(frozen=True)
class Problem:
    """Something wrong with a shard (``episode`` None: the whole file)."""

    shard: str
    message: str
    episode: int | None = None

    def __str__(self) -> str:
        where = self.shard if self.episode is None else f"{self.shard}, episode {self.episode}"
        return f"{where}: {self.message}"


def shard_name(worker: int) -> str:
    return f"shard_{worker}.h5"


def group_name(episode: int) -> str:
    return f"episode_{episode}"


def shard_paths(root: str | Path) -> list[Path]:
    """The shards under ``root``, in worker order."""

    def key(p: Path):
        stem = p.stem.split("_", 1)[-1]
        return (0, int(stem), "") if stem.isdigit() else (1, 0, p.name)

    return sorted(Path(root).glob(SHARD_PATTERN), key=key)


def _lengths(num_samples: int) -> dict[str, int]:
    return {"frames": num_samples + 3, "obs": num_samples + 1, "act": num_samples}


def checksum(a: np.ndarray) -> int:
    return zlib.crc32(np.ascontiguousarray(a).view(np.uint8).reshape(-1).data)


def open_shard(path: str | Path, mode: str = "r", wait_s: float = 30.0) -> h5py.File:
    """Open a shard, waiting up to ``wait_s`` for another process (e.g. a worker of a run
    that was just killed, still finishing its write) to release HDF5's file lock."""
    deadline = time.monotonic() + wait_s
    while True:
        try:
            return h5py.File(path, mode)
        except BlockingIOError as e:
            if time.monotonic() >= deadline:
                raise CorruptShardError(
                    f"{path} is locked by another process (a `vreact generate` still writing "
                    "it?); wait for it to finish or stop it"
                ) from e
            time.sleep(0.2)


def init_shard(f: h5py.File, config: dict, name: str) -> None:
    """Stamp a new (empty) shard with the dataset's format and config."""
    if "format" not in f.attrs:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["config"] = json.dumps(config, sort_keys=True)
        f.attrs["shard"] = name
        data = f.require_group("data")
        data.attrs["env_args"] = json.dumps(config.get("env_config", {}), sort_keys=True)
        f.flush()


def write_episode(f: h5py.File, episode: dict) -> None:
    """Write one episode (``{"attrs": {...}, "arrays": {name: array}}``), flush, then mark it
    complete and flush again. A failure removes the partial group (if it still can)."""
    attrs, arrays = episode["attrs"], episode["arrays"]
    data = f.require_group("data")
    name = group_name(int(attrs["episode"]))
    if name in data:
        if data[name].attrs.get("complete", False):
            raise ValueError(f"{f.filename} already holds a complete {name}")
        del data[name]
    try:
        g = data.create_group(name)
        crcs = {}
        for key, (dtype, _) in ARRAYS.items():
            a = np.asarray(arrays[key], dtype=dtype)
            if key == "obs/frames":
                chunks = (min(FRAME_CHUNK, a.shape[0]), *a.shape[1:])
                g.create_dataset(
                    key,
                    data=a,
                    chunks=chunks,
                    compression=COMPRESSION,
                    compression_opts=COMPRESSION_LEVEL,
                )
            else:
                g.create_dataset(key, data=a)
            crcs[key] = checksum(a)
        for k, v in attrs.items():
            g.attrs[k] = json.dumps(v) if isinstance(v, dict | list) else v
        g.attrs["crc32"] = json.dumps(crcs, sort_keys=True)
        # the index fields again, in one attribute: scanning reads one attribute per episode
        g.attrs["record"] = json.dumps({k: attrs[k] for k in RECORD_ATTRS})
        f.flush()
        g.attrs["complete"] = True
        f.flush()
    except BaseException as e:
        try:
            if name in data:
                del data[name]
            f.flush()
        except Exception:  # noqa: BLE001 - best effort; the scan drops it anyway
            pass
        if isinstance(e, OSError) and (
            getattr(e, "errno", None) == errno.ENOSPC or "No space" in str(e)
        ):
            raise DiskFullError(f"disk full while writing {name} to {f.filename}: {e}") from e
        raise


def episode_record(g: h5py.Group, shard: str) -> dict:
    """The index row of a complete episode group."""
    rec, err = _parse_record(g)
    if err is not None:
        raise ValueError(f"{g.file.filename}, {g.name}: {err}")
    return {"shard": shard, "group": g.name, **rec}


def read_episode(g: h5py.Group, frames: bool = True) -> dict:
    """All arrays of an episode group (``frames=False`` skips obs/frames)."""
    return {k: g[k][()] for k in ARRAYS if frames or k != "obs/frames"}


def _parse_record(g: h5py.Group) -> tuple[dict | None, str | None]:
    try:
        rec = renamed(json.loads(g.attrs["record"]))
    except (KeyError, ValueError) as e:
        return None, f"missing or malformed record attribute ({e})"
    missing = [k for k in RECORD_ATTRS if k not in rec]
    if missing:
        return None, f"record attribute lacks {missing}"
    return rec, None


def check_episode(g: h5py.Group, deep: bool = False) -> str | None:
    """What is wrong with a complete episode group (None if nothing): a missing or
    malformed record; with ``deep``, also missing arrays, wrong lengths, unreadable data and
    CRC mismatches (this reads every array)."""
    try:
        rec, err = _parse_record(g)
        if err is not None or not deep:
            return err
        want = _lengths(int(rec["num_samples"]))
        crcs = json.loads(g.attrs["crc32"])
        for key, (_, kind) in ARRAYS.items():
            if key not in g:
                return f"missing array {key}"
            try:
                a = g[key][()]
            except Exception as e:  # noqa: BLE001 - any read failure is damage
                return f"{key} is unreadable ({type(e).__name__}: {e})"
            if a.shape[0] != want[kind]:
                return f"{key} has {a.shape[0]} rows, expected {want[kind]}"
            if checksum(a) != crcs.get(key):
                return f"{key}: CRC-32 mismatch (the data is damaged)"
    except Exception as e:  # noqa: BLE001 - any read failure is damage to report
        return f"unreadable ({type(e).__name__}: {e})"
    return None


@dataclass
class ShardScan:
    path: Path
    records: list[dict]
    problems: list[Problem]
    dropped_incomplete: list[str]
    config: dict | None = None
    dropped_damaged: list[str] = dataclasses.field(default_factory=list)


def scan_shard(
    path: str | Path, writable: bool = False, deep: bool = False, repair: bool = False
) -> ShardScan:
    """The complete episodes of a shard and what is wrong with it. ``writable``: open it for
    writing and delete incomplete groups; ``repair`` (with ``writable``): also delete the
    damaged ones (listed in ``dropped_damaged``, not as problems)."""
    path = Path(path)
    name = path.name
    try:
        f = open_shard(path, "r+" if writable else "r")
    except OSError as e:
        size = path.stat().st_size if path.exists() else 0
        return ShardScan(path, [], [Problem(name, f"cannot be opened ({size} bytes): {e}")], [])
    records, problems, dropped, damaged = [], [], [], []
    config = None
    try:
        if f.attrs.get("format") != FORMAT or f.attrs.get("format_version") != FORMAT_VERSION:
            problems.append(
                Problem(
                    name,
                    f"format {f.attrs.get('format')!r} version {f.attrs.get('format_version')!r}"
                    f", expected {FORMAT!r} version {FORMAT_VERSION}",
                )
            )
            return ShardScan(path, [], problems, [])
        config = json.loads(f.attrs["config"])
        data = f.get("data")
        names = list(data.keys()) if data is not None else []
        for gname in names:
            try:
                g = data[gname]
                complete = bool(g.attrs.get("complete", False))
            except Exception as e:  # noqa: BLE001
                complete, g = None, None
                err = f"unreadable group {gname} ({type(e).__name__}: {e})"
            else:
                err = check_episode(g, deep) if complete else None
            if complete is False:
                dropped.append(gname)
                if writable:
                    del data[gname]
                continue
            episode = _episode_of(gname)
            if err is None:
                records.append(episode_record(g, name))
            elif writable and repair:
                damaged.append(f"{gname} ({err})")
                del data[gname]
            else:
                problems.append(Problem(name, err, episode))
        if writable and (dropped or damaged):
            f.flush()
    except Exception as e:  # noqa: BLE001 - damage to the file's structure
        problems.append(Problem(name, f"damaged ({type(e).__name__}: {e})"))
    finally:
        try:
            f.close()
        except Exception as e:  # noqa: BLE001
            problems.append(Problem(name, f"cannot be closed cleanly ({e})"))
    return ShardScan(path, records, problems, dropped, config, damaged)


def _episode_of(gname: str) -> int | None:
    tail = gname.rsplit("_", 1)[-1]
    return int(tail) if tail.isdigit() else None
