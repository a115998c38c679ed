"""The configs of the dataset jobs ``vreact generate`` and ``vreact stats`` (fields, help
and defaults: the command line is generated from them, see :mod:`vreact.configs`)."""

from __future__ import annotations

from dataclasses import dataclass

from vreact.agents.options import PlannerOptions
from vreact.configs import arg, backend_arg, ray_address_arg
from vreact.data.mix import POLICIES

DEFAULT_MIN_FREE_MB = 1024  # MB: generate stops when the disk has less free space


@dataclass(frozen=True)
class GenerateConfig:
    """record episodes (frames + states) into HDF5 shards (parallel, resumable)

    Record episodes k = 0..K-1 of a split (throw k of the split in the throw table) into
    OUT/shard_{w}.h5, one shard per worker. Rerunning the same command resumes; a different
    config is refused."""

    out: str = arg(help="dataset directory (resumed if it exists)")
    split: str = arg("train", choices=("train", "val", "test"))
    episodes: int = arg(100, "K: the first K throws of the split")
    policy: str = arg("mixed", "behavior policy (default mixed, see below)", choices=POLICIES)
    workers: int = arg(1, "parallel recorders (1: in-process)")
    batch_size: int | None = arg(
        None,
        "learner policy: episodes each worker steps in lockstep (one batched forecaster "
        "forward per step; the same results for any value; default 8)",
    )
    seed: int = arg(0, "env and policy seeds of every episode")
    image_size: int | None = arg(
        None, "ego frame size (px; default 64; the learner policy: its forecaster's)"
    )
    n_samples: int = arg(PlannerOptions.n_samples, "oracle MPC N")
    horizon: int = arg(PlannerOptions.horizon, "oracle MPC H")
    forecaster: str | None = arg(None, "forecaster run the learner policy flies")
    camera_offset_deg: float | None = arg(
        None, "mixed policy: std (deg) of the camera's angular offset from the object"
    )
    movement_noise: float = arg(0.0)
    categories: str | None = arg(None, "only these (comma list, seen, unseen)")
    table: str | None = arg(None, "throw table parquet (default: canonical)")
    backend: str = backend_arg()
    ray_address: str | None = ray_address_arg()
    min_free_mb: float = arg(
        DEFAULT_MIN_FREE_MB, "stop when the disk has less free space than this (MB)"
    )
    repair: bool = arg(False, "set damaged shards/episodes aside")
    verify: bool = arg(False, "check every array's CRC on resume")
    progress: bool = arg(True, flag="--no-progress")


@dataclass(frozen=True)
class StatsConfig:
    """per-category dataset statistics (text + PNG plots)"""

    dir: str = arg(help="dataset directory (vreact generate --out)", positional=True)
    out: str | None = arg(None, "where to write the PNGs (default: DIR/stats)")
