"""``vreact train sampler``: the actor-critic update, runs, resume, refusals; ours-full."""

import json

import numpy as np
import pytest
import torch

from vreact.forecast.checkpoint import save_forecaster
from vreact.forecast.model import Forecaster, ForecasterConfig
from vreact.plan.learned_sampler import SamplerConfig, SamplerPolicy, save_sampler
from vreact.train.sampler import SamplerTrainConfig, _discounted, train, update

SIZE = 32


@pytest.fixture(scope="module")
def forecaster_run(tmp_path_factory):
    torch.manual_seed(0)
    run = tmp_path_factory.mktemp("fc")
    save_forecaster(Forecaster(ForecasterConfig(image_size=SIZE)), run)
    return run


def _cfg(fc, out, **kw):
    base = dict(
        forecaster=str(fc),
        out=str(out),
        updates=2,
        episodes_per_update=2,
        workers=1,
        val_every=2,
        val_episodes=2,
        teacher_samples=200,
        image_size=SIZE,
    )
    base.update(kw)
    return SamplerTrainConfig.for_preset("cpu", **base)


def test_discounted_returns():
    np.testing.assert_allclose(_discounted(np.array([0.0, 0.0, 1.0]), 0.5), [0.25, 0.5, 1.0])


def _batch(n=64, action=0.6, teacher=-0.4):
    rng = np.random.default_rng(0)
    return [
        {
            "inputs": rng.normal(size=(n, 15)).astype(np.float32),
            "features": rng.normal(size=(n, 256)).astype(np.float32),
            "actions": np.full((n, 3), action, np.float32),
            "rewards": np.r_[np.zeros(n - 1), 1.0].astype(np.float32),
            "teacher": np.full((n, 3), teacher, np.float32),
        }
    ]


def test_update_raises_the_probability_of_rewarded_actions():
    torch.manual_seed(0)
    # the policy-gradient term alone (no value, entropy or imitation terms): with positive
    # returns and an untrained critic every advantage is positive
    cfg = SamplerTrainConfig(
        forecaster="x",
        out="y",
        imitation_weight=0.0,
        value_weight=0.0,
        entropy_weight=0.0,
        lr=1e-2,
    )
    pol = SamplerPolicy(SamplerConfig())
    with torch.no_grad():
        pol.value.weight.zero_()
        pol.value.bias.fill_(-1.0)
    opt = torch.optim.Adam(pol.parameters(), lr=cfg.lr)
    eps = _batch()
    x, f = torch.from_numpy(eps[0]["inputs"]), torch.from_numpy(eps[0]["features"])
    a = torch.from_numpy(eps[0]["actions"])
    with torch.no_grad():
        before = float(pol.log_prob(*pol(x, f)[:2], a).mean())
    for _ in range(30):
        terms = update(pol, opt, eps, cfg)
    with torch.no_grad():
        after = float(pol.log_prob(*pol(x, f)[:2], a).mean())
    assert after > before + 0.5
    assert terms["grad_norm"] >= 0 and np.isfinite(terms["value_loss"])


def test_imitation_pulls_the_mean_to_the_teacher():
    torch.manual_seed(0)
    cfg = SamplerTrainConfig(forecaster="x", out="y", imitation_weight=1.0, lr=1e-2)
    pol = SamplerPolicy(SamplerConfig())
    opt = torch.optim.Adam(pol.parameters(), lr=cfg.lr)
    eps = _batch(teacher=-0.4)
    for _ in range(60):
        terms = update(pol, opt, eps, cfg)
    with torch.no_grad():
        x, f = torch.from_numpy(eps[0]["inputs"]), torch.from_numpy(eps[0]["features"])
        mean, _, _ = pol(x, f)
    assert abs(float(mean.mean()) + 0.4) < 0.15
    assert terms["imitation"] < 0.1


def _trained_after_updates(threads: int) -> dict:
    torch.manual_seed(0)
    cfg = SamplerTrainConfig(forecaster="x", out="y", imitation_weight=1.0, epochs=2)
    pol = SamplerPolicy(SamplerConfig())
    opt = torch.optim.Adam(pol.parameters(), lr=cfg.lr)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        for _ in range(3):
            update(pol, opt, _batch(n=3000), cfg)
        assert torch.get_num_threads() == threads  # the caller's setting is restored
    finally:
        torch.set_num_threads(before)
    return {k: v.clone() for k, v in pol.state_dict().items()}


def test_update_does_not_depend_on_the_thread_count():
    # a multi-threaded float sum adds in another order; RL training amplifies that bit-level
    # difference into another policy, so the update runs on one thread on every machine
    one, two = _trained_after_updates(1), _trained_after_updates(2)
    for k in one:
        assert torch.equal(one[k], two[k]), k


