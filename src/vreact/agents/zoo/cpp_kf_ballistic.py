"""``cpp-kf-ballistic``: the current position predictor (CPP) followed by a Kalman filter
done right, beside the paper's recipe (``cpp-kf``, :mod:`vreact.agents.learned`).

The filter's state is the object's position and velocity (m, m/s; the drone-start frame,
z up). Its motion model is ballistic: gravity (``vreact.env.GRAVITY``, 9.81 m/s^2 down) is
a known input, and what gravity does not explain (drag, bounces) is white acceleration
noise of ``accel_std`` (m/s^2). Its measurement is the CPP's position, with a noise of
``measurement_std`` (m per axis: the CPP's measured error, see the config). A measurement
is skipped when the CPP's visibility output says the object is out of view
(``min_visible``) and gated out when its innovation is an outlier (squared Mahalanobis
distance above ``gate``, chi-square with 3 degrees of freedom; 0: no gate). The forecast
is the filter's state rolled out ballistically over the H steps. This module is its config
and registration; the filter and the agent are :class:`vreact.agents.learned.BallisticKF`
and :class:`~vreact.agents.learned.CPPKFBallisticAgent`, beside the paper's ``cpp-kf``.
"""

from __future__ import annotations

from dataclasses import dataclass

from vreact.agents.options import ForecasterOptions
from vreact.agents.registry import AgentSpec, register_agent
from vreact.configs.base import arg

# The CPP's position error (records of this repository, main's cpp cells: mean 0.410 m in
# 3-D), per axis about 0.41 / sqrt(3) = 0.24 m
CPP_ERROR_STD = 0.24  # m, per axis


@dataclass(frozen=True)
class CPPKFBallisticConfig(ForecasterOptions):
    """cpp-kf-ballistic: the filter's noise settings (chosen on val: docs/models.md)."""

    accel_std: float = arg(3.0, "cpp-kf-ballistic: white acceleration noise around gravity (m/s^2)")
    measurement_std: float = arg(
        CPP_ERROR_STD, "cpp-kf-ballistic: the CPP's position noise per axis (m)"
    )
    gate: float = arg(
        11.34,
        "cpp-kf-ballistic: innovations with a squared Mahalanobis distance above this are "
        "outliers (11.34: chi-square 3 dof, p = 0.01; 0: no gate)",
    )
    min_visible: float = arg(
        0.5, "cpp-kf-ballistic: skip a measurement whose visibility is below this"
    )

    def __post_init__(self) -> None:
        from vreact import checks

        super().__post_init__()
        checks.number(self.accel_std, "accel_std", lo=0.0, unit="m/s^2")
        checks.number(self.measurement_std, "measurement_std", lo=0.0, lo_open=True, unit="m")
        checks.number(self.gate, "gate", lo=0.0)
        checks.number(self.min_visible, "min_visible", lo=0.0, hi=1.0)


def build(cfg: CPPKFBallisticConfig, env_cfg, loaded=None):
    from vreact.agents import learned
    from vreact.agents.zoo.learned import forecaster_net

    net, run = forecaster_net("cpp-kf-ballistic", cfg, loaded)
    displacement = learned.kf_stats(run).get("mean_displacement", (0.0, 0.0, 0.0))
    return learned.CPPKFBallisticAgent(cfg, env_cfg, net, displacement)


register_agent(
    AgentSpec(
        "cpp-kf-ballistic",
        "CPP + ballistic Kalman filter",
        CPPKFBallisticConfig,
        f"{__name__}:build",
        roles=("cpp",),
    )
)
