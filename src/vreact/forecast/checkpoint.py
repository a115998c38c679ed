"""Saving and loading forecaster weights safely: safetensors for the weights, JSON for the
config, ``torch.load(weights_only=True)`` for optimizer state."""

from __future__ import annotations

import json
import os
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from vreact.checks import HASH_KEY, check_finite, check_hash, record_hash
from vreact.errors import UsageError
from vreact.forecast.model import Forecaster, ForecasterConfig
from vreact.jobs import write_json

WEIGHTS, CONFIG = "forecaster.safetensors", "forecaster.json"


def save_forecaster(
    model: Forecaster, run_dir: str | Path, name: str = WEIGHTS, extra: dict | None = None
) -> Path:
    """Write the weights ``name`` (atomically) and record their sha256 in
    ``forecaster.json``; the main weights (``forecaster.safetensors``) also set the
    config's metadata (``extra``), other names (``last.safetensors``) only add their hash."""
    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    tmp = run / f".{name}.tmp"
    save_file({k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}, str(tmp))
    os.replace(tmp, run / name)
    old = {}
    if (run / CONFIG).is_file():
        try:
            old = json.loads((run / CONFIG).read_text())
        except ValueError:
            old = {}
    if name == WEIGHTS or not isinstance(old, dict) or "model" not in old:
        meta = {"model": model.cfg.to_dict(), **(extra or {})}
        if isinstance(old, dict) and isinstance(old.get(HASH_KEY), dict):
            meta[HASH_KEY] = old[HASH_KEY]
    else:
        meta = old
    write_json(run / CONFIG, record_hash(meta, run / name))
    return run / name


def load_forecaster(run_dir: str | Path, name: str = WEIGHTS, device: str = "cpu") -> Forecaster:
    """The forecaster saved in ``run_dir`` (a training run or a shipped checkpoint folder).
    Refuses, naming the file: a missing or damaged config, weights whose sha256 differs
    from the one the config records, weights holding NaN/inf, weights of another shape."""
    run = Path(run_dir)
    cfg_path, w_path = run / CONFIG, run / name
    if not run.is_dir():
        raise FileNotFoundError(
            f"no forecaster run at {run} (not a directory); train one with "
            f"`vreact train forecaster --data DIR --out {run}`"
        )
    for p in (cfg_path, w_path):
        if not p.is_file():
            raise FileNotFoundError(
                f"{run} is not a finished forecaster run: {p} is missing; pass one, or "
                "train one into a new folder with "
                "`vreact train forecaster --data DIR --out NEW_DIR`"
            )
    try:
        meta = json.loads(cfg_path.read_text())
        cfg = ForecasterConfig.from_dict(meta["model"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise UsageError(
            f"corrupt forecaster config {cfg_path}: {e}; retrain or restore the file"
        ) from e
    model = Forecaster(cfg)
    try:
        state = load_file(str(w_path), device=device)
    except (SafetensorError, OSError) as e:
        raise UsageError(
            f"corrupt forecaster weights {w_path}: {e}; retrain or restore the file"
        ) from e
    check_finite(state, w_path)  # NaN/inf first: the more telling error
    check_hash(w_path, meta, cfg_path)
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise UsageError(
            f"forecaster weights {w_path} do not match its config ({cfg.backbone}, heads "
            f"{cfg.heads}): missing {missing[:3]}, unexpected {unexpected[:3]}"
        )
    return model.to(device).eval()


def load_training_state(path: str | Path) -> dict:
    return torch.load(path, map_location="cpu", weights_only=True)
