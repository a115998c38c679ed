"""``ours-long-kf``: ours-long with its object state filtered over the whole episode
(issue 32, item 1): every position estimate the forecaster made so far goes through an
extended Kalman filter with air drag (``state_filter drag``: position, velocity and a drag
rate inferred from the deceleration, :mod:`vreact.agents.drag_filter`) or a ballistic one
(``ballistic``), out-of-view estimates skipped and outliers gated; the planner flies to the
filter's rollout (plus the long head's correction where one is given). The agent is
:class:`vreact.agents.long.OursLongKFAgent`; its settings are chosen on val
(docs/models.md)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vreact.agents.registry import AgentSpec, register_agent
from vreact.agents.zoo.long import OursLongConfig
from vreact.configs.base import arg

STATE_FILTERS = ("drag", "ballistic")


@dataclass(frozen=True)
class OursLongKFConfig(OursLongConfig):
    """ours-long-kf: the filter and its noise (units m, s)."""

    long_head: str | None = arg(
        "none",
        "ours-long-kf: learned correction added to the filter's rollout (a `vreact train "
        "long-head` run; shipped: checkpoints/; none: the filter's rollout alone)",
    )
    state_filter: str = arg(
        "drag", "ours-long-kf: the filter's motion model", choices=STATE_FILTERS
    )
    accel_std: float = arg(3.0, "ours-long-kf: white acceleration noise (m/s^2)")
    measurement_std: float = arg(
        0.15, "ours-long-kf: the forecaster's in-view position noise per axis (m)"
    )
    gate: float = arg(
        11.34, "ours-long-kf: outlier gate (squared Mahalanobis; 11.34: chi-square 3 dof, p 0.01)"
    )
    min_visible: float = arg(0.5, "ours-long-kf: skip an estimate whose visibility is below this")
    drag_prior: float = arg(0.2, "ours-long-kf drag: the drag rate's starting mean (1/s)")
    drag_std: float = arg(0.4, "ours-long-kf drag: the drag rate's starting std (1/s)")
    reset_after: int = arg(
        0,
        "ours-long-kf: restart the filter from the forecaster's estimate after this many "
        "gated estimates in a row (a bounce; 0: never)",
    )

    def __post_init__(self) -> None:
        from vreact import checks

        super().__post_init__()
        if self.state_filter not in STATE_FILTERS:
            raise ValueError(
                f"unknown state_filter {self.state_filter!r}; allowed: {', '.join(STATE_FILTERS)}"
            )
        checks.number(self.accel_std, "accel_std", lo=0.0, unit="m/s^2")
        checks.number(self.measurement_std, "measurement_std", lo=0.0, lo_open=True, unit="m")
        checks.number(self.gate, "gate", lo=0.0)
        checks.number(self.min_visible, "min_visible", lo=0.0, hi=1.0)
        checks.number(self.drag_prior, "drag_prior", lo=0.0, unit="1/s")
        checks.number(self.drag_std, "drag_std", lo=0.0, lo_open=True, unit="1/s")
        checks.count(self.reset_after, "reset_after", 0, 50)


def build(cfg: OursLongKFConfig, env_cfg, loaded=None):
    from vreact.agents import DEFAULT_RUNS
    from vreact.agents.long import OursLongKFAgent
    from vreact.agents.zoo.learned import forecaster_net

    net, _ = forecaster_net("ours-long-kf", cfg, loaded)
    lh = cfg.long_head or "none"
    head = {"none": None, "shipped": DEFAULT_RUNS["long_head"]}.get(lh, Path(lh))
    return OursLongKFAgent(cfg, env_cfg, net, head)


register_agent(
    AgentSpec(
        "ours-long-kf",
        "Ours, plans to the catch, drag-filtered state",
        OursLongKFConfig,
        f"{__name__}:build",
        roles=("forecaster", "long_head"),
    )
)
