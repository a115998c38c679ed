"""Agent configs (validation, each agent only its own options) and the make_agent factory."""

from __future__ import annotations

import pytest

from vreact.agents import AGENT_NAMES, Agent, default_config, make_agent, registry
from vreact.agents.options import ForecasterOptions, PlannerOptions
from vreact.agents.zoo.learned import OursFullConfig
from vreact.config import EnvConfig


def test_defaults_are_the_papers():
    cfg = default_config("ours-uniform")
    assert (cfg.n_samples, cfg.horizon, cfg.cost) == (1000, 3, "l1")
    assert (cfg.sampler, cfg.position_model) == ("uniform", "exact")


@pytest.mark.parametrize(
    "kw, needles",
    [
        ({"n_samples": 0}, ["n_samples", "0"]),
        ({"n_samples": -5}, ["n_samples", "-5"]),
        ({"n_samples": 2.5}, ["n_samples", "2.5"]),
        ({"n_samples": True}, ["n_samples", "True"]),
        ({"horizon": 0}, ["horizon", "0"]),
        ({"horizon": -1}, ["horizon", "-1"]),
        ({"horizon": "3"}, ["horizon", "'3'"]),
        ({"cost": "l3"}, ["'l3'", "l1", "l2"]),
        ({"sampler": "gaussian"}, ["'gaussian'", "uniform", "discrete"]),
        ({"position_model": "rk4"}, ["'rk4'", "exact", "euler"]),
        ({"height_offset": float("nan")}, ["height_offset", "nan"]),
        ({"height_offset": float("inf")}, ["height_offset", "inf"]),
    ],
)
def test_invalid_values_raise_naming_the_value(kw, needles):
    with pytest.raises(ValueError) as e:
        PlannerOptions(**kw)
    for needle in needles:
        assert needle in str(e.value)


def test_replace_validates():
    cfg = PlannerOptions().replace(n_samples=10, horizon=5)
    assert (cfg.n_samples, cfg.horizon) == (10, 5)
    with pytest.raises(ValueError, match="horizon"):
        cfg.replace(horizon=0)
    with pytest.raises(ValueError, match="no option forecaster"):
        cfg.replace(forecaster="runs/f")  # the oracle's planner has no forecaster


def test_make_agent_unknown_name_lists_the_allowed():
    with pytest.raises(ValueError) as e:
        make_agent("telepathic")
    msg = str(e.value)
    assert "telepathic" in msg
    for name in AGENT_NAMES:
        assert name in msg


@pytest.mark.parametrize("name", AGENT_NAMES)
def test_make_agent_builds_each_named_agent(name, tmp_path):
    from vreact.forecast.checkpoint import save_forecaster
    from vreact.forecast.model import Forecaster, ForecasterConfig

    cfg = default_config(name)  # its registered config's defaults
    role = registry.get(name).role_of("forecaster")
    if role is not None:  # a freshly initialised forecaster of the right kind
        heads = ("position",) if role == "cpp" else ("position", "velocity", "acceleration")
        net = Forecaster(ForecasterConfig(image_size=64, heads=heads))
        save_forecaster(net, tmp_path)
        cfg = cfg.replace(forecaster=str(tmp_path))
        if name == "ours-full":  # and a fresh sampler trained "against" it
            from vreact.plan.learned_sampler import (
                SamplerConfig,
                SamplerPolicy,
                forecaster_fingerprint,
                save_sampler,
            )

            scfg = SamplerConfig(forecaster_id=forecaster_fingerprint(net))
            save_sampler(SamplerPolicy(scfg), tmp_path / "sampler")
            cfg = cfg.replace(sampler_run=str(tmp_path / "sampler"))
        if name == "ours-long":  # and a fresh long head "trained" on its embedding
            from vreact.forecast.long_head import LongHead, LongHeadConfig, save_long_head
            from vreact.plan.learned_sampler import forecaster_fingerprint

            extra = {"forecaster_id": forecaster_fingerprint(net)}
            save_long_head(LongHead(LongHeadConfig()), tmp_path / "head", extra)
            cfg = cfg.replace(long_head=str(tmp_path / "head"))
    if name == "modelfree":  # a freshly initialised policy run
        from vreact.train.modelfree import ModelFreeConfig, init_run

        init_run(ModelFreeConfig(out=str(tmp_path / "modelfree"), image_size=64))
        cfg = default_config("modelfree", model=str(tmp_path / "modelfree"))
    agent = make_agent(name, cfg)
    try:
        assert isinstance(agent, Agent)
        assert agent.name == name
        assert agent.episode_stats() == {}
    finally:
        agent.close()


def test_make_agent_passes_the_configs_to_the_oracle():
    cfg = PlannerOptions(n_samples=77, horizon=5, cost="l2", height_offset=0.1, seed=4)
    agent = make_agent("oracle", cfg, EnvConfig(mobility=0.5, image_size=16))
    try:
        assert agent.cfg is cfg
        assert (agent.mpc.n_samples, agent.mpc.horizon, agent.mpc.cost) == (77, 5, "l2")
        assert agent.mpc.height_offset == pytest.approx(0.1)
        assert agent.model.max_acceleration == pytest.approx(12.5)
        assert agent.sampler.max_acceleration == pytest.approx(12.5)
    finally:
        agent.close()


