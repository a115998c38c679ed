"""Typed, validated configuration and the named presets (``cpu`` default, ``paper``).

A preset is a YAML file under ``vreact/presets/`` that loads into these dataclasses; any
field can be overridden from Python or the command line. Validation happens at
construction, so a bad value fails early with the allowed range in the message.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

CAMERA_MODES = ("agent", "fixed", "oracle")
IMAGE_SIZE_RANGE = (16, 480)  # px (the offscreen framebuffer is 640 x 480)


@dataclass(frozen=True)
class EnvConfig:
    """Arguments of :class:`vreact.env.DroneCatchEnv` (see its docstring)."""

    split: str = "train"
    image_size: int = 64  # px, square ego frames
    camera_mode: str = "agent"
    mobility: float = 1.0  # fraction of the maximum acceleration (25 m/s^2)
    movement_noise: float = 0.0  # m, std of the Gaussian displacement added per step
    proprioception: bool = False
    categories: tuple[str, ...] | None = None  # None: all 20
    launch_tau: float = 0.03  # s, launcher force duration (force-to-velocity model)

    def __post_init__(self) -> None:
        from vreact.task.splits import SPLITS, resolve_categories

        if self.split not in SPLITS:
            raise ValueError(f"unknown split {self.split!r}; allowed: {', '.join(SPLITS)}")
        lo, hi = IMAGE_SIZE_RANGE
        if (
            isinstance(self.image_size, bool)
            or not isinstance(self.image_size, int)
            or not lo <= self.image_size <= hi
        ):
            raise ValueError(
                f"image_size must be an integer in [{lo}, {hi}] px, got {self.image_size!r}"
            )
        if self.camera_mode not in CAMERA_MODES:
            raise ValueError(
                f"unknown camera_mode {self.camera_mode!r}; allowed: {', '.join(CAMERA_MODES)}"
            )
        if not (
            isinstance(self.mobility, int | float)
            and math.isfinite(self.mobility)
            and 0 < self.mobility <= 1
        ):
            raise ValueError(f"mobility must be in (0, 1], got {self.mobility!r}")
        if not (
            isinstance(self.movement_noise, int | float)
            and math.isfinite(self.movement_noise)
            and self.movement_noise >= 0
        ):
            raise ValueError(
                f"movement_noise must be a finite std >= 0 (m), got {self.movement_noise!r}"
            )
        if not (
            isinstance(self.launch_tau, int | float)
            and math.isfinite(self.launch_tau)
            and 0 < self.launch_tau <= 1
        ):
            raise ValueError(f"launch_tau must be in (0, 1] s, got {self.launch_tau!r}")
        if not isinstance(self.proprioception, bool | np.bool_):
            raise ValueError(f"proprioception must be True or False, got {self.proprioception!r}")
        object.__setattr__(self, "proprioception", bool(self.proprioception))
        if self.categories is not None:
            object.__setattr__(self, "categories", resolve_categories(self.categories))


@dataclass(frozen=True)
class Preset:
    name: str
    env: EnvConfig = field(default_factory=EnvConfig)
    backbone: str = "small_cnn"


PRESETS = ("cpu", "paper")


def _from_dict(cls, d: dict[str, Any], where: str):
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = set(d) - known
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)}; allowed: {sorted(known)}")
    if "categories" in d and isinstance(d["categories"], list):
        d = {**d, "categories": tuple(d["categories"])}
    return cls(**d)


def load_preset(name_or_path: str = "cpu") -> Preset:
    """A named preset (``cpu``, ``paper``) or a YAML file with the same layout."""
    if name_or_path in PRESETS:
        text = resources.files("vreact.presets").joinpath(f"{name_or_path}.yaml").read_text()
        where = f"preset {name_or_path}"
    else:
        path = Path(name_or_path)
        if not path.is_file():
            raise ValueError(
                f"unknown preset {name_or_path!r}: not one of {PRESETS} and no such file"
            )
        text, where = path.read_text(), str(path)
    try:
        raw = yaml.safe_load(text) or {}
    except yaml.YAMLError as e:
        raise ValueError(
            f"{where}: malformed YAML ({e}); fix the file or use a named preset"
        ) from e
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a mapping at the top level, got {type(raw).__name__}")
    env_raw = raw.pop("env", {}) or {}
    if not isinstance(env_raw, dict):
        raise ValueError(f"{where}: 'env' must be a mapping of EnvConfig fields, got {env_raw!r}")
    env = _from_dict(EnvConfig, env_raw, f"{where} [env]")
    return _from_dict(
        Preset, {"name": raw.pop("name", str(name_or_path)), "env": env, **raw}, where
    )
