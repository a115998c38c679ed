"""Paths in records that travel: a record (config.json, cell.json, experiment.json, a
retrain step's marker) never holds an absolute path of the machine that wrote it.

A model run is recorded as ``checkpoints/NAME`` when it is a shipped checkpoint (found again
in this checkout's or this installation's ``checkpoints/``), else relative to the directory
of the record (``../models/default/forecaster`` in a cell's config.json, ``models/...`` in
experiment.json). :func:`record_path` writes such a path, :func:`load_path` finds the run
again; old records holding absolute paths are still read (:func:`load_path` relocates a
missing ``.../checkpoints/NAME`` or ``.../models/...``)."""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any

SHIPPED = "checkpoints"  # the prefix of a shipped checkpoint in a record
# the prefix of a published retrained model in a record (this checkout's models/retrained:
# a packed cell's model, found again by the check's replay; vreact.report.pack)
PUBLISHED = ("models", "retrained")


def checkpoints_dir() -> Path:
    """The shipped checkpoints: package data ``vreact/checkpoints`` of an installed wheel,
    else ``checkpoints/`` of the source checkout (as :func:`vreact.agents.shipped_checkpoints`)."""
    packaged = resources.files("vreact").joinpath("checkpoints")
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(__file__).resolve().parents[3] / "checkpoints"


def published_dir() -> Path:
    """The published retrained models: ``models/retrained`` of the source checkout (an
    installed wheel has none)."""
    return Path(__file__).resolve().parents[3].joinpath(*PUBLISHED)


def _under(path: Path, root: Path) -> Path | None:
    try:
        return path.relative_to(root)
    except ValueError:
        return None


def record_path(path: str | Path, base: str | Path) -> str:
    """``path`` as a record in directory ``base`` keeps it: ``checkpoints/NAME`` for a
    shipped checkpoint, else relative to ``base`` (POSIX separators)."""
    p = Path(path).resolve()
    rel = _under(p, checkpoints_dir().resolve())
    if rel is not None:
        return Path(SHIPPED, rel).as_posix()
    return Path(os.path.relpath(p, Path(base).resolve())).as_posix()


def load_path(recorded: str | Path, base: str | Path | None = None) -> Path:
    """The run a record in directory ``base`` names: ``checkpoints/NAME`` in the shipped
    checkpoints, ``models/retrained/...`` in this checkout's published models, a relative
    path under ``base``; an absolute path (old records) as it is
    when it exists, else relocated by its last ``checkpoints`` or ``models`` folder."""
    p = Path(recorded)
    if not p.is_absolute():
        if p.parts[:2] == PUBLISHED:
            published = published_dir().joinpath(*p.parts[2:])
            if published.exists() or base is None:
                return published
        if p.parts and p.parts[0] == SHIPPED:
            shipped = checkpoints_dir().joinpath(*p.parts[1:])
            if shipped.exists() or base is None:
                return shipped
        return (Path(base) / p) if base is not None else p
    if p.exists():
        return p
    parts = p.parts
    for anchor, root, keep in (("checkpoints", checkpoints_dir(), False), ("models", base, True)):
        if root is None or anchor not in parts:
            continue
        i = len(parts) - 1 - parts[::-1].index(anchor)
        cand = Path(root, *parts[i if keep else i + 1 :])
        if cand.exists():
            return cand
    return p


def portable(obj: Any, base: str | Path) -> Any:
    """A JSON record with every absolute path string under ``base``, the shipped checkpoints
    or the repository (``runs/data/...``) rewritten as :func:`record_path` writes it; other
    values unchanged."""
    base = Path(base).resolve()
    ship = checkpoints_dir().resolve()
    roots = (ship, base, ship.parent)  # the shipped checkpoints, base, the repository
    if isinstance(obj, dict):
        return {
            (portable(k, base) if isinstance(k, str) else k): portable(v, base)
            for k, v in obj.items()
        }
    if isinstance(obj, list | tuple):
        return [portable(v, base) for v in obj]
    if isinstance(obj, str) and obj.startswith("/"):
        p = Path(obj)
        if any(_under(p, r) is not None for r in roots):
            return record_path(p, base)
    return obj


def absolute_paths(obj: Any, where: str = "") -> list[str]:
    """The strings of a JSON record that are absolute paths (``where`` names each)."""
    found: list[str] = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            found += absolute_paths(v, f"{where}.{k}" if where else str(k))
    elif isinstance(obj, list | tuple):
        for i, v in enumerate(obj):
            found += absolute_paths(v, f"{where}[{i}]")
    elif isinstance(obj, str) and obj.startswith("/") and len(Path(obj).parts) > 2:
        found.append(f"{where}: {obj}")
    return found
