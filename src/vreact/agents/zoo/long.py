"""The agents beyond the paper that plan to the catch (:mod:`vreact.agents.long`): the
long-horizon CEM planner fed the true future (``oracle-long``, privileged) or the
forecaster's (``ours-long``). Their defaults are the val-chosen settings
(:data:`LONG_DEFAULTS`, docs/models.md), not the paper's H = 3."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vreact.agents.long_defaults import LONG_DEFAULTS  # noqa: E402
from vreact.agents.options import (
    CAMERA_AIMS,
    LongPlannerOptions,
    check_forward,
    check_optional_int,
    forward_arg,
)
from vreact.agents.registry import AgentSpec, register_agent
from vreact.configs.base import arg

_O, _U = LONG_DEFAULTS["oracle-long"], LONG_DEFAULTS["ours-long"]


@dataclass(frozen=True)
class OracleLongConfig(LongPlannerOptions):
    """oracle-long: the long-horizon planner at its val-chosen settings."""

    n_samples: int = arg(
        _O["n_samples"], "N, the planner's action sequences (default: the agent's)"
    )
    horizon: int = arg(_O["horizon"], "H, the planner's steps ahead (default: the agent's)")
    cost: str = arg(_O["cost"], "the long planner's cost")
    iterations: int | None = arg(_O["iterations"], "CEM iterations")
    time_weight: float | None = arg(_O["time_weight"], "cost per second until the catch")


@dataclass(frozen=True)
class OursLongConfig(LongPlannerOptions):
    """ours-long: ``fit_window``: how many past position estimates its ballistic
    least-squares fit uses (0/1: none); ``long_head``: the run directory of the learned
    correction to its rollout (``forecast/long_head.py``; ``shipped``: the one in
    checkpoints/, ``none``: the ballistic rollout); ``camera_aim`` (with a long head): the
    camera looks at the next step of the ``forecast`` it plans with, or of the
    ``ballistic`` rollout (where its recordings looked)."""

    n_samples: int = arg(
        _U["n_samples"], "N, the planner's action sequences (default: the agent's)"
    )
    horizon: int = arg(_U["horizon"], "H, the planner's steps ahead (default: the agent's)")
    cost: str = arg(_U["cost"], "the long planner's cost")
    iterations: int | None = arg(_U["iterations"], "CEM iterations")
    time_weight: float | None = arg(_U["time_weight"], "cost per second until the catch")
    uncertainty_weight: float | None = arg(_U["uncertainty_weight"], "cost per m of forecast std")
    futures: int | None = arg(
        None,
        "ours-long with a long head: futures scored beside the forecast, moved by "
        f"--future-spread stds (4: along +-x, +-y; 6: and +-z; default {_U['futures']}: the "
        "forecast alone)",
    )
    future_spread: float | None = arg(
        None,
        f"ours-long: stds each of its futures is off the forecast (default "
        f"{_U['future_spread']:g})",
    )
    forecaster: str | None = arg(
        None, "forecaster run directory (learned agents; default: checkpoints/)"
    )
    fit_window: int | None = arg(
        _U["fit_window"], "ours-long: past position estimates in its ballistic fit (0: none)"
    )
    long_head: str | None = arg(
        _U["long_head"],
        "ours-long: learned correction to its rollout (a `vreact train long-head` run; "
        "default: the shipped one; none: the ballistic rollout)",
    )
    camera_aim: str | None = arg(
        _U["camera_aim"],
        "ours-long with a long head: the camera looks at its corrected forecast or at the "
        "ballistic rollout",
        choices=CAMERA_AIMS,
    )
    forward: str | None = forward_arg()

    def __post_init__(self) -> None:
        super().__post_init__()
        check_optional_int(self.fit_window, "fit_window")
        check_forward(self)
        f, s = self.futures, self.future_spread
        if f is not None or s is not None:  # the planner checks them (torch, only when set)
            from vreact.plan.long_horizon import LongPlanConfig

            LongPlanConfig(futures=0 if f is None else f, future_spread=1.0 if s is None else s)
        if f and (self.long_head == "none" or self.cost not in ("catch", "min")):
            raise ValueError(
                "futures spread the long head's std under the catch or min cost: drop "
                "--futures, or keep the long head (not --long-head none) and --cost catch"
            )
        if self.camera_aim is not None and self.camera_aim not in CAMERA_AIMS:
            raise ValueError(
                f"unknown camera_aim {self.camera_aim!r}; allowed: {', '.join(CAMERA_AIMS)}"
            )


def build_oracle_long(cfg: OracleLongConfig, env_cfg, loaded=None):
    from vreact.agents.oracle import OracleAgent

    # the oracle's forecast composed with the long planner (its config's)
    return OracleAgent(cfg, env_cfg, name="oracle-long")


def build_ours_long(cfg: OursLongConfig, env_cfg, loaded=None):
    from vreact.agents import DEFAULT_RUNS
    from vreact.agents.long import OursLongAgent
    from vreact.agents.zoo.learned import forecaster_net

    net, _ = forecaster_net("ours-long", cfg, loaded)
    lh = cfg.long_head or _U["long_head"]
    head = {"none": None, "shipped": DEFAULT_RUNS["long_head"]}.get(lh, Path(lh))
    return OursLongAgent(cfg, env_cfg, net, head)


register_agent(
    AgentSpec(
        "oracle-long",
        "Oracle, plans to the catch",
        OracleLongConfig,
        f"{__name__}:build_oracle_long",
        privileged=True,
    )
)
register_agent(
    AgentSpec(
        "ours-long",
        "Ours, plans to the catch",
        OursLongConfig,
        f"{__name__}:build_ours_long",
        roles=("forecaster", "long_head"),
    )
)
