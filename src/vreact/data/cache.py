"""The forecaster's training windows decoded once into memory, served a batch at a time.

:class:`vreact.data.dataset.ThrowWindows` reads each sample from its HDF5 shard (a gzip
chunk decode, per sample, per iteration) and a ``DataLoader`` collates 64 of them one by
one: on 2 cores that was a quarter of a training iteration. :class:`WindowCache` decodes
every episode a run needs once (``obs/frames`` as one uint8 array, the state arrays as the
float32 values a sample carries) and builds a batch by fancy indexing: the frames of window
``i`` are rows ``start[i] .. start[i] + 2`` of the frame array.

A batch holds exactly what ``default_collate`` of the same ``ThrowWindows`` samples holds
(same keys, dtypes, shapes and values), so training on it gives bit-identical weights; a
test checks it. :func:`cache_windows` accepts a ``ThrowWindows``, a ``Subset`` of one or a
``ConcatDataset`` of them (what :mod:`vreact.train.forecaster` builds) and refuses, with
``None``, a dataset whose frames would not fit in ``max_bytes`` (the caller then keeps the
per-sample reader).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np
import torch
from torch.utils.data import ConcatDataset, Dataset, Subset

from vreact.data.dataset import STATE_KEYS, TARGET_KEYS, TRUE_POSE_KEY, ThrowWindows
from vreact.data.shards import CorruptShardError

MAX_BYTES = 6 * 2**30  # B: the largest frame array cached in memory (the cpu preset's 2,000
# training episodes at 64 px take ~0.9 GB; the paper preset's 300 px data does not fit)

# batch key -> (source arrays, concatenated along the last axis)
FIELDS = {
    "drone_state": STATE_KEYS,
    "object_pos": (TARGET_KEYS[0],),
    "object_vel": (TARGET_KEYS[1],),
    "object_acc": (TARGET_KEYS[2],),
    "drone_pos_true": (TRUE_POSE_KEY,),
}


def _parts(ds: Dataset) -> tuple[list[ThrowWindows], np.ndarray]:
    """The ThrowWindows ``ds`` is made of and, per sample of ``ds``, its index in their
    concatenation."""
    if isinstance(ds, Subset):
        parts, idx = _parts(ds.dataset)
        return parts, idx[np.asarray(ds.indices, dtype=np.int64)]
    if isinstance(ds, ConcatDataset):
        parts, offs, idx = [], 0, []
        for d in ds.datasets:
            p, i = _parts(d)
            parts += p
            idx.append(i + offs)
            offs += sum(len(x) for x in p)
        return parts, np.concatenate(idx) if idx else np.zeros(0, np.int64)
    if isinstance(ds, ThrowWindows):
        if ds.horizon:
            raise ValueError("WindowCache serves horizon-0 windows (the forecaster's)")
        return [ds], np.arange(len(ds), dtype=np.int64)
    raise TypeError(f"cannot cache a {type(ds).__name__}")


class WindowCache:
    """Windows ``samples`` (indices into ``ds``; default all) held in memory; see the module
    docstring. ``len(cache)`` is ``len(samples)`` and :meth:`batch` takes positions in it."""

    def __init__(self, ds: Dataset, samples: Sequence[int] | None = None):
        parts, flat = _parts(ds)
        if samples is not None:
            flat = flat[np.asarray(samples, dtype=np.int64)]
        offsets = np.cumsum([0] + [len(p) for p in parts])
        part = np.searchsorted(offsets, flat, side="right") - 1
        # the episodes (part, row) the samples come from, each decoded once, in file order
        rows = [np.unique(parts[j]._row[flat[part == j] - offsets[j]]) for j in range(len(parts))]
        n_frames = sum(int(parts[j]._ep_len[r].sum()) + 3 * len(r) for j, r in enumerate(rows))
        first = next((p for p in parts if len(p)), None)
        shape = first[0]["frames"].shape[1:] if first is not None else (0, 0)
        self.frames = np.empty((n_frames, 3, *shape), dtype=np.uint8)
        fields = {k: [] for k in FIELDS}
        # per part and episode row: where its frames and its state rows start (-1: not cached)
        frame_start = [np.full(p.num_episodes, -1, np.int64) for p in parts]
        state_start = [np.full(p.num_episodes, -1, np.int64) for p in parts]
        pos = spos = 0
        for j, p in enumerate(parts):
            for r in rows[j]:
                r = int(r)
                s, k = int(p._ep_shard[r]), int(p._ep_index[r])
                n = int(p._ep_len[r])
                try:
                    g = p._group(s, k)
                    frames = g["obs/frames"][()]
                    st = {key: g[key][()] for key in (*STATE_KEYS, *TARGET_KEYS, TRUE_POSE_KEY)}
                except Exception as e:  # noqa: BLE001 - name the damaged episode
                    raise CorruptShardError(
                        f"{p.paths[s]}, episode {k}: cannot be read ({type(e).__name__}: {e})"
                    ) from e
                if frames.shape[0] < n + 2 or frames.shape[2:] != tuple(shape):
                    raise CorruptShardError(
                        f"{p.paths[s]}, episode {k}: obs/frames holds {frames.shape}, "
                        f"expected at least {n + 2} frames of {tuple(shape)}"
                    )
                m = min(frames.shape[0], n + 3)
                self.frames[pos : pos + m] = frames[:m]
                frame_start[j][r], state_start[j][r] = pos, spos
                pos += n + 3
                spos += n
                for name, keys in FIELDS.items():
                    # as ThrowWindows.__getitem__: each array cast to float32, then joined
                    fields[name].append(
                        np.concatenate([st[key][:n].astype(np.float32) for key in keys], axis=1)
                    )
                fields.setdefault("episode", []).append(np.full(n, k, dtype=np.int64))
                fields.setdefault("t", []).append(np.arange(n, dtype=np.int64))
        self.fields = {
            k: np.concatenate(v) if v else np.zeros((0, 3), np.float32) for k, v in fields.items()
        }
        # per sample: its first frame's row and its state row
        local = flat - offsets[part]
        self._frame = np.empty(len(flat), dtype=np.int64)
        self._state = np.empty(len(flat), dtype=np.int64)
        for j, p in enumerate(parts):
            sel = np.flatnonzero(part == j)
            rr, t = p._row[local[sel]], p._t[local[sel]].astype(np.int64)
            self._frame[sel] = frame_start[j][rr] + t
            self._state[sel] = state_start[j][rr] + t

    def __len__(self) -> int:
        return len(self._frame)

    @property
    def nbytes(self) -> int:
        return int(self.frames.nbytes + sum(a.nbytes for a in self.fields.values()))

    def batch(self, positions: Sequence[int] | np.ndarray) -> dict[str, torch.Tensor]:
        """The collated batch of windows ``positions`` (as ``default_collate`` of the
        ``ThrowWindows`` samples)."""
        pos = np.asarray(positions, dtype=np.int64)
        rows = self._frame[pos][:, None] + np.arange(3)
        f = self.frames[rows]  # (B, 3, 3, H, W)
        out = {"frames": torch.from_numpy(f.reshape(len(pos), -1, *f.shape[3:]))}
        srow = self._state[pos]
        for k, v in self.fields.items():
            out[k] = torch.from_numpy(v[srow])
        return out

    def batches(self, batch_size: int, max_batches: int | None = None) -> Iterator[dict]:
        """Consecutive batches in order (the last may be short), as a ``DataLoader`` with
        ``shuffle=False``."""
        n = len(self)
        for i, a in enumerate(range(0, n, batch_size)):
            if max_batches is not None and i >= max_batches:
                return
            yield self.batch(np.arange(a, min(a + batch_size, n)))


def frame_bytes(ds: Dataset) -> int:
    """The bytes the frames of all of ``ds``'s episodes take decoded."""
    parts, _ = _parts(ds)
    total = 0
    for p in parts:
        if not len(p):
            continue
        per = 3 * int(np.prod(p[0]["frames"].shape[1:]))  # one RGB frame: 3 * H * W
        total += (int(p._ep_len.sum()) + 3 * p.num_episodes) * per
    return total


def cache_windows(
    ds: Dataset, samples: Sequence[int] | None = None, max_bytes: int | None = None
) -> WindowCache | None:
    """A :class:`WindowCache` of ``ds`` (or of its windows ``samples``), or ``None`` when
    its frames would take more than ``max_bytes`` (default :data:`MAX_BYTES`)."""
    try:
        _parts(ds)
    except (TypeError, ValueError):
        return None
    if frame_bytes(ds) > (MAX_BYTES if max_bytes is None else max_bytes):
        return None
    return WindowCache(ds, samples)


class CachedLoader:
    """Re-iterable consecutive batches of a :class:`WindowCache` (a stand-in for a
    ``DataLoader(shuffle=False)`` that validation loops over more than once)."""

    def __init__(self, cache: WindowCache, batch_size: int):
        self.cache, self.batch_size = cache, batch_size

    def __iter__(self) -> Iterator[dict]:
        return self.cache.batches(self.batch_size)
