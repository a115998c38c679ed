"""``vreact export``: recorded episodes (``vreact generate``'s HDF5 shards) in the formats
other tools read: robomimic's HDF5 (:mod:`vreact.export.robomimic`) and a LeRobot dataset
(:mod:`vreact.export.lerobot`). The episodes are read by :mod:`vreact.export.episodes`,
which also aligns each frame with the action taken on it."""

from __future__ import annotations

from pathlib import Path

from vreact.errors import UsageError

FORMATS = ("robomimic", "lerobot")


def main(cfg: dict) -> Path:
    """Export ``cfg["data"]`` (a ``vreact generate`` directory) to ``cfg["out"]`` in
    ``cfg["format"]``; returns what was written."""
    fmt = cfg.get("format")
    if fmt not in FORMATS:
        raise UsageError(f"unknown export format {fmt!r}; allowed: {', '.join(FORMATS)}")
    valid = float(cfg.get("valid_fraction", 0.1))
    if not 0.0 <= valid < 1.0:
        raise UsageError(f"--valid-fraction must be in [0, 1), got {valid}")
    out = Path(cfg["out"])
    if out.exists() and not cfg.get("overwrite", False):
        raise UsageError(f"{out} exists; remove it or pass --overwrite")
    if fmt == "robomimic":
        from vreact.export.robomimic import export_robomimic

        path = export_robomimic(cfg["data"], out, valid_fraction=valid)
    else:
        from vreact.export.lerobot import export_lerobot

        path = export_lerobot(cfg["data"], out, valid_fraction=valid)
    print(f"wrote {path}")
    return path
