"""The option blocks agents' configs are made of: each agent's config (registered with it,
:mod:`vreact.agents.registry`) is a frozen dataclass with only the options that agent reads,
built from these blocks (and fields of its own), validated at construction.

* :class:`AgentOptions`: every agent's (``seed``, ``device``).
* :class:`PlannerOptions`: the paper's model-predictive planner (N, H, cost, ...).
* :class:`ForecasterOptions`: a planner that forecasts with a trained network.
* :class:`LongPlannerOptions`: the long-horizon (CEM, plan-to-the-catch) planner.

A field's help (its :func:`vreact.configs.arg`) is the help of its ``vreact evaluate``
option, which the registry derives from the configs of all agents.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from vreact.configs.base import arg

COSTS = ("l1", "l2")  # the paper's MPC
LONG_COSTS = ("catch", "min", "sum", "terminal")  # the long-horizon planner (plan/long_horizon.py)
SAMPLERS = ("uniform", "discrete")
POSITION_MODELS = ("exact", "euler")
CAMERA_AIMS = ("forecast", "ballistic")  # ours-long: where its active camera looks
# the fields a run's config.json leaves out while they are None (runs recorded before those
# fields existed keep their config, so they resume)
OMIT_WHEN_NONE = ("iterations", "time_weight", "fit_window", "long_head", "uncertainty_weight")
OMIT_WHEN_NONE += ("camera_aim", "forward", "futures", "future_spread")
# the forecaster's arithmetic (the learned agents' ``forward``): one arithmetic shared by
# every batch size (vreact.forecast.batch_invariant: the default), or torch's own one-row
# calls, which the lockstep batch reproduces row by row (vreact.forecast.batch_exact: what
# every record made before the option used)
FORWARDS = ("invariant", "exact")
# fields whose default changed after records were made without them: a recorded config
# that lacks one means this value (vreact.agents.registry.from_record); it is None, which
# record() then leaves out again, so such a record reads back as it was written
LEGACY_WHEN_ABSENT = {"forward": None}
# the options that name a model's run directory (recorded relative to the run, relocated
# when the tree moves; long_head's also takes the words shipped / none)
RUN_OPTIONS = ("forecaster", "sampler_run", "model")
# the model run directories an option names (option -> the model role it loads)
MODEL_OPTIONS = {
    "forecaster": "forecaster",
    "sampler_run": "sampler",
    "model": "modelfree",
    "long_head": "long_head",
}


def check_optional_int(value, name: str, lo: int = 0) -> None:
    """``value`` is None or an integer >= ``lo``; a ValueError naming ``name`` otherwise."""
    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < lo):
        raise ValueError(f"{name} must be an integer >= {lo} or None, got {value!r}")


def forward_arg():
    """The ``forward`` field of the agents that run a forecaster (None: ``exact``, as the
    records made before the field hold it)."""
    return arg(
        "invariant",
        "the forecaster's arithmetic: invariant (one arithmetic at every batch size, one row "
        "included) or exact (torch's own one-row calls, reproduced row by row in lockstep: "
        "the records made before this option)",
    )


def check_forward(cfg) -> None:
    """``cfg.forward`` is None (``exact``) or one of :data:`FORWARDS` (a ValueError naming
    them); ``exact`` is stored as None, its one form, so that a run made with ``--forward
    exact`` records what every run made before the option records (nothing), and resumes
    them."""
    value = cfg.forward
    if value is not None and value not in FORWARDS:
        raise ValueError(f"forward must be one of {', '.join(FORWARDS)}, got {value!r}")
    if value == "exact":
        object.__setattr__(cfg, "forward", None)


def forward_of(cfg) -> str:
    """The forecaster arithmetic an agent config asks for (``invariant`` or ``exact``)."""
    return getattr(cfg, "forward", None) or "exact"


def _check_weight(value, name: str) -> None:
    if value is not None and not (
        isinstance(value, int | float) and not isinstance(value, bool) and np.isfinite(value)
    ):
        raise ValueError(f"{name} must be a finite number >= 0 or None, got {value!r}")
    if value is not None and value < 0:
        raise ValueError(f"{name} must be a finite number >= 0 or None, got {value!r}")


@dataclass(frozen=True)
class AgentOptions:
    """The options every agent has: ``seed`` (its random draws; re-seeded per episode by
    the evaluator) and ``device`` (where its networks run)."""

    seed: int = arg(0, "the agent's seed (evaluate sets it from --seed)", cli=False)
    device: str = arg("cpu", "planner device (cpu, cuda)")

    def __post_init__(self) -> None:
        from vreact import checks

        checks.device(self.device, "--device")

    def record(self) -> dict:
        """The fields as a dict for a run's config.json (the fields of
        :data:`OMIT_WHEN_NONE` only when set, so that runs recorded before they existed
        resume)."""
        d = dataclasses.asdict(self)
        return {k: v for k, v in d.items() if k not in OMIT_WHEN_NONE or v is not None}

    def replace(self, **kw) -> AgentOptions:
        """A copy with ``kw`` changed (validated again); a field this agent does not have
        is refused by name."""
        unknown = sorted(set(kw) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ValueError(
                f"{type(self).__name__} has no option {', '.join(unknown)}; its options: "
                f"{', '.join(f.name for f in dataclasses.fields(self))}"
            )
        return dataclasses.replace(self, **kw)


@dataclass(frozen=True)
class PlannerOptions(AgentOptions):
    """The paper's planner: ``n_samples`` (N) action sequences of ``horizon`` (H) steps,
    scored by ``cost`` over the H steps (``l1`` or ``l2`` distance); ``height_offset`` (m):
    the target is the forecast object position lowered by this much, so the basket (not
    the drone's centre) meets the object; ``sampler``: ``uniform`` (continuous) or
    ``discrete`` (the release's 21 levels per axis); ``position_model``: ``exact``
    (constant acceleration over a step, as the env integrates) or ``euler`` (the paper's
    d += v dt, v += a dt)."""

    n_samples: int = arg(1000, "N, the planner's action sequences (default: the agent's)")
    horizon: int = arg(3, "H, the planner's steps ahead (default: the agent's)")
    cost: str = arg(
        "l1",
        "l1 (default) / l2: the paper's MPC; catch (their default) / min / sum / terminal: "
        "the long-horizon agents",
        choices=COSTS + LONG_COSTS,
    )
    # m: just under the basket rim (0.27 m above the drone centre)
    height_offset: float = arg(0.25, "m below the forecast the MPC aims", cli=False)
    sampler: str = arg("uniform", "default uniform", choices=SAMPLERS)
    position_model: str = arg("exact", "exact | euler", cli=False)

    def __post_init__(self) -> None:
        from vreact import checks

        super().__post_init__()
        checks.count(self.n_samples, "n_samples", 1, None, " (N, the planner's samples)")
        checks.horizon(self.horizon, "horizon")
        checks.planner_memory(self.n_samples, self.horizon, "n_samples")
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
        checks.number(self.height_offset, "height_offset", unit="m")


@dataclass(frozen=True)
class ForecasterOptions(PlannerOptions):
    """A planner fed by a trained network: ``forecaster``, its run directory (None: the
    shipped one of the agent's model role)."""

    forecaster: str | None = arg(
        None, "forecaster run directory (learned agents; default: checkpoints/)"
    )
    forward: str | None = forward_arg()

    def __post_init__(self) -> None:
        super().__post_init__()
        check_forward(self)


@dataclass(frozen=True)
class LongPlannerOptions(PlannerOptions):
    """The long-horizon planner (plan/long_horizon.py): N is the samples per CEM iteration
    and ``cost`` one of :data:`LONG_COSTS`; ``iterations``: CEM iterations;
    ``time_weight``: cost per second of the best step (prefers early catches);
    ``uncertainty_weight``: cost per m of the forecast's predicted std at the best step.
    None: the agent's val-chosen default."""

    iterations: int | None = arg(
        None, "CEM iterations of the long-horizon agents (oracle-long, ours-long)"
    )
    time_weight: float | None = arg(
        None, "long-horizon agents: cost per second until the catch (prefers early catches)"
    )
    uncertainty_weight: float | None = arg(
        None,
        "long-horizon agents: cost per m of the forecast's predicted std (ours-long with a "
        "long head)",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        check_optional_int(self.iterations, "iterations")
        _check_weight(self.time_weight, "time_weight")
        _check_weight(self.uncertainty_weight, "uncertainty_weight")


__all__ = [
    "CAMERA_AIMS",
    "COSTS",
    "FORWARDS",
    "LEGACY_WHEN_ABSENT",
    "LONG_COSTS",
    "MODEL_OPTIONS",
    "POSITION_MODELS",
    "SAMPLERS",
    "AgentOptions",
    "ForecasterOptions",
    "LongPlannerOptions",
    "PlannerOptions",
]
