"""The agent interface every method of the paper implements."""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

COSTS = ("l1", "l2")  # the paper's MPC
LONG_COSTS = ("catch", "min", "sum", "terminal")  # the long-horizon planner (plan/long_horizon.py)
SAMPLERS = ("uniform", "discrete")
POSITION_MODELS = ("exact", "euler")
# fields only the long-horizon agents read
LONG_ONLY = ("iterations", "time_weight", "fit_window", "long_head", "uncertainty_weight")
LONG_ONLY += ("camera_aim",)
CAMERA_AIMS = ("forecast", "ballistic")  # ours-long: where its active camera looks


@dataclass(frozen=True)
class AgentConfig:
    """Planner and agent settings (validated at construction).

    ``n_samples`` (N) action sequences of ``horizon`` (H) steps; ``cost`` over the H steps
    (``l1`` or ``l2`` distance); ``height_offset`` (m): the target is the forecast object
    position lowered by this much, so the basket (not the drone's centre) meets the object;
    ``sampler``: ``uniform`` (continuous) or ``discrete`` (the release's 21 levels per axis);
    ``position_model``: ``exact`` (constant acceleration over a step, as the env integrates)
    or ``euler`` (the paper's d += v dt, v += a dt); ``seed`` for the sampler;
    ``policy_samples`` (ours-full): at most this many of the N sequences come from the
    learned sampler's policy, the rest uniform; None: the N it was trained with (its
    ``sampler.json``); 0: all N (the paper's release).
    ``iterations``: CEM iterations of the long-horizon agents (``oracle-long``,
    ``ours-long``; None: theirs by default); their ``cost`` is one of ``LONG_COSTS`` and N is
    the samples per iteration; ``time_weight``: their cost per second of the best step
    (prefers early catches); ``fit_window`` (ours-long): how many past position estimates
    its ballistic least-squares fit uses; ``long_head`` (ours-long): the run directory of the
    learned correction to its rollout (``forecast/long_head.py``; ``shipped``: the one in
    checkpoints/, ``none``: the ballistic rollout); ``uncertainty_weight``: the long
    planner's cost per m of the forecast's predicted std at the best step; ``camera_aim``
    (ours-long with a long head): the camera looks at the next step of the ``forecast``
    it plans with, or of the ``ballistic`` rollout (where its recordings looked).
    ``vreact.agents.default_config(name)`` gives any agent's
    defaults.
    """

    n_samples: int = 1000
    horizon: int = 3
    cost: str = "l1"
    height_offset: float = 0.25  # m: just under the basket rim (0.27 m above the drone centre)
    sampler: str = "uniform"
    position_model: str = "exact"
    seed: int = 0
    device: str = "cpu"
    forecaster: str | None = None  # run directory of a trained forecaster (learned agents)
    sampler_run: str | None = None  # run directory of a trained action sampler (ours-full)
    model: str | None = None  # run directory of a trained model-free policy (modelfree)
    policy_samples: int | None = None  # ours-full: cap on the policy's share of N (0: none)
    iterations: int | None = None  # long-horizon agents: CEM iterations (None: their default)
    time_weight: float | None = None  # long-horizon agents: cost per s until the catch
    fit_window: int | None = None  # ours-long: estimates in its ballistic fit (0/1: none)
    long_head: str | None = None  # ours-long: learned rollout correction run ("none": ballistic)
    uncertainty_weight: float | None = None  # long agents: cost per m of forecast std
    camera_aim: str | None = None  # ours-long: camera on its forecast or its ballistic rollout

    def __post_init__(self) -> None:
        from vreact import checks

        checks.count(self.n_samples, "n_samples", 1, None, " (N, the planner's samples)")
        checks.horizon(self.horizon, "horizon")
        checks.planner_memory(self.n_samples, self.horizon, "n_samples")
        checks.device(self.device, "--device")
        if self.cost not in COSTS + LONG_COSTS:
            raise ValueError(
                f"unknown cost {self.cost!r}; allowed: {', '.join(COSTS)} (the paper's MPC), "
                f"{', '.join(LONG_COSTS)} (the long-horizon agents)"
            )
        if self.sampler not in SAMPLERS:
            raise ValueError(f"unknown sampler {self.sampler!r}; allowed: {', '.join(SAMPLERS)}")
        if self.position_model not in POSITION_MODELS:
            raise ValueError(
                f"unknown position_model {self.position_model!r}; "
                f"allowed: {', '.join(POSITION_MODELS)}"
            )
        if self.policy_samples is not None and (
            isinstance(self.policy_samples, bool)
            or not isinstance(self.policy_samples, int)
            or self.policy_samples < 0
        ):
            raise ValueError(
                "policy_samples must be an integer >= 0 (0: all N from the policy) or None "
                f"(the N the sampler was trained with), got {self.policy_samples!r}"
            )
        if self.iterations is not None and (
            isinstance(self.iterations, bool)
            or not isinstance(self.iterations, int)
            or self.iterations < 0
        ):
            raise ValueError(f"iterations must be an integer >= 0 or None, got {self.iterations!r}")
        if self.fit_window is not None and (
            isinstance(self.fit_window, bool)
            or not isinstance(self.fit_window, int)
            or self.fit_window < 0
        ):
            raise ValueError(f"fit_window must be an integer >= 0 or None, got {self.fit_window!r}")
        if self.time_weight is not None and not (
            np.isfinite(self.time_weight) and self.time_weight >= 0
        ):
            raise ValueError(
                f"time_weight must be a finite number >= 0 or None, got {self.time_weight!r}"
            )
        if self.uncertainty_weight is not None and not (
            np.isfinite(self.uncertainty_weight) and self.uncertainty_weight >= 0
        ):
            raise ValueError(
                "uncertainty_weight must be a finite number >= 0 or None, got "
                f"{self.uncertainty_weight!r}"
            )
        if self.camera_aim is not None and self.camera_aim not in CAMERA_AIMS:
            raise ValueError(
                f"unknown camera_aim {self.camera_aim!r}; allowed: {', '.join(CAMERA_AIMS)}"
            )
        checks.number(self.height_offset, "height_offset", unit="m")

    def record(self) -> dict:
        """The fields as a dict for a run's config.json, without the long-horizon agents'
        fields while they are None, so runs recorded before those fields existed resume."""
        d = dataclasses.asdict(self)
        return {k: v for k, v in d.items() if k not in LONG_ONLY or v is not None}

    def replace(self, **kw) -> AgentConfig:
        return dataclasses.replace(self, **kw)


class Agent(ABC):
    """``reset(obs, info)`` at the start of an episode (``info`` is the env's reset info:
    an agent may use only what the method is allowed to know, e.g. the oracle reads the
    throw), then ``act(obs) -> action`` once per step: a float32 array of 5 entries in
    [-1, 1] (acceleration x3, camera pitch, yaw), as ``DroneCatchEnv`` takes it."""

    name: str = "agent"

    @abstractmethod
    def reset(self, obs: dict, info: dict, seed: int | None = None) -> None: ...

    @abstractmethod
    def act(self, obs: dict) -> np.ndarray: ...

    def observe(self, info: dict) -> None:  # noqa: B027 - optional hook
        """Called by the evaluation harness after every step with the env's info, for
        logging only (e.g. forecast errors against the truth); never used to act."""

    def episode_stats(self) -> dict:
        """Per-episode extras for the evaluation log (e.g. forecast errors); {} by default."""
        return {}

    def close(self) -> None:  # noqa: B027 - optional hook
        pass
