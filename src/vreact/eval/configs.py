"""The configs of the evaluation jobs ``vreact evaluate``, ``vreact table`` and ``vreact
evaluate-forecaster`` (fields, help and defaults: the command line is generated from them,
see :mod:`vreact.configs`).

``evaluate``'s planner settings (n_samples, horizon, ...) left None take the agent's
(:func:`vreact.agents.default_config`), its env settings left None the env's
(:class:`vreact.config.EnvConfig`), and its frame size is the one its model's checkpoint
records (:mod:`vreact.agents.models`).
"""

from __future__ import annotations

from dataclasses import dataclass

from vreact.agents.base import COSTS, LONG_COSTS, SAMPLERS, AgentConfig
from vreact.config import CAMERA_MODES, check_image_size
from vreact.configs import arg, backend_arg, ray_address_arg

# fields handed to AgentConfig and to EnvConfig (the others say how to run)
AGENT_FIELDS = ("n_samples", "horizon", "cost", "sampler", "height_offset", "position_model")
AGENT_FIELDS += ("device", "forecaster", "sampler_run", "model", "policy_samples")
AGENT_FIELDS += ("iterations", "time_weight", "fit_window", "long_head", "uncertainty_weight")
AGENT_FIELDS += ("camera_aim",)
ENV_FIELDS = ("image_size", "camera_mode", "mobility", "movement_noise", "categories")
ENV_FIELDS += ("proprioception", "launch_tau")


@dataclass(frozen=True)
class EvaluateConfig:
    """evaluate an agent on K throws x R repeats (resumable)"""

    agent: str = arg(help="oracle, still, random, ...")
    out: str = arg(help="run directory (resumed if it exists)")
    split: str = arg("test", choices=("val", "test"))
    episodes: int = arg(100, "K throws (the same every repeat)")
    n_samples: int | None = arg(None, f"N (default: the agent's, {AgentConfig.n_samples})")
    horizon: int | None = arg(None, f"H (default: the agent's, {AgentConfig.horizon})")
    iterations: int | None = arg(
        None, "CEM iterations of the long-horizon agents (oracle-long, ours-long)"
    )
    time_weight: float | None = arg(
        None,
        "long-horizon agents: cost per second until the catch (prefers early catches)",
    )
    fit_window: int | None = arg(
        None, "ours-long: past position estimates in its ballistic fit (0: none)"
    )
    long_head: str | None = arg(
        None,
        "ours-long: learned correction to its rollout (a `vreact train long-head` run; "
        "default: the shipped one; none: the ballistic rollout)",
    )
    uncertainty_weight: float | None = arg(
        None,
        "long-horizon agents: cost per m of the forecast's predicted std (ours-long with a "
        "long head)",
    )
    camera_aim: str | None = arg(
        None,
        "ours-long with a long head: the camera looks at its corrected forecast or at the "
        "ballistic rollout",
        choices=("forecast", "ballistic"),
    )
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
    cost: str | None = arg(
        None,
        "l1 (default) / l2: the paper's MPC; catch (their default) / min / sum / "
        "terminal: the long-horizon agents",
        choices=COSTS + LONG_COSTS,
    )
    sampler: str | None = arg(None, "default uniform", choices=SAMPLERS)
    device: str | None = arg(None, "planner device (cpu, cuda)")
    forecaster: str | None = arg(
        None, "forecaster run directory (learned agents; default: checkpoints/)"
    )
    sampler_run: str | None = arg(
        None, "learned action sampler run directory (ours-full; default: checkpoints/)"
    )
    policy_samples: int | None = arg(
        None,
        "ours-full: at most this many of the N sequences from the policy, the rest "
        "uniform (default: the N it was trained with; 0: all N, as the paper's release)",
    )
    model: str | None = arg(
        None, "model-free policy run directory (modelfree; default: checkpoints/)"
    )
    progress: bool = arg(True, flag="--no-progress")
    height_offset: float | None = arg(None, "m below the forecast the MPC aims", cli=False)
    position_model: str | None = arg(None, "exact | euler", cli=False)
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
        """The AgentConfig fields set (None: the agent's default)."""
        return {k: getattr(self, k) for k in AGENT_FIELDS if getattr(self, k) is not None}

    def env_overrides(self) -> dict:
        """The EnvConfig fields set (None: the env's default)."""
        return {k: getattr(self, k) for k in ENV_FIELDS if getattr(self, k) is not None}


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