@pytest.mark.parametrize("name", ["ours-uniform", "cpp"])
def test_learned_agents_refuse_missing_or_mismatched_forecasters(name, tmp_path):
    from vreact.forecast.checkpoint import save_forecaster
    from vreact.forecast.model import Forecaster, ForecasterConfig

    with pytest.raises(FileNotFoundError, match="vreact train forecaster"):
        make_agent(name, ForecasterOptions(forecaster=str(tmp_path / "nothing")))
    wrong = ("position", "velocity", "acceleration") if name == "cpp" else ("position",)
    save_forecaster(Forecaster(ForecasterConfig(image_size=64, heads=wrong)), tmp_path)
    with pytest.raises(ValueError, match="heads"):
        make_agent(name, ForecasterOptions(forecaster=str(tmp_path)))
    (tmp_path / "forecaster.safetensors").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="corrupt"):
        make_agent(name, ForecasterOptions(forecaster=str(tmp_path)))


def test_ours_full_caps_the_policy_at_its_training_n_unless_told(tmp_path):
    from vreact.forecast.checkpoint import save_forecaster
    from vreact.forecast.model import Forecaster, ForecasterConfig
    from vreact.plan.learned_sampler import (
        SamplerConfig,
        SamplerPolicy,
        forecaster_fingerprint,
        save_sampler,
    )

    net = Forecaster(ForecasterConfig(image_size=64))
    save_forecaster(net, tmp_path)
    scfg = SamplerConfig(forecaster_id=forecaster_fingerprint(net))
    save_sampler(SamplerPolicy(scfg), tmp_path / "s", extra={"train_config": {"n_samples": 12}})
    base = OursFullConfig(forecaster=str(tmp_path), sampler_run=str(tmp_path / "s"))
    caps = {}
    for cap in (None, 0, 50):
        agent = make_agent("ours-full", base.replace(policy_samples=cap))
        caps[cap] = agent.sampler.policy_samples
        agent.close()
    assert caps == {None: 12, 0: None, 50: 50}
    with pytest.raises(ValueError, match="policy_samples"):
        OursFullConfig(policy_samples=-1)


def test_each_agent_has_only_its_own_options():
    """An option an agent would ignore is refused by name, with the agents that have it."""
    with pytest.raises(ValueError, match="sampler_run applies to ours-full only, not oracle"):
        default_config("oracle", sampler_run="runs/s")
    with pytest.raises(ValueError, match="n_samples applies to .*not modelfree"):
        default_config("modelfree", n_samples=10)
    with pytest.raises(ValueError, match="takes a PlannerOptions, not a ForecasterOptions"):
        make_agent("oracle", ForecasterOptions())  # another agent's config
    assert "n_samples" not in registry.get("still").options
    assert registry.get("ours-full").options[-2:] == ("sampler_run", "policy_samples")


def test_records_from_before_the_registry_read_as_the_agents_own_config():
    """A config.json written with the one shared AgentConfig (every field for every agent)
    reads as the agent's own config; a set option it could not have read is refused."""
    legacy = {
        "n_samples": 1000, "horizon": 3, "cost": "l1", "height_offset": 0.25,
        "sampler": "uniform", "position_model": "exact", "seed": 0, "device": "cpu",
        "forecaster": None, "sampler_run": None, "model": None, "policy_samples": None,
    }  # fmt: skip
    assert registry.from_record("still", legacy) == default_config("still")
    assert registry.from_record("oracle", legacy) == default_config("oracle")
    # the same, less ``forward``: a record made before it means torch's own arithmetic
    now = default_config("ours-uniform").record()
    assert now.pop("forward") == "invariant"
    assert registry.normalized_record("ours-uniform", legacy) == now
    assert registry.from_record("ours-uniform", legacy).forward is None
    with pytest.raises(ValueError, match="sampler_run applies to ours-full only"):
        registry.from_record("oracle", {**legacy, "sampler_run": "runs/s"})


def test_a_run_recorded_before_the_registry_resumes(tmp_path):
    """A run directory whose config.json holds the old shared AgentConfig (every field for
    every agent) is resumed (and extended) by the same command, not refused as different."""
    import json

    from vreact.eval.evaluate import evaluate

    def run(episodes):
        cfg = default_config("random", seed=0)
        env = EnvConfig(split="val", image_size=16)
        return evaluate("random", cfg, env, episodes=episodes, out=tmp_path, progress=False)

    run(2)
    path = tmp_path / "config.json"
    saved = json.loads(path.read_text())
    saved["agent_config"] = {
        "n_samples": 1000, "horizon": 3, "cost": "l1", "height_offset": 0.25,
        "sampler": "uniform", "position_model": "exact", "seed": 0, "device": "cpu",
        "forecaster": None, "sampler_run": None, "model": None, "policy_samples": None,
    }  # fmt: skip
    path.write_text(json.dumps(saved))
    assert run(3)["episodes_done"] == 3  # resumed: the two recorded, one more played
