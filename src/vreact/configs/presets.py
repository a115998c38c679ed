"""The named presets, as data: ``cpu`` (the default: small frames and a small CNN, sized for
a 2-core CPU) and ``paper`` (the paper's 300 px frames, MobileNetV2, its optimizers and
counts: for a GPU).

Each job's entry holds what the preset changes from that job config's field defaults
(:mod:`vreact.configs`); a value given explicitly (Python or command line) wins over the
preset. :func:`preset_values` is how every trainer and ``vreact experiment`` reads them.
"""

from __future__ import annotations

from typing import Any

from vreact.errors import UsageError

PRESET_NAMES = ("cpu", "paper")

# ``vreact train forecaster`` (TrainConfig). paper: SGD lr 0.1 (momentum 0.9) / 10 every
# 15K iterations, batch 128, MobileNetV2, 300 px, the paper's world-frame heads. cpu: what
# trained best here (docs/results.md): Adam with cosine decay, the small CNN, 64 px and the
# ``ray`` heads.
FORECASTER: dict[str, dict[str, Any]] = {
    "cpu": {"frame": "ray", "iterations": 4000, "val_every": 500},
    "paper": {
        "iterations": 45000,
        "batch_size": 128,
        "lr": 0.1,
        "optimizer": "sgd",
        "backbone": "mobilenet_v2",
        "image_size": 300,
        "val_every": 1000,
    },
}

# ``vreact train sampler`` (SamplerTrainConfig). paper: the release's Adam 1e-4, entropy 0.5,
# no imitation; cpu: imitation of a larger uniform search (docs/results.md).
SAMPLER: dict[str, dict[str, Any]] = {
    "paper": {
        "lr": 1e-4,
        "entropy_weight": 0.5,
        "imitation_weight": 0.0,
        "updates": 5000,
        "episodes_per_update": 16,
        "workers": 16,
        "val_episodes": 500,
        "val_every": 100,
    },
    "cpu": {
        "lr": 1e-3,
        "epochs": 4,
        "entropy_weight": 0.001,
        "imitation_weight": 1.0,
        "updates": 150,
        "episodes_per_update": 16,
        "workers": 2,
        "val_episodes": 100,
        "val_every": 25,
    },
}

# ``vreact train modelfree`` (ModelFreeConfig). cpu: its field defaults (small CNN, 64 px, 2
# envs, 300K env steps); paper: MobileNetV2, 300 px, 16 envs, 12M env steps (a2c keeps its
# default lr, the paper's 7e-4).
MODELFREE: dict[str, dict[str, Any]] = {
    "cpu": {},
    "paper": {
        "backbone": "mobilenet_v2",
        "image_size": 300,
        "n_envs": 16,
        "total_timesteps": 12_000_000,
        "checkpoint_every": 200_000,
    },
}

# ``vreact experiment``: the settings of every cell (vreact.experiments).
EXPERIMENT: dict[str, dict[str, Any]] = {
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
# forecast-error: the recordings it reads when --data is not given (None: it records test
# scenes for that purpose only, record_episodes of them, into OUT/data/forecast-test)
EXPERIMENT_FORECAST_DATA = {"cpu": None, "paper": None}

JOBS = {
    "forecaster": FORECASTER,
    "sampler": SAMPLER,
    "modelfree": MODELFREE,
    "experiment": EXPERIMENT,
}


def check_preset(preset: str) -> str:
    if preset not in PRESET_NAMES:
        raise UsageError(f"unknown preset {preset!r}; allowed: {', '.join(PRESET_NAMES)}")
    return preset


def preset_values(job: str, preset: str) -> dict[str, Any]:
    """What preset ``preset`` sets for ``job`` (forecaster, sampler, modelfree, experiment),
    a fresh copy."""
    import copy

    return copy.deepcopy(JOBS[job][check_preset(preset)])