def test_train_writes_checkpoints_and_resumes(forecaster_run, tmp_path):
    run = tmp_path / "s"
    s = train(_cfg(forecaster_run, run), progress=False)
    log = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines()]
    assert [r["update"] for r in log] == [1, 2]
    assert "val_success" in log[-1] and 0 <= s["best_val_success"] <= 1
    for name in ("sampler.safetensors", "last.safetensors", "state.pt", "sampler.json"):
        assert (run / name).is_file()
    # the config file describes the best weights, not the latest ones saved after them
    meta = json.loads((run / "sampler.json").read_text())
    assert meta["val_success"] == s["best_val_success"] and meta["update"] == 2
    # resume: one more update, not three
    train(_cfg(forecaster_run, run, updates=3), progress=False)
    log = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines()]
    assert [r["update"] for r in log] == [1, 2, 3]
    with pytest.raises(ValueError, match="different config, differing in lr"):
        train(_cfg(forecaster_run, run, lr=0.5), progress=False)
    # moved, with another worker count: the same run (nothing left to train)
    moved = tmp_path / "moved"
    run.rename(moved)
    train(_cfg(forecaster_run, moved, updates=3, workers=2), progress=False)
    log = [json.loads(x) for x in (moved / "log.jsonl").read_text().splitlines()]
    assert [r["update"] for r in log] == [1, 2, 3]


def test_bad_input_is_refused(tmp_path):
    from vreact.train.sampler import main

    with pytest.raises(ValueError, match="forecaster"):
        main({"out": str(tmp_path)})
    with pytest.raises(ValueError, match="unknown sampler options"):
        main({"out": str(tmp_path), "forecaster": "x", "bogus": 1})
    with pytest.raises(ValueError, match="preset"):
        SamplerTrainConfig.for_preset("gpu", forecaster="x", out="y")
    with pytest.raises(FileNotFoundError):
        train(SamplerTrainConfig(forecaster=str(tmp_path / "none"), out=str(tmp_path / "o")))
    with pytest.raises(ValueError, match="unknown object category"):
        SamplerTrainConfig(forecaster="x", out="y", categories="teapot,unicorn")
    with pytest.raises(ValueError, match="movement_noise"):
        SamplerTrainConfig(forecaster="x", out="y", movement_noise=-0.1)


def test_rollouts_run_under_the_training_condition():
    cfg = SamplerTrainConfig(forecaster="x", out="y", movement_noise=0.05, categories="seen")
    env = cfg.env_config("val")
    assert env.split == "val" and env.movement_noise == 0.05
    assert len(env.categories) == 15
    assert SamplerTrainConfig(forecaster="x", out="y").env_config("train").categories is None


def test_ours_full_refuses_a_sampler_of_another_forecaster_or_limits(forecaster_run, tmp_path):
    from vreact.agents import make_agent
    from vreact.agents.zoo.learned import OursFullConfig
    from vreact.config import EnvConfig
    from vreact.forecast.checkpoint import load_forecaster
    from vreact.plan.learned_sampler import forecaster_fingerprint

    fid = forecaster_fingerprint(load_forecaster(forecaster_run))
    env_cfg = EnvConfig(image_size=SIZE)
    cases = [
        (SamplerConfig(forecaster_id="0123456789abcdef"), "trained against forecaster"),
        (SamplerConfig(forecaster_id=fid, max_acceleration=12.5), "action limits"),
        (SamplerConfig(forecaster_id=fid, horizon=5), "H = 5"),
    ]
    for i, (scfg, msg) in enumerate(cases):
        save_sampler(SamplerPolicy(scfg), tmp_path / str(i))
        acfg = OursFullConfig(forecaster=str(forecaster_run), sampler_run=str(tmp_path / str(i)))
        with pytest.raises(ValueError, match=msg):
            make_agent("ours-full", acfg, env_cfg)
    save_sampler(SamplerPolicy(SamplerConfig(forecaster_id=fid)), tmp_path / "ok")
    acfg = OursFullConfig(
        forecaster=str(forecaster_run), sampler_run=str(tmp_path / "ok"), n_samples=10
    )
    agent = make_agent("ours-full", acfg, env_cfg)
    assert agent.name == "ours-full"


