"""Writing recorded episodes into a dataset's HDF5 shards (``vreact generate``'s sink).

One :class:`ShardWriter` per worker slot appends to ``shard_{slot}.h5`` (no two writers
share a file), checks the free disk space before each episode, and holds
:data:`vreact.jobs.CRITICAL` while it writes, so a worker whose parent died finishes the
write it is in before it exits.
"""

from __future__ import annotations

import contextlib
import shutil
from pathlib import Path

from vreact.data import shards
from vreact.data.shards import DiskFullError
from vreact.jobs import CRITICAL, jsonable


def record_of(attrs: dict, shard: str) -> dict:
    """The index row of an episode from its attributes (as ``shards.episode_record``)."""
    rec = {"shard": shard, "group": f"/data/{shards.group_name(int(attrs['episode']))}"}
    rec.update({k: attrs[k] for k in shards.RECORD_ATTRS})
    return jsonable(rec)


def free_bytes(path: Path) -> int:
    return shutil.disk_usage(path).free


def check_free(path: Path, min_free: int) -> None:
    free = free_bytes(path)
    if free < min_free:
        raise DiskFullError(
            f"only {free / 2**20:.0f} MB free on the disk of {path} (the margin is "
            f"{min_free / 2**20:.0f} MB, --min-free-mb): stopped; the episodes written so far "
            "are intact. Free some space and rerun the same command to resume"
        )


class ShardWriter:
    """Appends episodes to one shard (``shard_{slot}.h5``), opened on the first write: the
    sink of the recording job (in the worker with the process backend, in this process
    with Ray). Writes hold :data:`vreact.jobs.CRITICAL`, so a worker whose parent died
    finishes its write before it exits."""

    def __init__(self, out: Path, slot: int, config: dict, min_free: int):
        self.out, self.slot, self.config, self.min_free = Path(out), slot, config, min_free
        self.name = shards.shard_name(slot)
        self._f = None

    def before(self, task) -> None:
        check_free(self.out, self.min_free)  # before simulating for nothing

    def write(self, episode: dict | list[dict]) -> dict | list[dict]:
        """Append ``episode`` (or the episodes of a lockstep chunk, each flushed in turn);
        its index record (or theirs)."""
        if isinstance(episode, list):
            return [self.write(e) for e in episode]
        check_free(self.out, self.min_free)
        with CRITICAL:
            if self._f is None:
                self._f = shards.open_shard(self.out / self.name, "a")
                shards.init_shard(self._f, self.config, self.name)
            shards.write_episode(self._f, episode)
        return record_of(episode["attrs"], self.name)

    def close(self) -> None:
        with CRITICAL:
            if self._f is not None:
                with contextlib.suppress(Exception):
                    self._f.close()
                self._f = None


def writer(spec: tuple, slot: int) -> ShardWriter:
    """The recording job's sink factory: ``spec[4:7]`` is (out, dataset config, min free
    bytes) (see ``generate.recording_job``)."""
    out, config, min_free = spec[4:7]
    return ShardWriter(out, slot, config, min_free)
