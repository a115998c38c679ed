"""The configs of the evaluation jobs ``vreact evaluate``, ``vreact table`` and ``vreact
evaluate-forecaster`` (fields, help and defaults: the command line is generated from them,
see :mod:`vreact.configs`).

``evaluate``'s agent options are those of the registered agents' configs
(:mod:`vreact.agents.registry`): left None they take the agent's
(:func:`vreact.agents.default_config`), and one the agent does not have is refused. Its
env settings left None take the env's (:class:`vreact.config.EnvConfig`), and its frame
size is the one its model's checkpoint records (:mod:`vreact.agents.models`).
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass

from vreact.config import CAMERA_MODES, check_image_size
from vreact.configs import arg, backend_arg, ray_address_arg

ENV_FIELDS = ("image_size", "camera_mode", "mobility", "movement_noise", "categories")
ENV_FIELDS += ("proprioception", "launch_tau", "latency_ms", "camera_hz")


@dataclass(frozen=True)
class _EvaluateRun:
    """evaluate an agent on K throws x R repeats (resumable)"""

    agent: str = arg(help="oracle, still, random, ...")
    out: str = arg(help="run directory (resumed if it exists)")
    split: str = arg("test", choices=("val", "test"))
    episodes: int = arg(100, "K throws (the same every repeat)")
    seed: int = arg(0)
    draw: str = arg(
        "seeded",
        "how the K throws are drawn from --seed: seeded (uniform categories, as every cell "
        "of the page) or balanced (each category in turn: K = 1000 gives 50 of each; a "
        "fresh seed for a new test look, docs/results.md, Test looks)",
        choices=("seeded", "balanced"),
    )
    repeats: int = arg(1, "R runs over the same K throws")
    workers: int = arg(1, "parallel episodes (1: in-process)")
    batch_size: int | None = arg(
        None,
        "episodes each worker steps in lockstep (one batched forecaster forward per step; "
        "the same results for any value; default 8)",
    )
    backend: str = backend_arg()
    ray_address: str | None = ray_address_arg()
    mobility: float | None = arg(None, "share of the maximum acceleration (default 1)")
    movement_noise: float | None = arg(None, "std of the per-step displacement noise (m)")
    camera_mode: str | None = arg(None, "default agent", choices=CAMERA_MODES)
    image_size: int | None = arg(
        None,
        "ego frame size (px; default: the agent's model's, else 64); a learned agent's "
        "is the one its checkpoint records",
    )
    categories: str | None = arg(None, "comma list, or seen / unseen")
    latency_ms: float | None = arg(
        None,
        "perception-to-action latency (ms, a multiple of the 20 ms control step; default 0): "
        "the decision at step t sees what was sensed at t - latency",
    )
    camera_hz: float | None = arg(
        None, "ego camera frame rate (Hz, 50 / k: 50, 25, 12.5, ...; default 50)"
    )
    progress: bool = arg(True, flag="--no-progress")
    proprioception: bool | None = arg(None, "observe the drone state", cli=False)
    launch_tau: float | None = arg(None, "launcher force duration (s)", cli=False)

    def __post_init__(self) -> None:
        from vreact import checks
        from vreact.task.splits import run_counts

        checks.count(self.seed, "--seed", 0)
        run_counts(self.split, self.episodes, self.repeats)
        if self.image_size is not None:
            check_image_size(self.image_size)
        if self.batch_size is not None:
            from vreact.agents.batch import check_batch_size

            check_batch_size(self.batch_size)

    def agent_overrides(self) -> dict:
        """The agent options set (None: the agent's default)."""
        return {k: getattr(self, k) for k in AGENT_FIELDS if getattr(self, k) is not None}

    def env_overrides(self) -> dict:
        """The EnvConfig fields set (None: the env's default)."""
        return {k: getattr(self, k) for k in ENV_FIELDS if getattr(self, k) is not None}


def _agent_options() -> list[tuple]:
    """evaluate's agent options: every option of a registered agent's config (its help and
    choices), unset (None: the agent's default) unless given; ``--seed`` is evaluate's."""
    from vreact.agents import registry

    owners, every = registry.option_owners(), registry.names()
    out = []
    for name, f in registry.option_fields().items():
        if name == "seed":
            continue
        meta = dict(f.metadata)
        who = owners[name]
        help_ = meta.get("help") or name
        if len(who) < len(every):
            help_ += f" [{', '.join(who)}]"
        hint = typing.get_type_hints(registry.get(who[0]).config)[name]
        field = arg(None, help_, choices=meta.get("choices"), cli=meta.get("cli", True))
        out.append((name, hint | None, field))
    return out


_OPTIONS = _agent_options()
# the agent options evaluate hands to the agent's config, and those for the env's
AGENT_FIELDS = tuple(name for name, _, _ in _OPTIONS)
EvaluateConfig = dataclasses.make_dataclass(
    "EvaluateConfig",
    _OPTIONS,
    bases=(_EvaluateRun,),
    frozen=True,
    namespace={"__doc__": _EvaluateRun.__doc__, "__module__": __name__},
)


@dataclass(frozen=True)
class TableConfig:
    """markdown results table (method x N) from run directories"""

    dirs: list[str] = arg(help="run directories", positional=True, nargs="+", metavar="DIR")


@dataclass(frozen=True)
class EvaluateForecasterConfig:
    """forecast errors (L2) and a forecast plot"""

    run: str = arg(help="forecaster run or checkpoint directory")
    data: str = arg(help="val/test recordings (vreact generate)")
    out: str | None = arg(
        None,
        "directory for errors.json and forecast.png (default: RUN/forecast_eval; required "
        "for a shipped checkpoint, which is never written into)",
    )
    max_samples: int | None = arg(None)
    plot_episodes: int = arg(4, "episodes in the forecast plot", cli=False)


def own_options(cfg: dict) -> dict:
    """An evaluate config dict ``cfg`` without the agent options its agent does not have.
    An experiment's cells share one set of planner settings (N, H) across methods; the
    methods without a planner (modelfree) never read them, and ``vreact evaluate`` itself
    refuses them."""
    from vreact.agents import registry
    from vreact.agents.interface import is_external

    agent = cfg.get("agent")
    if not isinstance(agent, str) or (agent not in registry.names() and not is_external(agent)):
        return dict(cfg)  # evaluate names the unknown agent
    have = registry.options_of(agent)
    return {k: v for k, v in cfg.items() if k not in AGENT_FIELDS or k in have}
