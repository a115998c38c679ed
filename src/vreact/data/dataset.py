"""A PyTorch ``Dataset`` of forecaster training windows, read lazily from the HDF5 shards.

One sample per decision of every complete episode: observation ``t`` (0 <= t < T, the steps
where an action was taken; frame index ``t + 2`` of the episode) gives

- ``frames``: ``(9, H, W)`` uint8, frames ``t, t+1, t+2`` stacked along channels, oldest
  first (exactly the env's ``obs["frames"]`` at that decision);
- ``drone_state``: ``(11,)`` float32, the dead-reckoned drone position, velocity and
  acceleration (from the commands, what the agent knows) and the camera pitch and yaw
  (rad) of the latest frame: the forecaster's state input;
- ``object_pos``, ``object_vel``, ``object_acc``: ``(3,)`` float32 targets (the true
  position; velocity and acceleration by finite differences, as the paper);
- with ``horizon = H > 0``: ``future_pos`` ``(H, 3)``, the object's positions at
  observations ``t+1..t+H`` (past the episode's end, the last one repeated) and
  ``future_mask`` ``(H,)`` bool (False where repeated);
- ``drone_pos_true``: ``(3,)`` float32, the simulator's drone position of the latest
  frame (where it was rendered from): with the camera angles it projects the object into
  the image, the target of the ``ray`` forecaster's heatmap; never an input;
- ``episode``, ``t`` (int64), to trace a sample back to its shard.

Only the index (shard, episode, t) is kept in memory; files are opened on first use in each
process (so a ``DataLoader`` with ``num_workers > 0`` works) and the small per-episode state
arrays are cached (LRU). A read error names the shard and the episode.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from vreact.data import shards
from vreact.data.shards import CorruptShardError

STATE_KEYS = ("obs/drone_pos_dr", "obs/drone_vel_dr", "obs/drone_acc_dr", "obs/camera")
TARGET_KEYS = ("obs/object_pos", "obs/object_vel", "obs/object_acc")
TRUE_POSE_KEY = "obs/drone_pos"  # the simulator's drone position: where the frame was rendered


class ThrowWindows(Dataset):
    """Windows of 3 frames + drone state -> object state targets, from ``root`` (a dataset
    directory or a list of shard files); ``categories`` / ``episodes`` keep only those."""

    def __init__(
        self,
        root: str | Path | Iterable[str | Path],
        horizon: int = 0,
        categories: Iterable[str] | None = None,
        episodes: Iterable[int] | None = None,
        cache_episodes: int = 256,
        verify: bool = False,
    ):
        """``verify``: check every array's CRC-32 first (reads the whole dataset once) and
        refuse a damaged episode, naming its shard."""
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 0:
            raise ValueError(f"horizon must be an integer >= 0, got {horizon!r}")
        if isinstance(root, str | Path):
            root = Path(root)
            paths = shards.shard_paths(root) if root.is_dir() else [root]
        else:
            paths = [Path(p) for p in root]
        if not paths:
            raise FileNotFoundError(f"no shards ({shards.SHARD_PATTERN}) in {root}")
        self.paths = [str(p) for p in paths]
        self.horizon = horizon
        self.cache_episodes = cache_episodes
        if categories is not None:
            from vreact.task.splits import resolve_categories

            cats = set(resolve_categories(categories))
        keep_eps = None if episodes is None else {int(e) for e in episodes}
        ep_shard, ep_index, ep_len, records = [], [], [], []
        seen: dict[int, str] = {}
        for s, path in enumerate(paths):
            scan = shards.scan_shard(path, deep=verify)
            whole = [p for p in scan.problems if p.episode is None or verify]
            if whole:
                raise CorruptShardError(
                    f"{root}: damaged dataset: " + "; ".join(str(p) for p in whole[:5])
                )
            for rec in scan.records:
                k = rec["episode"]
                if keep_eps is not None and k not in keep_eps:
                    continue
                if categories is not None and rec["category"] not in cats:
                    continue
                if k in seen:
                    raise CorruptShardError(
                        f"episode {k} is in both {seen[k]} and {Path(path).name}"
                    )
                seen[k] = Path(path).name
                ep_shard.append(s)
                ep_index.append(k)
                ep_len.append(int(rec["num_samples"]))
                records.append(rec)
        # by episode, not by shard: which shard a recorder wrote an episode to depends on
        # timing (workers, backend), the order of the windows must not
        order = np.argsort(np.asarray(ep_index), kind="stable") if ep_index else []
        self.records = [records[i] for i in order]
        self._ep_shard = np.asarray(ep_shard, dtype=np.int32)[order]
        self._ep_index = np.asarray(ep_index, dtype=np.int64)[order]
        lens = np.asarray(ep_len, dtype=np.int64)[order]
        self._ep_len = lens
        # sample i -> (episode row, t)
        self._row = np.repeat(np.arange(len(lens), dtype=np.int32), lens)
        starts = np.concatenate([[0], np.cumsum(lens)[:-1]]) if len(lens) else np.zeros(0)
        self._t = (np.arange(int(lens.sum())) - np.repeat(starts, lens)).astype(np.int32)
        self._files: dict[int, object] = {}
        self._pid: int | None = None
        self._cache: OrderedDict = OrderedDict()

    def check_image_size(self, size: int, what: str) -> None:
        """Refuse frames of another size than ``size`` px (what ``what`` was made for)."""
        if len(self) == 0:
            return
        got = int(self[0]["frames"].shape[-1])
        if got != int(size):
            from vreact.errors import UsageError

            raise UsageError(
                f"the dataset {self.paths[0]} holds {got} px frames but {what} takes "
                f"{size} px; record the data with --image-size {size} or use a matching model"
            )

    # ------------------------------------------------------------------ torch API
    def __len__(self) -> int:
        return len(self._row)

    @property
    def num_episodes(self) -> int:
        return len(self._ep_len)

    def locate(self, i: int) -> tuple[str, int, int]:
        """(shard path, episode, t) of sample ``i``."""
        r = int(self._row[i])
        return self.paths[self._ep_shard[r]], int(self._ep_index[r]), int(self._t[i])

    def __getitem__(self, i: int) -> dict:
        if not -len(self) <= i < len(self):
            raise IndexError(f"sample {i} out of range ({len(self)} samples)")
        i = int(i) % len(self)
        r, t = int(self._row[i]), int(self._t[i])
        s, k = int(self._ep_shard[r]), int(self._ep_index[r])
        try:
            g = self._group(s, k)
            frames = g["obs/frames"][t : t + 3]
            states = self._states(g, r)
        except CorruptShardError:
            raise
        except Exception as e:  # noqa: BLE001 - name the damaged episode
            raise CorruptShardError(
                f"{self.paths[s]}, episode {k} (sample {i}, t={t}): cannot be read "
                f"({type(e).__name__}: {e})"
            ) from e
        if frames.shape[0] != 3:
            raise CorruptShardError(
                f"{self.paths[s]}, episode {k}: obs/frames has too few frames for t={t}"
            )
        drone = np.concatenate([states[key][t] for key in STATE_KEYS]).astype(np.float32)
        out = {
            "frames": torch.from_numpy(np.ascontiguousarray(frames.reshape(-1, *frames.shape[2:]))),
            "drone_state": torch.from_numpy(drone),
            "object_pos": torch.from_numpy(states["obs/object_pos"][t].astype(np.float32)),
            "object_vel": torch.from_numpy(states["obs/object_vel"][t].astype(np.float32)),
            "object_acc": torch.from_numpy(states["obs/object_acc"][t].astype(np.float32)),
            "drone_pos_true": torch.from_numpy(states[TRUE_POSE_KEY][t].astype(np.float32)),
            "episode": torch.tensor(k, dtype=torch.int64),
            "t": torch.tensor(t, dtype=torch.int64),
        }
        if self.horizon:
            pos = states["obs/object_pos"]
            idx = np.arange(t + 1, t + 1 + self.horizon)
            out["future_pos"] = torch.from_numpy(pos[np.minimum(idx, len(pos) - 1)].astype("f4"))
            out["future_mask"] = torch.from_numpy(idx < len(pos))
        return out

    # ------------------------------------------------------------------ files
    def _file(self, s: int):
        if self._pid != os.getpid():  # a new (forked or spawned) process: reopen everything
            self._files, self._cache, self._pid = {}, OrderedDict(), os.getpid()
        f = self._files.get(s)
        if f is None:
            f = shards.open_shard(self.paths[s], "r")
            self._files[s] = f
        return f

    def _group(self, s: int, k: int):
        return self._file(s)["data"][shards.group_name(k)]

    def _states(self, g, r: int) -> dict:
        hit = self._cache.get(r)
        if hit is not None:
            self._cache.move_to_end(r)
            return hit
        states = {key: g[key][()] for key in (*STATE_KEYS, *TARGET_KEYS, TRUE_POSE_KEY)}
        bad = [key for key, a in states.items() if not np.isfinite(a).all()]
        if bad:  # a model would train on it to a NaN loss: stop here, naming the episode
            raise CorruptShardError(
                f"{self.paths[int(self._ep_shard[r])]}, episode {int(self._ep_index[r])}: "
                f"non-finite values in {', '.join(bad)}; re-record the dataset (vreact "
                "generate) or drop this shard"
            )
        self._cache[r] = states
        if len(self._cache) > self.cache_episodes:
            self._cache.popitem(last=False)
        return states

    def close(self) -> None:
        for f in self._files.values():
            try:
                f.close()
            except Exception:  # noqa: BLE001, S110
                pass
        self._files = {}

    def __getstate__(self) -> dict:
        d = dict(self.__dict__)
        d["_files"], d["_cache"], d["_pid"] = {}, OrderedDict(), None
        return d

    def __del__(self) -> None:
        if getattr(self, "_pid", None) == os.getpid():
            self.close()
