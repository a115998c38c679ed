"""The model-free baseline's policy: its config, network and loading.

The policy (see :mod:`vreact.train.modelfree` for how it is trained) sees ``obs["frames"]``
only: the forecaster's backbone over the 3 stacked ego frames -> 256 features (ReLU) -> a
linear Gaussian policy over the 5 actions and a linear value, one backbone shared by both.
A run directory holds ``config.json`` (a :class:`ModelFreeConfig`) and
``policy.safetensors``; :func:`load_policy` rebuilds the network from the config and fills
it from the weights (no pickles). Used by the agent (:mod:`vreact.agents.modelfree`) and by
training, so that agents never import train/.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from vreact.checks import HASH_KEY, check_hash
from vreact.config import EnvConfig
from vreact.configs import PRESET_NAMES, arg, preset_values
from vreact.errors import UsageError

ALGOS = ("a2c", "ppo")
BACKBONES = ("small_cnn", "mobilenet_v2")
NORMS = ("group", "batch")
START_METHODS = ("spawn", "forkserver")  # fork: unsafe after torch/GL initialisation
FEATURES = 256
ACTION_SIZE = 5
WINDOW = 100  # episodes over which the curve's success rate and reward are averaged
# per-algorithm defaults of the fields left None
ALGO_DEFAULTS = {
    "a2c": {"n_steps": 5, "learning_rate": 7e-4, "gae_lambda": 1.0},
    "ppo": {"n_steps": 128, "learning_rate": 2.5e-4, "gae_lambda": 0.95},
}
# fields that may change when a run is resumed (they do not change what is learned)
RESUMABLE_KEYS = ("out", "total_timesteps", "checkpoint_every", "device", "start_method")
CONFIG, WEIGHTS, OPTIMIZER = "config.json", "policy.safetensors", "optimizer.pt"
PROGRESS, CURVE, SUMMARY, CURVE_PNG = "progress.json", "curve.jsonl", "summary.json", "curve.png"
FIX = "train one with `vreact train modelfree --out DIR`"


def _is_int(v: Any) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class ModelFreeConfig:
    """A model-free training run (validated at construction; see the module docstring).
    ``n_steps``, ``learning_rate`` and ``gae_lambda`` left None take the algorithm's
    default (``ALGO_DEFAULTS``); ``batch_size`` and ``n_epochs`` are PPO's only."""

    out: str = arg(help="run directory (resumed if it exists)")
    algo: str = arg("a2c", choices=ALGOS)
    preset: str = arg("cpu", choices=PRESET_NAMES)
    total_timesteps: int = arg(300_000, "env steps (= ego frames seen), all envs together")
    n_envs: int = arg(2, "env processes")
    n_steps: int | None = arg(None, "rollout length per env and update")
    learning_rate: float | None = arg(None, flag="--lr")
    gamma: float = arg(0.99, "discount", cli=False)
    gae_lambda: float | None = arg(None, "GAE lambda", cli=False)
    ent_coef: float = arg(0.01)
    vf_coef: float = arg(0.5, "value loss coefficient", cli=False)
    max_grad_norm: float = arg(0.5, "gradient norm clip", cli=False)
    batch_size: int | None = arg(None, "ppo minibatch; None: a quarter of the rollout", cli=False)
    n_epochs: int = arg(4, "ppo epochs per rollout", cli=False)
    backbone: str = arg("small_cnn", choices=BACKBONES)
    norm: str = arg("group", choices=NORMS)
    image_size: int = arg(EnvConfig.image_size)
    split: str = arg("train", "the split of the training scenes", cli=False)
    seed: int = arg(0)
    checkpoint_every: int = arg(10_000, "env steps between checkpoints and learning-curve rows")
    start_method: str = arg("spawn", choices=START_METHODS)
    device: str = arg("auto", "policy device (auto, cpu, cuda)")

    def __post_init__(self) -> None:
        def fail(msg: str) -> None:
            raise ValueError(msg)

        if not isinstance(self.out, str | Path) or not str(self.out):
            fail(f"out must be a run directory path, got {self.out!r}")
        object.__setattr__(self, "out", str(self.out))
        if self.algo not in ALGOS:
            fail(f"unknown algo {self.algo!r}; allowed: {', '.join(ALGOS)}")
        if self.preset not in PRESET_NAMES:
            fail(f"unknown preset {self.preset!r}; allowed: {', '.join(PRESET_NAMES)}")
        if self.backbone not in BACKBONES:
            fail(f"unknown backbone {self.backbone!r}; allowed: {', '.join(BACKBONES)}")
        if self.norm not in NORMS:
            fail(f"unknown norm {self.norm!r}; allowed: {', '.join(NORMS)}")
        if self.start_method not in START_METHODS:
            fail(
                f"unknown start_method {self.start_method!r}; allowed: "
                f"{', '.join(START_METHODS)} (each env process needs its own EGL context)"
            )
        for name, value in ALGO_DEFAULTS[self.algo].items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        for name in ("total_timesteps", "n_envs", "n_steps", "checkpoint_every", "n_epochs"):
            v = getattr(self, name)
            if not _is_int(v) or v < 1:
                fail(f"{name} must be an integer >= 1, got {v!r}")
            object.__setattr__(self, name, int(v))
        from vreact.checks import SEED_MAX

        if not _is_int(self.seed) or not 0 <= self.seed <= SEED_MAX:
            fail(f"seed must be an integer in [0, {SEED_MAX}], got {self.seed!r}")
        if not _is_num(self.learning_rate) or self.learning_rate <= 0:
            fail(f"learning_rate (--lr) must be a finite number > 0, got {self.learning_rate!r}")
        if not _is_num(self.gamma) or not 0 < self.gamma <= 1:
            fail(f"gamma must be in (0, 1], got {self.gamma!r}")
        if not _is_num(self.gae_lambda) or not 0 <= self.gae_lambda <= 1:
            fail(f"gae_lambda must be in [0, 1], got {self.gae_lambda!r}")
        for name in ("ent_coef", "vf_coef"):
            v = getattr(self, name)
            if not _is_num(v) or v < 0:
                fail(f"{name} must be a finite number >= 0, got {v!r}")
        if not _is_num(self.max_grad_norm) or self.max_grad_norm <= 0:
            fail(f"max_grad_norm must be a finite number > 0, got {self.max_grad_norm!r}")
        from vreact import checks

        checks.workers(self.n_envs, "n_envs")
        checks.device(self.device, "--device", allow_auto=True)
        rollout = self.n_steps * self.n_envs
        if self.algo == "ppo":
            if self.batch_size is None:
                object.__setattr__(self, "batch_size", max(2, rollout // 4))
            if not _is_int(self.batch_size) or not 2 <= self.batch_size <= max(2, rollout):
                fail(
                    f"batch_size (ppo) must be an integer in [2, n_steps * n_envs = {rollout}], "
                    f"got {self.batch_size!r}"
                )
            if rollout < 2:
                fail("ppo needs n_steps * n_envs >= 2 (its advantage normalization)")
        elif self.batch_size is not None:
            fail("batch_size is a ppo setting; a2c updates on the whole rollout: leave it unset")
        env_config(self)  # validates split and image_size

    @classmethod
    def for_preset(cls, preset: str, **overrides) -> ModelFreeConfig:
        """The config of ``preset`` (``vreact.configs.presets.MODELFREE`` over the field
        defaults); ``overrides`` (None values ignored) win."""
        base: dict[str, Any] = preset_values("modelfree", preset)
        base.update({k: v for k, v in overrides.items() if v is not None})
        return cls(preset=preset, **base)

    def to_dict(self) -> dict:
        return asdict(self)


def env_config(cfg: ModelFreeConfig) -> EnvConfig:
    """The env the policy trains in (agent camera, no proprioception: frames only)."""
    return EnvConfig(split=cfg.split, image_size=cfg.image_size)


def policy_spaces(image_size: int) -> tuple[spaces.Dict, spaces.Box]:
    """The observation and action spaces of ``DroneCatchEnv`` in its default (agent camera,
    no proprioception) configuration, without building an env."""
    s = int(image_size)
    obs = spaces.Dict({"frames": spaces.Box(0, 255, (9, s, s), dtype=np.uint8)})
    return obs, spaces.Box(-1.0, 1.0, (ACTION_SIZE,), dtype=np.float32)


# ---------------------------------------------------------------------------- network
def _group_norm(bn: nn.BatchNorm2d) -> nn.GroupNorm:
    c = bn.num_features
    return nn.GroupNorm(8 if c % 8 == 0 else 1, c)


def replace_batch_norm(module: nn.Module) -> nn.Module:
    """Swap every BatchNorm2d of ``module`` for a GroupNorm (in place; returns it)."""
    for name, child in module.named_children():
        if isinstance(child, nn.BatchNorm2d):
            setattr(module, name, _group_norm(child))
        else:
            replace_batch_norm(child)
    return module


class FramesExtractor(BaseFeaturesExtractor):
    """SB3 features extractor over ``obs["frames"]`` (other keys are ignored).

    SB3 has already divided the uint8 frames by 255 (a 3-dimensional uint8 Box in [0, 255]
    is an image space for ``preprocess_obs`` whatever its channel count), so the backbone
    gets ``frames / 255 - 0.5``, the forecaster's input convention."""

    def __init__(
        self,
        observation_space: spaces.Dict,
        backbone: str = "small_cnn",
        features_dim: int = FEATURES,
        norm: str = "group",
    ):
        super().__init__(observation_space, features_dim)
        frames = (
            observation_space.spaces.get("frames") if hasattr(observation_space, "spaces") else None
        )
        if frames is None or len(frames.shape) != 3 or frames.shape[0] != 9:
            raise ValueError(
                f"FramesExtractor needs a Dict observation with 'frames' of shape (9, S, S), "
                f"got {observation_space}"
            )
        if backbone not in BACKBONES:
            raise ValueError(f"unknown backbone {backbone!r}; allowed: {', '.join(BACKBONES)}")
        if norm not in NORMS:
            raise ValueError(f"unknown norm {norm!r}; allowed: {', '.join(NORMS)}")
        from vreact.forecast.model import MobileNetBackbone, SmallCNN

        size = int(frames.shape[-1])
        net = (
            SmallCNN(size, out=features_dim)
            if backbone == "small_cnn"
            else MobileNetBackbone(out=features_dim)
        )
        self.backbone = replace_batch_norm(net) if norm == "group" else net

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.backbone(observations["frames"] - 0.5)


def policy_kwargs(cfg: ModelFreeConfig) -> dict:
    kw: dict[str, Any] = dict(
        features_extractor_class=FramesExtractor,
        features_extractor_kwargs=dict(backbone=cfg.backbone, features_dim=FEATURES, norm=cfg.norm),
        net_arch=[],  # linear policy and value heads on the shared 256 features (A3C)
        share_features_extractor=True,
    )
    if cfg.algo == "a2c":  # what SB3's A2C sets itself (use_rms_prop=True)
        kw["optimizer_class"] = torch.optim.RMSprop
        kw["optimizer_kwargs"] = dict(alpha=0.99, eps=1e-5, weight_decay=0)
    return kw


def build_policy(cfg: ModelFreeConfig, device: str = "cpu"):
    """The SB3 actor-critic policy network of ``cfg``, freshly initialised, without an
    algorithm or env (what :func:`load_policy` fills with the saved weights)."""
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    obs_space, act_space = policy_spaces(cfg.image_size)
    lr = float(cfg.learning_rate)
    policy = MultiInputActorCriticPolicy(obs_space, act_space, lambda _: lr, **policy_kwargs(cfg))
    return policy.to(device)


# ---------------------------------------------------------------------------- loading
def _load_weights(policy: nn.Module, path: Path, device: str = "cpu") -> None:
    from safetensors import SafetensorError
    from safetensors.torch import load_file, load_model

    from vreact.checks import check_finite

    if not path.is_file():
        raise FileNotFoundError(f"model-free policy weights missing: {path}; {FIX}")
    try:
        check_finite(load_file(str(path)), path)
        load_model(policy, str(path), strict=True, device=str(device))
    except UsageError:
        raise
    except (SafetensorError, OSError, RuntimeError, ValueError) as e:
        raise ValueError(
            f"corrupt or mismatched model-free policy weights {path}: {e}; retrain "
            f"(`vreact train modelfree --out {path.parent}`) or restore the file"
        ) from e


def load_config(run_dir: str | Path) -> ModelFreeConfig:
    run = Path(run_dir)
    path = run / CONFIG
    if not path.is_file():
        raise FileNotFoundError(f"no model-free run at {run}: {path} is missing; {FIX}")
    try:
        d = json.loads(path.read_text())
        d.pop(HASH_KEY, None)
        return ModelFreeConfig(**d)
    except (json.JSONDecodeError, TypeError, AttributeError, ValueError) as e:
        raise ValueError(f"corrupt model-free config {path}: {e}; retrain or restore it") from e


def load_policy(
    run_dir: str | Path, env_cfg: EnvConfig | None = None, device: str = "cpu"
) -> tuple[Any, ModelFreeConfig]:
    """(policy, config) of a model-free run: the SB3 policy network rebuilt from
    ``config.json`` and filled from ``policy.safetensors`` (no pickles), in eval mode.
    With ``env_cfg``, refuses a policy trained at another image size."""
    run = Path(run_dir)
    cfg = load_config(run)
    if env_cfg is not None and env_cfg.image_size != cfg.image_size:
        raise ValueError(
            f"the model-free policy in {run} was trained on {cfg.image_size} px frames but "
            f"the env renders {env_cfg.image_size} px; pass --image-size {cfg.image_size} or "
            "use a matching run"
        )
    policy = build_policy(cfg, device=device)
    _load_weights(policy, run / WEIGHTS, device=device)  # NaN/inf first, then the hash
    check_hash(run / WEIGHTS, json.loads((run / CONFIG).read_text()), run / CONFIG)
    policy.set_training_mode(False)
    return policy, cfg
