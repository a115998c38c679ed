"""Helpers of the dataset tests: tiny, fast generation settings (16 px frames, a
32-sample planner) and readers that compare whole datasets episode by episode."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np

from vreact.data import generate as gen
from vreact.data import shards

FAST = {"image_size": 16, "n_samples": 32, "progress": False}
SPLIT, EPISODES = "val", 6


def run_gen(out, episodes=EPISODES, split=SPLIT, policy="mixed", **kw):
    return gen.generate(split, episodes, policy, out=out, **{**FAST, **kw})


def dataset_content(out: Path) -> dict[int, dict]:
    """{episode: {"attrs": ..., array name: array}} over every shard (complete groups)."""
    content = {}
    for path in shards.shard_paths(out):
        with h5py.File(path, "r") as f:
            for g in f["data"].values():
                if not g.attrs.get("complete", False):
                    continue
                k = int(g.attrs["episode"])
                assert k not in content, f"episode {k} twice"
                attrs = {a: g.attrs[a] for a in g.attrs if a != "complete"}
                content[k] = {"attrs": json.dumps({a: str(v) for a, v in attrs.items()})}
                content[k].update(shards.read_episode(g))
    return content


def assert_same_content(a: Path, b: Path) -> None:
    ca, cb = dataset_content(a), dataset_content(b)
    assert sorted(ca) == sorted(cb)
    for k in ca:
        assert ca[k].keys() == cb[k].keys()
        for key in ca[k]:
            if isinstance(ca[k][key], np.ndarray):
                np.testing.assert_array_equal(ca[k][key], cb[k][key], err_msg=f"{k} {key}")
            else:
                assert ca[k][key] == cb[k][key], (k, key)
