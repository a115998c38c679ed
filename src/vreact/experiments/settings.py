"""What each experiment preset fixes (``cpu``, ``paper``), and the settings of one run:
the preset's, overridden from the command (and recorded in experiment.json)."""

from __future__ import annotations

import copy
from typing import Any

from vreact.task.splits import run_counts

PRESET_NAMES = ("cpu", "paper")

# What each preset fixes. Overridable from cfg (recorded in experiment.json).
PRESET_SETTINGS: dict[str, dict[str, Any]] = {
    "cpu": {
        "episodes": 500,
        "image_size": 64,
        "n_samples": 1000,
        "seed": 0,
        "record_episodes": 200,  # forecast-error test recording, when none is given
        "forecast_max_samples": 4000,
        "train_episodes": 2000,  # --retrain: recorded training episodes per condition
        "val_episodes": 300,
        "retrain_options": {"forecaster": {}, "sampler": {}},  # extra trainer options
        "train_camera_offset_deg": 12.0,  # --retrain: as the shipped models' recordings
    },
    "paper": {
        "episodes": 5000,
        "image_size": 300,
        "n_samples": 100000,
        "seed": 0,
        "record_episodes": 1000,
        "forecast_max_samples": None,
        "train_episodes": 20000,
        "val_episodes": 5000,
        "retrain_options": {"forecaster": {}, "sampler": {}},
        "train_camera_offset_deg": 12.0,
    },
}
SETTING_KEYS = tuple(PRESET_SETTINGS["cpu"])
DEFAULT_FORECAST_DATA = {"cpu": "runs/data/val2", "paper": None}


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
