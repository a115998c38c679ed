"""The cpp-kf baseline's filter statistics from recordings (data/kf_stats.py)."""

from __future__ import annotations

import numpy as np
import pytest
from datahelpers import EPISODES

from vreact.agents.learned import KF_MEASUREMENT_VAR
from vreact.data import shards
from vreact.data.kf_stats import kf_statistics


def test_kf_statistics_are_the_recorded_displacements(reference):
    steps = []
    for path in shards.shard_paths(reference):
        with shards.open_shard(path, "r") as f:
            for name in f["data"]:
                steps.append(np.diff(f["data"][name]["obs/object_pos"][()], axis=0))
    d = np.concatenate(steps)
    s = kf_statistics(str(reference))
    assert s["steps"] == len(d) > EPISODES
    assert s["mean_displacement"] == pytest.approx(d.mean(axis=0).tolist())
    assert s["process_std"] == pytest.approx(float(d.std(axis=0).mean())) and s["process_std"] > 0
    assert s["measurement_var"] == KF_MEASUREMENT_VAR
    assert kf_statistics(str(reference), max_episodes=1)["steps"] < s["steps"]
