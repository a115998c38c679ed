"""AgentConfig validation and the make_agent factory."""

from __future__ import annotations

import pytest

from vreact.agents import AGENT_NAMES, Agent, AgentConfig, make_agent
from vreact.config import EnvConfig


def test_defaults_are_the_papers():
    cfg = AgentConfig()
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
        AgentConfig(**kw)
    for needle in needles:
        assert needle in str(e.value)


def test_replace_validates():
    cfg = AgentConfig().replace(n_samples=10, horizon=5)
    assert (cfg.n_samples, cfg.horizon) == (10, 5)
    with pytest.raises(ValueError, match="horizon"):
        cfg.replace(horizon=0)


def test_make_agent_unknown_name_lists_the_allowed():
    with pytest.raises(ValueError) as e:
        make_agent("telepathic")
    msg = str(e.value)
    assert "telepathic" in msg
    for name in AGENT_NAMES:
        assert name in msg


@pytest.mark.parametrize("name", AGENT_NAMES)
def test_make_agent_builds_each_named_agent(name, tmp_path):
    from vreact.agents import LEARNED, default_config
    from vreact.forecast.checkpoint import save_forecaster
    from vreact.forecast.model import Forecaster, ForecasterConfig

    cfg = default_config(name)  # AgentConfig() but for the long agents' own defaults
    if name in LEARNED:  # a freshly initialised forecaster of the right kind
        heads = (
            ("position",) if LEARNED[name] == "cpp" else ("position", "velocity", "acceleration")
        )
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
        cfg = AgentConfig(model=str(tmp_path / "modelfree"))
    agent = make_agent(name, cfg)
    try:
        assert isinstance(agent, Agent)
        assert agent.name == name
        assert agent.episode_stats() == {}
    finally:
        agent.close()


def test_make_agent_passes_the_configs_to_the_oracle():
    cfg = AgentConfig(n_samples=77, horizon=5, cost="l2", height_offset=0.1, seed=4)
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
        make_agent(name, AgentConfig(forecaster=str(tmp_path / "nothing")))
    wrong = ("position", "velocity", "acceleration") if name == "cpp" else ("position",)
    save_forecaster(Forecaster(ForecasterConfig(image_size=64, heads=wrong)), tmp_path)
    with pytest.raises(ValueError, match="heads"):
        make_agent(name, AgentConfig(forecaster=str(tmp_path)))
    (tmp_path / "forecaster.safetensors").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="corrupt"):
        make_agent(name, AgentConfig(forecaster=str(tmp_path)))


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
    base = AgentConfig(forecaster=str(tmp_path), sampler_run=str(tmp_path / "s"))
    caps = {}
    for cap in (None, 0, 50):
        agent = make_agent("ours-full", base.replace(policy_samples=cap))
        caps[cap] = agent.sampler.policy_samples
        agent.close()
    assert caps == {None: 12, 0: None, 50: 50}
    with pytest.raises(ValueError, match="policy_samples"):
        AgentConfig(policy_samples=-1)
