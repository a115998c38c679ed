"""Recorded episodes as a robomimic dataset (HDF5, robomimic's documented layout)::

    data                 attrs: total (decisions in all), env_args (JSON: robomimic's env
                         metadata: env_name vreact/DroneCatch-v0, type 2 = gym, env_kwargs:
                         the env config the episodes were recorded with)
    data/demo_{k}        episode k of the split; attrs: num_samples (T) and the recording's
                         attributes (throw_id, category, termination_reason, seeds, throw JSON, ...)
        obs/ego_image    (T, H, W, 3) uint8: the latest ego frame when actions[t] was chosen
        obs/<state>      (T, D): the state at decision t (camera, drone_pos_dr, ... as in
                         the shards; see vreact.data.shards), float64 unless noted
        next_obs/...     the same one decision later
        actions          (T, 5) float32; rewards (T,) float64; dones (T,) int64
    mask/train, mask/valid   the demo names of each split (every k-th episode is valid)

Load it with robomimic: initialise ``ObsUtils`` with ``ego_image`` as an ``rgb`` key and the
states as ``low_dim``, then ``robomimic.utils.dataset.SequenceDataset(path, obs_keys, ...,
filter_by_attribute="train")``; ``frame_stack=3`` gives the env's 3-frame window.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from vreact import ENV_ID
from vreact.export.episodes import dataset_config, episode_indices, iter_episodes, valid_episodes

IMAGE_KEY = "ego_image"
ROBOMIMIC_GYM_TYPE = 2  # robomimic.envs.env_base.EnvType.GYM_TYPE


def env_args(config: dict) -> dict:
    """robomimic's env metadata for a dataset recorded with ``config``."""
    return {"env_name": ENV_ID, "type": ROBOMIMIC_GYM_TYPE, "env_kwargs": config["env_config"]}


def export_robomimic(data: str | Path, out: str | Path, valid_fraction: float = 0.1) -> Path:
    """Write the episodes of ``data`` (``vreact generate --out``) to the HDF5 file ``out``
    (written beside it, then renamed: a killed export leaves no half file)."""
    import h5py

    out = Path(out)
    config = dataset_config(data)
    indices = [e[0] for e in episode_indices(data)]
    valid = valid_episodes(indices, valid_fraction)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".partial")
    total, names = 0, {"train": [], "valid": []}
    with h5py.File(tmp, "w") as f:
        grp = f.create_group("data")
        for ep in iter_episodes(data):
            name = f"demo_{ep.index}"
            g = grp.create_group(name)
            _write_obs(g, "obs", ep, slice(0, -1))
            _write_obs(g, "next_obs", ep, slice(1, None))
            g.create_dataset("actions", data=ep.actions)
            g.create_dataset("rewards", data=ep.rewards)
            g.create_dataset("dones", data=ep.dones.astype(np.int64))
            g.attrs["num_samples"] = ep.length
            for k, v in ep.attrs.items():
                if k not in ("complete", "num_samples"):
                    g.attrs[k] = json.dumps(v) if isinstance(v, dict | list) else v
            total += ep.length
            names["valid" if ep.index in valid else "train"].append(name)
        grp.attrs["total"] = total
        grp.attrs["env_args"] = json.dumps(env_args(config))
        grp.attrs["vreact_config"] = json.dumps(config, sort_keys=True)
        mask = f.create_group("mask")
        for split, demos in names.items():
            mask.create_dataset(split, data=np.array(demos, dtype="S"))
    tmp.replace(out)
    return out


def _write_obs(g, prefix: str, ep, rows: slice) -> None:
    frames = ep.frames[rows]
    g.create_dataset(
        f"{prefix}/{IMAGE_KEY}",
        data=frames,
        chunks=(min(16, len(frames)), *frames.shape[1:]),
        compression="gzip",
        compression_opts=4,
    )
    for k, a in ep.states.items():
        a = a[rows]
        g.create_dataset(f"{prefix}/{k}", data=a.reshape(a.shape[0], -1))
