"""The configuration of ``vreact train sampler`` (:class:`SamplerTrainConfig`): one field per
option, with its help and its only default; presets in :mod:`vreact.configs.presets`.
The training loop is :mod:`vreact.train.sampler`."""

from __future__ import annotations

from dataclasses import dataclass

from vreact.config import EnvConfig
from vreact.configs import PRESET_NAMES, arg, check_preset, preset_values


@dataclass(frozen=True)
class SamplerTrainConfig:
    """the learned action sampler (actor-critic)

    Field defaults are the base; a preset (``vreact.configs.presets.SAMPLER``) changes some
    of them, and a value given explicitly wins over both. ``image_size`` is the frozen
    forecaster's (its checkpoint records it): :func:`main` reads it from there."""

    forecaster: str = arg(help="frozen forecaster run directory")
    out: str = arg(help="run directory (resumed if it exists)")
    preset: str = arg("cpu", choices=PRESET_NAMES)
    updates: int = arg(150)
    episodes_per_update: int = arg(16)
    workers: int = arg(2, "rollout worker processes")
    n_samples: int = arg(10, "N in training (the learned sampler matters most at small N)")
    horizon: int = arg(3)
    lr: float = arg(1e-3)
    gamma: float = arg(0.99, "discount", cli=False)
    entropy_weight: float = arg(0.001)
    value_weight: float = arg(0.5, "weight of the value loss", cli=False)
    grad_clip: float = arg(0.5, "gradient norm clip", cli=False)
    imitation_weight: float = arg(1.0)
    teacher_samples: int = arg(10000, "N of the uniform teacher planner (imitation term)")
    epochs: int = arg(1, "gradient steps per batch of episodes", cli=False)
    std_floor: float = arg(0.05, "least std of the policy's mixture components", cli=False)
    uniform_share: float = arg(0.1, "share of the N sequences drawn uniformly", cli=False)
    val_every: int = arg(25)
    val_episodes: int = arg(100)
    mobility: float = arg(1.0)
    movement_noise: float = arg(
        0.0, "std of the drone's per-step displacement noise in the rollouts (m)"
    )
    categories: str | None = arg(
        None, "rollout categories: comma list, seen or unseen (None: all 20)"
    )
    image_size: int = arg(
        EnvConfig.image_size, "ego frame size of the rollouts (px): the forecaster's", cli=False
    )
    seed: int = arg(0)
    device: str = arg(
        "cpu",
        "where the rollouts' forecaster and planner run (cpu, cuda, cuda:N); a run may "
        "resume on another device (its results then differ in the last bits)",
    )

    def __post_init__(self) -> None:
        check_preset(self.preset)
        for name in (
            "updates",
            "episodes_per_update",
            "workers",
            "n_samples",
            "horizon",
            "teacher_samples",
            "epochs",
            "val_every",
            "val_episodes",
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        from vreact import checks

        for name in ("lr", "grad_clip"):
            checks.number(getattr(self, name), name, 0, lo_open=True)
        for name in ("entropy_weight", "value_weight", "imitation_weight"):
            checks.number(getattr(self, name), name, 0)
        checks.number(self.gamma, "gamma", 0, 1, lo_open=True)
        checks.count(self.seed, "seed", 0)
        checks.device(self.device, "--device")
        checks.workers(self.workers)
        checks.horizon(self.horizon)
        checks.planner_memory(self.n_samples, self.horizon, "n_samples", self.workers)
        checks.planner_memory(self.teacher_samples, self.horizon, "teacher_samples", self.workers)
        checks.count(self.val_episodes, "val_episodes", 1, 5000, " (the val split's 5000 throws)")
        if not 0 < self.mobility <= 1:
            raise ValueError(f"mobility must be in (0, 1], got {self.mobility!r}")
        self.env_config("train")  # movement noise, categories: EnvConfig's checks and errors

    def env_config(self, split: str):
        """The env the rollouts of ``split`` run in (the training condition)."""
        return EnvConfig(
            split=split,
            image_size=self.image_size,
            mobility=self.mobility,
            movement_noise=self.movement_noise,
            categories=self.categories,
        )

    @classmethod
    def for_preset(cls, preset: str, **kw) -> SamplerTrainConfig:
        """The config of ``preset`` (its values over the field defaults); ``kw`` (None
        values ignored) wins."""
        base = preset_values("sampler", preset)
        base.update({k: v for k, v in kw.items() if v is not None})
        return cls(preset=preset, **base)


# episodes a rollout worker plays in lockstep (one task): their forecaster forwards run as
# one batch. Which episodes share a group is fixed by their ids (:func:`group_tasks`), so
# the rollouts do not depend on the worker count; a batched forward differs from a single
# one in the last bits, so the trained sampler depends on this number
LOCKSTEP = 8
# presets that play fewer: the paper's 16 episodes per update spread over its 16 workers
PRESET_LOCKSTEP = {"paper": 1}


def lockstep(cfg: SamplerTrainConfig) -> int:
    """The lockstep group size of ``cfg``'s rollouts (a function of its preset only)."""
    return PRESET_LOCKSTEP.get(cfg.preset, LOCKSTEP)
