"""A learned correction to the ballistic rollout over the long horizon (issue 18).

The shipped forecaster's NME rollout (:mod:`vreact.forecast.nme`) is ballistic: it knows
nothing of drag (light objects: paper, candles, glass bottles), of collisions with the
furniture, or of its own state estimate's systematic errors. The *long head* is a small MLP
on what the frozen forecaster gives at one decision,

- its embedding ``r_t`` (``features``, 256),
- its state estimate (position, velocity, acceleration: 9) and visibility logit (1),
- the drone-state input it saw (dead-reckoned position, velocity, acceleration, camera
  pitch and yaw: 11) and the decision's step in the episode (over ``MAX_STEPS``: 1),

that predicts, for k = 1..H (H = 48, the rest of any flight), the *residual* of the true
object position at step t + k against the ballistic rollout (m), plus a per-step standard
deviation of that position (m, isotropic), the uncertainty the planner may use.

The inputs are standardized with the training set's mean and std (buffers of the module,
saved with the weights) and the residuals scaled by their std, so a zero output is the
ballistic rollout itself.

Weights: safetensors; config: JSON with their sha256 (``weights_sha256``, as every
checkpoint). :func:`load_long_head` refuses a damaged or altered file, naming it.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import nn

from vreact.checks import check_finite, check_hash, record_hash
from vreact.errors import UsageError
from vreact.task.rules import MAX_STEPS

WEIGHTS, CONFIG = "long_head.safetensors", "long_head.json"
STATE_DIM = 11  # the forecaster's drone-state input (agents/learned.py, state_vector)
FEATURE_DIM = 256  # the forecaster's embedding r_t
MIN_SIGMA = 0.01  # m: floor of the predicted per-step std


def input_dim(feature_dim: int = FEATURE_DIM) -> int:
    """Length of :func:`head_inputs`: r_t, estimate (9), visibility (1), state, step (1)."""
    return feature_dim + 9 + 1 + STATE_DIM + 1


def head_inputs(
    features: np.ndarray, estimate: dict, state_vector: np.ndarray, step_index: int
) -> np.ndarray:
    """One decision's input row ``(input_dim,)`` float32 (see the module docstring)."""
    est = [np.asarray(estimate.get(k, np.zeros(3)), dtype=np.float32).reshape(3) for k in
           ("position", "velocity", "acceleration")]  # fmt: skip
    vis = np.asarray([float(np.asarray(estimate.get("visible_logit", 0.0)).reshape(-1)[0])])
    return np.concatenate(
        [
            np.asarray(features, dtype=np.float32).reshape(-1),
            *est,
            vis.astype(np.float32),
            np.asarray(state_vector, dtype=np.float32).reshape(STATE_DIM),
            np.asarray([step_index / MAX_STEPS], dtype=np.float32),
        ]
    )


@dataclass(frozen=True)
class LongHeadConfig:
    """Shape of the head (units: steps, units, inputs)."""

    horizon: int = 48  # k = 1..H steps after the decision
    hidden: int = 128  # width of the two hidden layers
    inputs: int = input_dim()

    def __post_init__(self) -> None:
        for name in ("horizon", "hidden", "inputs"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"long head {name} must be an integer >= 1, got {v!r}")

    @classmethod
    def from_dict(cls, d: dict) -> LongHeadConfig:
        return cls(**{k: int(d[k]) for k in ("horizon", "hidden", "inputs")})


class LongHead(nn.Module):
    """``forward(x (B, inputs)) -> (residual (B, H, 3) m, sigma (B, H) m)``."""

    def __init__(self, cfg: LongHeadConfig):
        super().__init__()
        self.cfg = cfg
        h = cfg.hidden
        self.net = nn.Sequential(
            nn.Linear(cfg.inputs, h),
            nn.SiLU(),
            nn.Linear(h, h),
            nn.SiLU(),
            nn.Linear(h, cfg.horizon * 4),
        )
        nn.init.zeros_(self.net[-1].weight)  # starts as the ballistic rollout, sigma 1 x scale
        nn.init.zeros_(self.net[-1].bias)
        self.register_buffer("in_mean", torch.zeros(cfg.inputs))
        self.register_buffer("in_std", torch.ones(cfg.inputs))
        self.register_buffer("out_scale", torch.ones(()))

    def set_normalization(self, x: torch.Tensor, residual: torch.Tensor, mask: torch.Tensor):
        """Input mean/std from the training rows ``x``; the residual scale from the valid
        residuals (``mask`` ``(B, H)``)."""
        self.in_mean.copy_(x.mean(dim=0))
        self.in_std.copy_(x.std(dim=0).clamp(min=1e-3))
        valid = residual[mask.bool()]
        self.out_scale.copy_(valid.std().clamp(min=1e-3) if valid.numel() > 1 else 1.0)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.cfg.horizon
        out = self.net((x - self.in_mean) / self.in_std).view(-1, h, 4)
        residual = out[..., :3] * self.out_scale
        sigma = MIN_SIGMA + nn.functional.softplus(out[..., 3] + 0.5413) * self.out_scale
        return residual, sigma  # softplus(0.5413) = 1: sigma starts at the residual scale


def save_long_head(model: LongHead, run_dir: str | Path, extra: dict | None = None) -> Path:
    """Write the weights (atomically) and ``long_head.json`` (config, ``extra``, hash)."""
    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    tmp = run / f".{WEIGHTS}.tmp"
    save_file({k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}, str(tmp))
    os.replace(tmp, run / WEIGHTS)
    meta = record_hash({"model": asdict(model.cfg), **(extra or {})}, run / WEIGHTS)
    tmp = run / f".{CONFIG}.tmp"
    tmp.write_text(json.dumps(meta, indent=2) + "\n")
    os.replace(tmp, run / CONFIG)
    return run / WEIGHTS


def load_long_head(run_dir: str | Path, forecaster_id: str | None = None) -> LongHead:
    """The head saved in ``run_dir``; refuses a missing, damaged or altered file, and one
    trained on another forecaster's embedding than ``forecaster_id`` (its fingerprint)."""
    run = Path(run_dir)
    cfg_path, w_path = run / CONFIG, run / WEIGHTS
    fix = f"train one with `vreact train long-head --out {run}`, or pass --long-head none"
    for p in (cfg_path, w_path):
        if not p.is_file():
            raise UsageError(f"long-head checkpoint incomplete: {p} is missing; {fix}")
    try:
        meta = json.loads(cfg_path.read_text())
        cfg = LongHeadConfig.from_dict(meta["model"])
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
        raise UsageError(f"corrupt long-head config {cfg_path}: {e}; {fix}") from e
    try:
        state = load_file(str(w_path))
    except (SafetensorError, OSError) as e:
        raise UsageError(f"corrupt long-head weights {w_path}: {e}; {fix}") from e
    check_finite(state, w_path)
    check_hash(w_path, meta, cfg_path)
    trained = meta.get("forecaster_id")
    if forecaster_id and trained and trained != forecaster_id:
        raise UsageError(
            f"the long head {run} was trained on forecaster {trained}'s embedding, but the "
            f"agent uses forecaster {forecaster_id}; pass the forecaster it was trained with "
            f"(--forecaster), retrain it (vreact train long-head --forecaster RUN), or pass "
            "--long-head none"
        )
    model = LongHead(cfg)
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as e:
        raise UsageError(f"long-head weights {w_path} do not match its config: {e}") from e
    return model.eval()
