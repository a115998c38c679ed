"""Saving and loading forecaster weights safely: safetensors for the weights, JSON for the
config, ``torch.load(weights_only=True)`` for optimizer state."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from vreact.forecast.model import Forecaster, ForecasterConfig

WEIGHTS, CONFIG = "forecaster.safetensors", "forecaster.json"


def save_forecaster(
    model: Forecaster, run_dir: str | Path, name: str = WEIGHTS, extra: dict | None = None
) -> Path:
    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    tmp = run / f".{name}.tmp"
    save_file({k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}, str(tmp))
    tmp.replace(run / name)
    (run / CONFIG).write_text(json.dumps({"model": model.cfg.to_dict(), **(extra or {})}, indent=2))
    return run / name


def load_forecaster(run_dir: str | Path, name: str = WEIGHTS, device: str = "cpu") -> Forecaster:
    """The forecaster saved in ``run_dir`` (a training run or a shipped checkpoint folder)."""
    run = Path(run_dir)
    cfg_path, w_path = run / CONFIG, run / name
    for p in (cfg_path, w_path):
        if not p.is_file():
            raise FileNotFoundError(
                f"forecaster checkpoint incomplete: {p} is missing; train one with "
                f"`vreact train forecaster --data DIR --out {run}`"
            )
    try:
        meta = json.loads(cfg_path.read_text())
        cfg = ForecasterConfig.from_dict(meta["model"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise ValueError(
            f"corrupt forecaster config {cfg_path}: {e}; retrain or restore the file"
        ) from e
    model = Forecaster(cfg)
    try:
        state = load_file(str(w_path), device=device)
    except (SafetensorError, OSError) as e:
        raise ValueError(
            f"corrupt forecaster weights {w_path}: {e}; retrain or restore the file"
        ) from e
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise ValueError(
            f"forecaster weights {w_path} do not match its config ({cfg.backbone}, heads "
            f"{cfg.heads}): missing {missing[:3]}, unexpected {unexpected[:3]}"
        )
    return model.to(device).eval()


def load_training_state(path: str | Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)
