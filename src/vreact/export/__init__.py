"""``vreact export``: recorded episodes (``vreact generate``'s HDF5 shards) in the formats
other tools read: robomimic's HDF5 (:mod:`vreact.export.robomimic`) and a LeRobot dataset
(:mod:`vreact.export.lerobot`). The episodes are read by :mod:`vreact.export.episodes`,
which also aligns each frame with the action taken on it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from vreact.configs import arg, from_dict
from vreact.errors import UsageError
from vreact.log import note

FORMATS = ("robomimic", "lerobot")


@dataclass(frozen=True)
class ExportConfig:
    """recorded episodes (vreact generate) as a robomimic HDF5 or a LeRobot dataset

    Export the HDF5 shards of `vreact generate` for other tools: robomimic (one HDF5 file:
    data/demo_N, mask/train and mask/valid, loads with robomimic's SequenceDataset) or
    lerobot (a LeRobot v3.0 dataset directory: meta/, parquet and 50 fps mp4 files that
    hold many episodes each, as lerobot's writer packs them; loads with lerobot's
    LeRobotDataset). Each frame is the one the drone saw when it chose the action beside
    it."""

    format: str = arg(choices=FORMATS, required=True)
    data: str = arg(help="dataset directory (vreact generate --out)", positional=True)
    out: str = arg(help="robomimic: the .hdf5 file; lerobot: a directory", positional=True)
    valid_fraction: float = arg(
        0.1, "share of episodes in the validation split (every k-th episode)"
    )
    overwrite: bool = arg(False, "replace OUT if it exists")
    data_file_mb: float = arg(
        100.0, "lerobot: size limit of one data parquet file, MB (lerobot's default 100)"
    )
    video_file_mb: float = arg(
        200.0, "lerobot: size limit of one video file, MB (lerobot's default 200)"
    )

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise UsageError(
                f"unknown export format {self.format!r}; allowed: {', '.join(FORMATS)}"
            )
        valid = float(self.valid_fraction)
        if not 0.0 <= valid < 1.0:
            raise UsageError(f"--valid-fraction must be in [0, 1), got {valid}")
        for name in ("data_file_mb", "video_file_mb"):
            v = float(getattr(self, name))
            if not (v > 0 and math.isfinite(v)):
                flag = "--" + name.replace("_", "-")
                raise UsageError(f"{flag} must be a size in MB > 0, got {v}")


def main(cfg: dict | ExportConfig) -> Path:
    """Export ``data`` (a ``vreact generate`` directory) to ``out`` in ``format``
    (:class:`ExportConfig`, or a dict of its fields); returns what was written."""
    c = from_dict(ExportConfig, cfg, "export")
    valid = float(c.valid_fraction)
    from vreact import checks

    out = checks.not_inside(checks.not_empty(c.out, "OUT"), {"DATA": c.data}, "OUT")
    cfg = {"data": c.data}
    fmt = c.format
    if out.exists() and not c.overwrite:
        raise UsageError(f"{out} exists; remove it or pass --overwrite")
    if out.exists():
        _check_replaceable(out, fmt)
    if fmt == "robomimic":  # the folder writable before anything is read (never a traceback)
        checks.out_dir(out.parent, f"OUT {out}: folder", create=False)
    else:
        checks.out_dir(out.parent if out.exists() else out, "OUT", create=False)
    if fmt == "robomimic":
        from vreact.export.robomimic import export_robomimic

        path = export_robomimic(cfg["data"], out, valid_fraction=valid)
    else:
        from vreact.export.lerobot import export_lerobot

        path = export_lerobot(
            cfg["data"],
            out,
            valid_fraction=valid,
            data_file_mb=float(c.data_file_mb),
            video_file_mb=float(c.video_file_mb),
        )
    note(f"wrote {path}")
    return path


def _check_replaceable(out: Path, fmt: str) -> None:
    """``--overwrite`` replaces only what an export of ``fmt`` writes: a robomimic (HDF5)
    file, or a LeRobot dataset folder (``meta/info.json``); never another kind of path."""
    if fmt == "robomimic" and not _is_hdf5(out):
        what = "a directory" if out.is_dir() else "a file that is not HDF5"
        raise UsageError(
            f"--overwrite: {out} is {what}, not a robomimic file; "
            "remove it or pick another OUT (e.g. OUT.hdf5)"
        )
    if fmt == "lerobot" and not (out / "meta" / "info.json").is_file():
        what = "a file" if out.is_file() else "a directory that holds no LeRobot dataset"
        raise UsageError(
            f"--overwrite: {out} is {what} (no meta/info.json), which a LeRobot export does "
            "not replace; remove it or pick another OUT"
        )


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"  # the first 8 bytes of an HDF5 file


def _is_hdf5(path: Path) -> bool:
    if not path.is_file():
        return False
    with open(path, "rb") as f:
        return f.read(len(HDF5_SIGNATURE)) == HDF5_SIGNATURE
