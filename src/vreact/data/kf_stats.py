"""The cpp-kf baseline's Kalman-filter statistics, measured on training recordings.

Writes nothing itself; the CPP run directory keeps the result as ``kf.json``
(:data:`vreact.agents.learned.KF_STATS`), which the ``cpp-kf`` agent reads. Lives in data/
because it reads shards: agents/ never imports data/.
"""

from __future__ import annotations

import numpy as np

from vreact.agents.learned import KF_MEASUREMENT_VAR
from vreact.data import shards


def kf_statistics(data_dir: str, max_episodes: int = 2000) -> dict:
    """The cpp-kf filter's parameters from training recordings (REFERENCE.md): the average
    per-step displacement of the object (m) and the std of the displacements (m per step),
    which sets the process noise."""
    steps = []
    for path in shards.shard_paths(data_dir):
        with shards.open_shard(path, "r") as f:
            for name in list(f["data"])[:max_episodes]:
                pos = f["data"][name]["obs/object_pos"][()]
                steps.append(np.diff(pos, axis=0))
    d = np.concatenate(steps)
    return {
        "mean_displacement": d.mean(axis=0).tolist(),
        "process_std": float(d.std(axis=0).mean()),
        "measurement_var": KF_MEASUREMENT_VAR,
        "steps": int(len(d)),
        "data": str(data_dir),
    }
