"""The paper's learned agents (:mod:`vreact.agents.learned`): a trained network's forecast
(or current-position estimate) fed to the paper's planner.

``ours-uniform`` (forecaster + motion equation, uniform action sampler), ``ours-full`` (the
same with the learned action sampler), ``me-uniform`` (the motion equation rolled from the
first estimate only), ``cpp`` (current position predictor) and ``cpp-kf`` (CPP with a
Kalman filter)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vreact.agents.options import ForecasterOptions
from vreact.agents.registry import AgentSpec, register_agent, shared
from vreact.configs.base import arg


@dataclass(frozen=True)
class OursFullConfig(ForecasterOptions):
    """ours-full: ``sampler_run``, the learned action sampler's run (None: the shipped
    one); ``policy_samples``: at most this many of the N sequences come from the sampler's
    policy, the rest uniform (None: the N it was trained with, its ``sampler.json``; 0:
    all N, the paper's release)."""

    sampler_run: str | None = arg(
        None, "learned action sampler run directory (ours-full; default: checkpoints/)"
    )
    policy_samples: int | None = arg(
        None,
        "ours-full: at most this many of the N sequences from the policy, the rest "
        "uniform (default: the N it was trained with; 0: all N, as the paper's release)",
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        p = self.policy_samples
        if p is not None and (isinstance(p, bool) or not isinstance(p, int) or p < 0):
            raise ValueError(
                "policy_samples must be an integer >= 0 (0: all N from the policy) or None "
                f"(the N the sampler was trained with), got {p!r}"
            )


def forecaster_net(name: str, cfg: ForecasterOptions, loaded=None):
    """The network agent ``name`` forecasts with (its ``forecaster`` run, or the shipped
    one of its role), in inference form, shared through ``loaded``; refuses a run of the
    other kind (a full forecaster for CPP, a current-position predictor for the others)."""
    from vreact.agents import DEFAULT_RUNS
    from vreact.agents.options import forward_of
    from vreact.agents.registry import get
    from vreact.forecast.batch_invariant import batch_invariant
    from vreact.forecast.checkpoint import load_forecaster
    from vreact.forecast.inference import inference_form

    role = get(name).role_of("forecaster")
    run = Path(cfg.forecaster) if cfg.forecaster else DEFAULT_RUNS[role]
    # on the agent's device (--device cuda: the forecaster's forwards run there, batched
    # in lockstep); the planner's and the sampler's tensors follow the same option
    device = str(getattr(cfg, "device", "cpu") or "cpu")
    # forward "invariant": one arithmetic at every batch size (vreact.forecast.batch_invariant)
    invariant = forward_of(cfg) == "invariant"

    def build():
        net = inference_form(load_forecaster(run, device="cpu")).to(device)
        return batch_invariant(net) if invariant else net

    key = ("forecaster", str(run)) + (() if device == "cpu" else (device,))
    net = shared(loaded, key + (("invariant",) if invariant else ()), build)
    wants_cpp = role == "cpp"
    if wants_cpp != (net.cfg.heads == ("position",)):
        kind = (
            "a current-position predictor (heads: position)" if wants_cpp else "a full forecaster"
        )
        raise ValueError(f"agent {name} needs {kind}, but {run} has heads {net.cfg.heads}")
    return net, run


def _simple(name: str, cls_name: str):
    def build(cfg: ForecasterOptions, env_cfg, loaded=None):
        from vreact.agents import learned

        net, _ = forecaster_net(name, cfg, loaded)
        return getattr(learned, cls_name)(cfg, env_cfg, net)

    return build


build_ours_uniform = _simple("ours-uniform", "OursUniformAgent")
build_me_uniform = _simple("me-uniform", "MEUniformAgent")
build_cpp = _simple("cpp", "CPPAgent")


def build_cpp_kf(cfg: ForecasterOptions, env_cfg, loaded=None):
    from vreact.agents import learned

    net, run = forecaster_net("cpp-kf", cfg, loaded)
    stats = learned.kf_stats(run)
    if not stats:
        return learned.CPPKalmanAgent(cfg, env_cfg, net)
    return learned.CPPKalmanAgent(
        cfg,
        env_cfg,
        net,
        process_std=float(stats["process_std"]),
        mean_displacement=stats["mean_displacement"],
        measurement_var=float(stats.get("measurement_var", learned.KF_MEASUREMENT_VAR)),
    )


def build_ours_full(cfg: OursFullConfig, env_cfg, loaded=None):
    from vreact.agents import DEFAULT_RUNS, learned
    from vreact.plan.learned_sampler import load_sampler, trained_n_samples

    net, _ = forecaster_net("ours-full", cfg, loaded)
    srun = Path(cfg.sampler_run) if cfg.sampler_run else DEFAULT_RUNS["sampler"]
    policy = shared(
        loaded, ("sampler", str(srun), cfg.device), lambda: load_sampler(srun, device=cfg.device)
    )
    return learned.ours_full(cfg, env_cfg, net, policy, trained_n_samples=trained_n_samples(srun))


for _name, _label, _config, _build, _roles in (
    ("ours-uniform", "Ours, uniform AS", ForecasterOptions, "build_ours_uniform", ("forecaster",)),
    ("cpp", "CPP", ForecasterOptions, "build_cpp", ("cpp",)),
    ("cpp-kf", "CPP + Kalman filter", ForecasterOptions, "build_cpp_kf", ("cpp",)),
    ("me-uniform", "Ours, ME, uniform AS", ForecasterOptions, "build_me_uniform", ("forecaster",)),
    ("ours-full", "Ours, full", OursFullConfig, "build_ours_full", ("forecaster", "sampler")),
):
    register_agent(AgentSpec(_name, _label, _config, f"{__name__}:{_build}", roles=_roles))
