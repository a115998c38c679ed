"""The long-horizon agents: their defaults come from one place, and oracle-long catches."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from vreact.agents import AGENT_NAMES, default_config, make_agent
from vreact.agents.long import LONG_AGENTS, LONG_DEFAULTS
from vreact.agents.options import PlannerOptions
from vreact.agents.oracle import OracleAgent, free_flight, free_trajectory
from vreact.cli import main as cli_main
from vreact.config import EnvConfig
from vreact.env import DroneCatchEnv
from vreact.plan.long_horizon import LongHorizonPlanner
from vreact.task.rules import MAX_STEPS
from vreact.task.throws import Throw
from vreact.world.mujoco_world import MujocoWorld

SIZE = 16


def test_long_agents_are_registered_and_defaults_come_from_one_place():
    assert set(LONG_AGENTS) <= set(AGENT_NAMES) and set(LONG_DEFAULTS) == set(LONG_AGENTS)
    from vreact.agents.mpc_agent import plan_config

    for name in LONG_AGENTS:
        d = default_config(name).record()
        planned = dataclasses.asdict(plan_config(name, default_config(name)))
        for k, v in LONG_DEFAULTS[name].items():
            # recorded as the default, or left unset (None: not recorded) and read by the
            # planner from LONG_DEFAULTS (options added later, so records before them hold)
            assert d[k] == v if k in d else planned[k] == v, k
    assert default_config("oracle") == PlannerOptions()  # the paper's agents are unchanged
    cfg = default_config("oracle-long", iterations=1, seed=5)  # overrides win
    assert cfg.iterations == 1 and cfg.seed == 5
    assert cfg.horizon == LONG_DEFAULTS["oracle-long"]["horizon"]


@pytest.mark.parametrize("name", LONG_AGENTS)
def test_the_agent_plans_with_its_defaults(name):
    agent = make_agent(name, env_cfg=EnvConfig(image_size=64))  # the shipped forecaster's
    try:
        if name == "ours-long":
            assert agent.fit_window == LONG_DEFAULTS[name]["fit_window"]
        pc, d = agent.mpc.cfg, LONG_DEFAULTS[name]
        assert (pc.horizon, pc.n_samples, pc.iterations, pc.cost, pc.time_weight) == (
            d["horizon"],
            d["n_samples"],
            d["iterations"],
            d["cost"],
            d["time_weight"],
        )
    finally:
        agent.close()


def test_paper_costs_and_long_only_flags_are_refused_with_the_fix():
    with pytest.raises(ValueError, match="default_config"):
        make_agent("oracle-long", PlannerOptions(), EnvConfig(image_size=SIZE))
    with pytest.raises(ValueError, match="default_config"):  # a paper cost for a long agent
        make_agent("oracle-long", default_config("oracle-long", cost="l1"))
    with pytest.raises(ValueError, match="drop --iterations"):
        make_agent("oracle", default_config("oracle", iterations=2), EnvConfig(image_size=SIZE))


def test_evaluate_cli_needs_no_planner_flags(tmp_path, capsys):
    out = tmp_path / "long"
    common = ["--split", "val", "--episodes", "1", "--image-size", str(SIZE), "--no-progress"]
    assert cli_main(["evaluate", "--agent", "oracle-long", "--out", str(out), *common]) == 0
    rec = json.loads((out / "config.json").read_text())["agent_config"]
    for key, value in LONG_DEFAULTS["oracle-long"].items():
        assert rec[key] == value
    paper = tmp_path / "paper"
    assert cli_main(["evaluate", "--agent", "oracle", "--out", str(paper), *common]) == 0
    rec = json.loads((paper / "config.json").read_text())["agent_config"]
    assert (rec["horizon"], rec["n_samples"], rec["cost"]) == (3, 1000, "l1")
    assert "iterations" not in rec and "time_weight" not in rec  # old runs still resume
    capsys.readouterr()
    assert (
        cli_main(
            [
                "evaluate",
                "--agent",
                "oracle",
                "--iterations",
                "2",
                "--out",
                str(tmp_path / "x"),
                *common,
            ]
        )
        == 2
    )
    assert "drop --iterations" in capsys.readouterr().err


def test_free_flight_is_the_oracles_trajectory_with_its_landing():
    env = DroneCatchEnv(config=EnvConfig(split="test", image_size=SIZE))
    world = MujocoWorld()
    try:
        _, info = env.reset(seed=3)
        throw = Throw.from_dict(info["throw"])
        traj, landing = free_flight(world, throw)
        np.testing.assert_array_equal(traj, free_trajectory(world, throw))
        assert 1 <= landing <= MAX_STEPS + 1
        if landing <= MAX_STEPS:  # the object is near the floor (1.5 m below the start)
            assert traj[landing, 2] < -1.5 + 0.3
    finally:
        world.close()
        env.close()


def test_oracle_long_catches_test_throws():
    env_cfg = EnvConfig(split="test", image_size=SIZE)
    env = DroneCatchEnv(config=env_cfg)
    agent = make_agent("oracle-long", env_cfg=env_cfg)
    assert isinstance(agent, OracleAgent) and isinstance(agent.planner, LongHorizonPlanner)
    caught = 0
    try:
        for seed in range(3):
            obs, info = env.reset(seed=seed)
            agent.reset(obs, info, seed=seed)
            for _ in range(MAX_STEPS):
                action = agent.act(obs)
                assert action.shape == (5,) and np.all(np.abs(action) <= 1.0)
                obs, _, term, trunc, info = env.step(action)
                if term or trunc:
                    break
            caught += bool(info["caught"])
    finally:
        agent.close()
        env.close()
    assert caught == 3  # about 99 % on val (docs/models.md)


def test_ballistic_fit_recovers_a_throw_from_noisy_estimates():
    from vreact.agents.long import fit_ballistic

    rng = np.random.default_rng(0)
    dt, g = 0.02, np.array([0.0, 0.0, -9.81])
    p_now, v_now = np.array([1.0, 0.2, 0.3]), np.array([-3.0, 0.5, 1.0])
    steps = np.arange(11, 21)  # estimates of steps 11..20, "now" is 20
    t = (steps - 20)[:, None] * dt
    truth = p_now + v_now * t + 0.5 * g * t**2
    p, v = fit_ballistic(steps, truth, np.ones(10), 20, np.zeros(3), g, velocity_weight=0.0)
    np.testing.assert_allclose(p, p_now, atol=1e-9)
    np.testing.assert_allclose(v, v_now, atol=1e-7)
    noisy = truth + rng.normal(0, 0.05, truth.shape)
    p, v = fit_ballistic(steps, noisy, np.ones(10), 20, v_now + 2.0, g)
    raw_v = np.linalg.norm(np.diff(noisy, axis=0) / dt, axis=1).std()
    assert np.linalg.norm(v - v_now) < 1.0 < raw_v  # far better than differencing
    assert np.linalg.norm(p - p_now) < 0.06


def test_the_cost_names_agree_across_layers():
    from vreact.agents import options as base
    from vreact.cli import build_parser
    from vreact.plan import long_horizon

    assert base.LONG_COSTS == long_horizon.LONG_COSTS
    ev = build_parser()._subparsers._group_actions[0].choices["evaluate"]
    cost = next(a for a in ev._actions if a.dest == "cost")
    assert set(cost.choices) == set(base.COSTS + base.LONG_COSTS)


def test_ours_long_adds_its_long_heads_correction_and_passes_its_std(tmp_path):
    import torch

    from vreact.agents.learned import _rollout
    from vreact.forecast.long_head import LongHead, LongHeadConfig, save_long_head

    head = LongHead(LongHeadConfig())
    with torch.no_grad():
        head.net[-1].bias.view(-1, 4)[:, 2] = 0.5  # +0.5 m in z at every step
    save_long_head(head, tmp_path)
    env_cfg = EnvConfig(split="val", image_size=64)
    env = DroneCatchEnv(config=env_cfg)
    agents = {
        lh: make_agent("ours-long", default_config("ours-long", long_head=lh), env_cfg)
        for lh in (str(tmp_path), "none")
    }
    try:
        for lh, agent in agents.items():
            obs, info = env.reset(seed=4)
            agent.reset(obs, info, seed=0)
            fc = agent.forecast(obs)
            base = _rollout(agent.last_estimate, agent.cfg.horizon)
            if lh == "none":
                assert agent.head is None and agent.plan_extras()["sigma"] is None
                np.testing.assert_allclose(fc, base)
            else:
                scale = float(head.out_scale)
                np.testing.assert_allclose(fc - base, np.tile([0, 0, 0.5 * scale], (48, 1)),
                                           atol=1e-5)  # fmt: skip
                assert agent.plan_extras()["sigma"].shape == (48,)
                assert np.all(np.isfinite(agent.act(obs)))
    finally:
        for agent in agents.values():
            agent.close()
        env.close()
    from vreact.plan.camera import active_camera_action

    env = DroneCatchEnv(config=env_cfg)
    agent = make_agent(
        "ours-long",
        default_config("ours-long", long_head=str(tmp_path), camera_aim="ballistic"),
        env_cfg,
    )
    try:
        obs, info = env.reset(seed=4)
        agent.reset(obs, info, seed=0)
        action = agent.act(obs)
        base = _rollout(agent.last_estimate, 48)
        cam = active_camera_action(base[0], agent.last_plan.positions[0])
        np.testing.assert_allclose(action[3:], np.clip(cam, -1, 1), atol=1e-6)
        look = active_camera_action(agent.last_forecast[0], agent.last_plan.positions[0])
        assert np.abs(np.clip(look, -1, 1) - action[3:]).max() > 1e-3  # not the forecast's
    finally:
        agent.close()
        env.close()
    with pytest.raises(ValueError, match="--long-head none"):
        make_agent(
            "ours-long",
            default_config("ours-long", long_head=str(tmp_path), fit_window=4),
            env_cfg,
        )


def test_a_long_head_of_another_forecaster_is_refused(tmp_path):
    from vreact.forecast.checkpoint import save_forecaster
    from vreact.forecast.model import Forecaster, ForecasterConfig

    save_forecaster(Forecaster(ForecasterConfig(image_size=64)), tmp_path)
    cfg = default_config("ours-long", forecaster=str(tmp_path))  # the shipped head
    with pytest.raises(ValueError, match="trained on forecaster"):
        make_agent("ours-long", cfg, EnvConfig(image_size=64))
    agent = make_agent("ours-long", cfg.replace(long_head="none"), EnvConfig(image_size=64))
    assert agent.head is None
    agent.close()
