"""What each experiment preset fixes (``cpu``, ``paper``), and the settings of one run:
the preset's, overridden from the command (and recorded in experiment.json)."""

from __future__ import annotations

import copy
from typing import Any

from vreact.configs import PRESET_NAMES, presets
from vreact.task.splits import run_counts

# What each preset fixes (vreact.configs.presets). Overridable from cfg (in experiment.json).
PRESET_SETTINGS: dict[str, dict[str, Any]] = presets.EXPERIMENT
SETTING_KEYS = tuple(PRESET_SETTINGS["cpu"])
DEFAULT_FORECAST_DATA = presets.EXPERIMENT_FORECAST_DATA
__all__ = [
    "DEFAULT_FORECAST_DATA",
    "PRESET_NAMES",
    "PRESET_SETTINGS",
    "SETTING_KEYS",
    "resolve_settings",
]


def resolve_settings(preset: str, cfg: dict) -> dict:
    """The preset's settings with the ones ``cfg`` sets, checked."""
    settings = copy.deepcopy(PRESET_SETTINGS[preset])
    for key in SETTING_KEYS:
        if cfg.get(key) is not None:
            if key == "retrain_options":
                for k in ("forecaster", "sampler"):
                    settings[key][k].update(cfg[key].get(k) or {})
            else:
                settings[key] = cfg[key]
    from vreact import checks
    from vreact.config import IMAGE_SIZE_RANGE

    run_counts("test", settings["episodes"])
    checks.count(settings["image_size"], "image_size", *IMAGE_SIZE_RANGE, " px")
    checks.count(settings["n_samples"], "n_samples", 1)
    checks.planner_memory(settings["n_samples"], 3, "n_samples")
    run_counts("train", settings["train_episodes"], flag="train_episodes")
    run_counts("val", settings["val_episodes"], flag="val_episodes")
    return settings
