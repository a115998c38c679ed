"""Episodes of a ``vreact generate`` dataset, one per decision, frames aligned with actions.

A shard stores every ego frame from the reset's first on (``obs/frames``, ``T + 3`` of
them, channels-first) and the state at each observation (``T + 1``); observation ``t`` is
frames ``t .. t + 2``, and ``actions[t]`` was taken on it. Exported, decision ``t`` carries
the *latest* frame of observation ``t`` (``frames[t + 2]``, what the drone saw when it chose
``actions[t]``), channels-last ``(H, W, 3)`` uint8, and the state at observation ``t``;
"next" is the same at observation ``t + 1``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vreact.errors import UsageError

# the 3-frame window: frames[t + LATEST] is the newest frame of observation t
LATEST = 2


@dataclass
class Episode:
    index: int  # the episode's index in its split (throw index), from the shard
    attrs: dict  # the shard's per-episode attributes (category, termination_reason, ...)
    frames: np.ndarray  # (T + 1, H, W, 3) uint8: the latest frame of observations 0..T
    states: dict[str, np.ndarray]  # name -> (T + 1, ...): the state at observations 0..T
    actions: np.ndarray  # (T, 5) float32
    rewards: np.ndarray  # (T,) float64
    dones: np.ndarray  # (T,) bool

    @property
    def length(self) -> int:
        return int(self.actions.shape[0])


def dataset_config(root: str | Path) -> dict:
    """The generation config of a dataset directory (the same in every shard)."""
    from vreact.data import shards

    paths = shards.shard_paths(root)
    if not paths:
        raise UsageError(
            f"no shards ({shards.SHARD_PATTERN}) in {root}; record some with "
            f"`vreact generate --out {root}`"
        )
    scan = shards.scan_shard(paths[0])
    if scan.config is None:
        raise UsageError("; ".join(str(p) for p in scan.problems) or f"{paths[0]}: no config")
    return scan.config


def episode_indices(root: str | Path) -> list[tuple[int, Path, str, dict]]:
    """(episode, shard, group, record) of every complete episode, in episode order; the
    record holds its index fields (num_samples, category, throw_id, termination_reason, ...). Damage
    (including a CRC-32 mismatch of any array: the scan is deep) is an error that names the
    shard (``vreact generate --repair`` sets it aside)."""
    from vreact.data import shards

    found = []
    for path in shards.shard_paths(root):
        scan = shards.scan_shard(path, deep=True)  # every array's CRC-32
        if scan.problems:
            raise UsageError(
                "; ".join(str(p) for p in scan.problems)
                + " (rerun the generate command with --repair to set damaged data aside)"
            )
        found += [(int(r["episode"]), path, r["group"], r) for r in scan.records]
    if not found:
        raise UsageError(f"{root} holds no complete episode")
    return sorted(found, key=lambda x: x[0])


def iter_episodes(root: str | Path, order: list[int] | None = None) -> Iterator[Episode]:
    """Every complete episode of ``root``, read one at a time: in episode order, or in
    ``order`` (a permutation of the episode indices)."""
    from vreact.data import shards

    where = {e: (path, group) for e, path, group, _ in episode_indices(root)}
    if order is not None and sorted(order) != sorted(where):
        raise ValueError("order must list every complete episode once")
    for episode in where if order is None else order:
        path, group = where[episode]
        with shards.open_shard(path) as f:
            g = f[group]
            arrays = shards.read_episode(g)
            attrs = shards.renamed(
                {k: _attr(v) for k, v in g.attrs.items() if k not in ("crc32", "record")}
            )
        frames = arrays["obs/frames"]
        t = arrays["actions"].shape[0]
        if frames.shape[0] != t + LATEST + 1:
            raise UsageError(f"{path}, {group}: {frames.shape[0]} frames for {t} actions")
        yield Episode(
            index=episode,
            attrs=attrs,
            frames=np.ascontiguousarray(frames[LATEST:].transpose(0, 2, 3, 1)),
            states={
                k.split("/", 1)[1]: arrays[k] for k in shards.STATE_ARRAYS if k.startswith("obs/")
            },
            actions=arrays["actions"].astype(np.float32),
            rewards=arrays["rewards"].astype(np.float64),
            dones=arrays["dones"].astype(bool),
        )


def valid_episodes(indices: list[int], fraction: float) -> set[int]:
    """The validation episodes: every k-th (k = round(1 / fraction)), at least one when
    there are two or more episodes and ``fraction > 0``."""
    if fraction <= 0 or len(indices) < 2:
        return set()
    step = max(2, round(1.0 / fraction))
    picked = set(indices[step - 1 :: step])
    return picked or {indices[-1]}


def _attr(v):
    if isinstance(v, bytes):
        v = v.decode()
    if isinstance(v, str) and v[:1] in "[{":
        try:
            return json.loads(v)
        except ValueError:
            return v
    return v.item() if isinstance(v, np.generic) else v
