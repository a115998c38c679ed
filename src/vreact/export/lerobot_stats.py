"""The statistics of a LeRobot export (meta/stats.json and each episode's ``stats/...``
columns), as lerobot's writer computes them: min, max, mean, std, the quantiles q01 ... q99
and the count per feature; images per channel in [0, 1]."""

from __future__ import annotations

import numpy as np

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)  # stats q01 ... q99, as lerobot's writer


class Stats:
    """Per-feature min, max, mean, std, quantiles and count, per episode and over all
    episodes (the quantiles of all episodes: the count-weighted mean of the episodes', as
    lerobot aggregates them)."""

    def __init__(self, video_key: str):
        self.video_key = video_key
        self.parts: dict[str, list[tuple[int, dict]]] = {}

    def add(self, ep, table) -> dict:
        """Add an episode (:class:`vreact.export.episodes.Episode` and its data table);
        its stats, JSON-ready."""
        vectors = ("observation.state", "observation.environment_state", "action")
        scalars = ("next.reward", "next.done", "timestamp", "frame_index", "episode_index")
        scalars += ("index", "task_index")
        arrays = {k: np.stack(table.column(k).to_numpy(zero_copy_only=False)) for k in vectors}
        for k in scalars:
            arrays[k] = table.column(k).to_numpy(zero_copy_only=False).reshape(-1, 1)
        arrays[self.video_key] = ep.frames[:-1].reshape(-1, 3) / 255.0
        out = {}
        for k, a in arrays.items():
            st = _describe(a.astype(np.float64))
            self.parts.setdefault(k, []).append((a.shape[0], st))
            out[k] = _fmt(st, k == self.video_key)
            if a.dtype.kind in "bi":  # the writer's episode min / max keep bool and int
                out[k]["min"], out[k]["max"] = a.min(0).tolist(), a.max(0).tolist()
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
            out[key] = _fmt(st, key == self.video_key)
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