def test_ours_full_plays_an_episode(forecaster_run, tmp_path, make_env):
    from vreact.agents import make_agent
    from vreact.agents.zoo.learned import OursFullConfig
    from vreact.config import EnvConfig
    from vreact.forecast.checkpoint import load_forecaster
    from vreact.plan.learned_sampler import forecaster_fingerprint

    fid = forecaster_fingerprint(load_forecaster(forecaster_run))
    save_sampler(SamplerPolicy(SamplerConfig(forecaster_id=fid)), tmp_path)
    acfg = OursFullConfig(forecaster=str(forecaster_run), sampler_run=str(tmp_path), n_samples=10)
    agent = make_agent("ours-full", acfg, EnvConfig(image_size=SIZE))
    env = make_env(image_size=SIZE, split="test")
    obs, info = env.reset(seed=0)
    agent.reset(obs, info, seed=0)
    for _ in range(5):
        a = agent.act(obs)
        assert a.shape == (5,) and np.all(np.abs(a) <= 1)
        assert agent.sampler.last is not None  # the learned sampler was used
        obs, *_ = env.step(a)


def test_a_run_from_before_an_option_existed_resumes(tmp_path):
    import dataclasses
    import json

    from vreact.train.sampler import _check_existing

    cfg = SamplerTrainConfig(forecaster="x", out=str(tmp_path))
    old = dataclasses.asdict(cfg)
    del old["movement_noise"], old["categories"]  # written before these options existed
    (tmp_path / "train_config.json").write_text(json.dumps(old))
    _check_existing(tmp_path, cfg)  # the missing options had their defaults: same run
    with pytest.raises(ValueError, match="movement_noise"):
        _check_existing(tmp_path, dataclasses.replace(cfg, movement_noise=0.1))


def test_in_process_and_pooled_rollouts_train_the_same_sampler(forecaster_run, tmp_path):
    from safetensors.torch import load_file

    one = tmp_path / "one"
    two = tmp_path / "two"
    train(_cfg(forecaster_run, one, updates=1, val_every=1), progress=False)
    train(_cfg(forecaster_run, two, updates=1, val_every=1, workers=2), progress=False)
    a, b = load_file(one / "last.safetensors"), load_file(two / "last.safetensors")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    la, lb = ((p / "log.jsonl").read_text() for p in (one, two))
    assert la == lb


def test_lockstep_rollouts_play_the_episodes_one_by_one_would(forecaster_run):
    from dataclasses import asdict

    from vreact.train import sampler as ts

    cfg = _cfg(forecaster_run, "-")
    torch.manual_seed(0)
    net = Forecaster(ForecasterConfig(image_size=SIZE))
    policy = SamplerPolicy(ts._sampler_config(cfg, net))
    tasks = ts._episode_tasks(cfg, ts._weights(policy), "train", [0, 1, 2], 0, True)
    worker = ts.Rollouts(asdict(cfg))
    try:
        single = [worker.run(t) for t in tasks]
        alone = worker.run(tasks[:1])  # a group of one: the same forward as one by one
        group = worker.run(tasks)
        again = worker.run(tasks)
    finally:
        worker.close()
    assert alone[0].keys() == single[0].keys()
    assert all(np.array_equal(alone[0][k], single[0][k]) for k in single[0])
    assert [len(e["rewards"]) for e in group] == [len(e["rewards"]) for e in again]
    for a, b in zip(group, again, strict=True):
        assert all(np.array_equal(a[k], b[k]) for k in a)  # reproducible
    for g, s in zip(group, single, strict=True):  # the same episodes (batched forwards
        assert g.keys() == s.keys()  # may differ in the last bits, then in the actions)
        assert np.allclose(g["inputs"][0], s["inputs"][0], atol=1e-4)
        assert np.allclose(g["teacher"][0], s["teacher"][0], atol=0.2)


def test_lockstep_groups_do_not_depend_on_the_worker_count(forecaster_run, tmp_path, monkeypatch):
    from safetensors.torch import load_file

    from vreact.train import sampler as ts

    monkeypatch.setattr(ts, "LOCKSTEP", 2)  # 4 episodes: 2 groups, one per worker
    runs = {w: tmp_path / f"w{w}" for w in (1, 2)}
    for w, out in runs.items():
        train(_cfg(forecaster_run, out, updates=1, val_every=1, episodes_per_update=4, workers=w))
    a, b = (load_file(p / "last.safetensors") for p in runs.values())
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert (runs[1] / "log.jsonl").read_text() == (runs[2] / "log.jsonl").read_text()


def test_lockstep_group_size_comes_from_the_preset(forecaster_run):
    from vreact.train import sampler as ts

    cpu = _cfg(forecaster_run, "-")
    paper = SamplerTrainConfig.for_preset("paper", forecaster=str(forecaster_run), out="-")
    assert ts.lockstep(cpu) == 8 and ts.lockstep(paper) == 1  # paper: one per worker
    groups = ts.group_tasks(list(range(19)), ts.lockstep(cpu))
    assert [len(g) for g in groups] == [8, 8, 3] and sum(groups, []) == list(range(19))
