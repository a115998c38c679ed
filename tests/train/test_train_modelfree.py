"""Model-free baseline training: config checks, the frames extractor, a tiny A2C run that
checkpoints, resumes and refuses to mix runs, and safe policy loading."""

import json
import shutil

import numpy as np
import pytest
import torch
from torch import nn

from vreact.config import EnvConfig
from vreact.modelfree.policy import FramesExtractor, ModelFreeConfig, load_policy, policy_spaces
from vreact.train import modelfree as mf
from vreact.train.modelfree import main, restore_checkpoint

S = 32  # px


def _cfg(out, **kw):
    base = dict(
        out=str(out),
        n_envs=1,
        image_size=S,
        n_steps=8,
        total_timesteps=64,
        checkpoint_every=64,
        progress=False,
    )
    return {**base, **kw}


def _curve(run):
    return [json.loads(x) for x in (run / "curve.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def run64(tmp_path_factory):
    """A finished tiny A2C run: 64 env steps in one chunk (each chunk starts fresh
    episodes, so a chunk longer than an episode, 50 steps, sees one end)."""
    run = tmp_path_factory.mktemp("mf") / "run"
    summary = main(_cfg(run))
    return run, summary


# ---------------------------------------------------------------------------- config
@pytest.mark.parametrize(
    "kw, match",
    [
        ({"algo": "dqn"}, "allowed: a2c, ppo"),
        ({"backbone": "resnet"}, "allowed: small_cnn, mobilenet_v2"),
        ({"norm": "layer"}, "allowed: group, batch"),
        ({"start_method": "fork"}, "allowed: spawn, forkserver"),
        ({"total_timesteps": 0}, "total_timesteps must be an integer >= 1"),
        ({"n_envs": 1.5}, "n_envs must be an integer"),
        ({"learning_rate": -1.0}, r"learning_rate \(--lr\) must be"),
        ({"gamma": 1.5}, "gamma must be in"),
        ({"max_grad_norm": 0.0}, "max_grad_norm must be"),
        ({"image_size": 8}, "image_size must be an integer in"),
        ({"split": "holdout"}, "unknown split"),
        ({"algo": "ppo", "batch_size": 1}, "batch_size"),
        ({"batch_size": 8}, "batch_size is a ppo setting"),
    ],
)
def test_bad_config_values_are_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        ModelFreeConfig(out="r", **kw)


def test_presets_and_algorithm_defaults():
    with pytest.raises(ValueError, match="allowed: cpu, paper"):
        ModelFreeConfig.for_preset("gpu", out="r")
    cpu = ModelFreeConfig.for_preset("cpu", out="r")
    assert (cpu.backbone, cpu.image_size, cpu.n_envs, cpu.total_timesteps) == (
        "small_cnn",
        64,
        2,
        300_000,
    )
    assert (cpu.n_steps, cpu.learning_rate, cpu.gae_lambda) == (5, 7e-4, 1.0)
    paper = ModelFreeConfig.for_preset("paper", out="r", seed=3, n_envs=None)
    assert (paper.backbone, paper.image_size, paper.n_envs) == ("mobilenet_v2", 300, 16)
    assert paper.total_timesteps == 12_000_000 and paper.learning_rate == 7e-4
    assert paper.seed == 3 and paper.preset == "paper"
    ppo = ModelFreeConfig(out="r", algo="ppo")
    assert ppo.n_steps == 128 and ppo.learning_rate == 2.5e-4 and ppo.batch_size == 64
    assert ModelFreeConfig.for_preset("paper", out="r", algo="ppo").learning_rate == 2.5e-4


def test_main_rejects_unknown_options_and_needs_out(tmp_path):
    with pytest.raises(ValueError, match=r"unknown model-free training options \['lr'\]"):
        main({"out": str(tmp_path / "r"), "lr": 1e-3})
    with pytest.raises(ValueError, match="needs --out"):
        main({"preset": "cpu"})


# ---------------------------------------------------------------------------- network
def test_policy_spaces_match_the_env(make_env):
    env = make_env(image_size=S)
    obs_space, act_space = policy_spaces(S)
    assert obs_space == env.observation_space and act_space == env.action_space


@pytest.mark.parametrize("norm", ["group", "batch"])
def test_extractor_normalizes_frames_and_gives_256_features(norm):
    policy = mf.build_policy(ModelFreeConfig(out="r", image_size=S, norm=norm))
    ext = policy.features_extractor
    assert isinstance(ext, FramesExtractor) and ext.features_dim == 256
    kinds = {type(m) for m in ext.modules()}
    assert (nn.BatchNorm2d in kinds) == (norm == "batch")
    assert (nn.GroupNorm in kinds) == (norm == "group")
    seen = []
    ext.backbone.register_forward_pre_hook(lambda m, args: seen.append(args[0].clone()))
    frames = np.random.default_rng(0).integers(0, 256, (3, 9, S, S), dtype=np.uint8)
    frames[0, 0, 0, 0], frames[0, 0, 0, 1] = 0, 255
    obs, _ = policy.obs_to_tensor({"frames": frames})  # SB3's own preprocessing path
    with torch.no_grad():
        feats = policy.extract_features(obs, ext)
    assert feats.shape == (3, 256)
    x = seen[0]
    torch.testing.assert_close(x, torch.as_tensor(frames).float() / 255.0 - 0.5)
    assert float(x.min()) == -0.5 and float(x.max()) == 0.5


def test_extractor_needs_nine_channel_frames():
    from gymnasium import spaces

    bad = spaces.Dict({"frames": spaces.Box(0, 255, (3, S, S), dtype=np.uint8)})
    with pytest.raises(ValueError, match=r"\(9, S, S\)"):
        FramesExtractor(bad)


# ---------------------------------------------------------------------------- training
def test_a_tiny_run_writes_checkpoints_curve_and_summary(run64):
    run, summary = run64
    for name in ("config.json", "policy.safetensors", "state.pt", "progress.json"):
        assert (run / name).is_file(), name
    assert [r["num_timesteps"] for r in _curve(run)] == [64]
    progress = json.loads((run / "progress.json").read_text())
    assert progress["num_timesteps"] == 64 and progress["episodes"] == summary["episodes"]
    assert summary["num_timesteps"] == 64 and summary["resumed_from"] == 0
    assert summary["episodes"] >= 1  # an episode lasts at most 50 steps
    assert 0.0 <= summary["success_rate"] <= 1.0
    assert (run / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list((run / "tb").glob("events.out.tfevents.*"))
    assert json.loads((run / "config.json").read_text())["image_size"] == S
    opt = torch.load(run / "state.pt", weights_only=True)["optimizer"]
    assert opt["state"], "optimizer state should hold RMSprop statistics after updates"
    # the weights' sha256 is in config.json, and loading checks it
    from vreact.checks import sha256

    cfg = json.loads((run / "config.json").read_text())
    assert cfg["weights_sha256"]["policy.safetensors"] == sha256(run / "policy.safetensors")


def test_resume_continues_from_the_saved_step_count(run64, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(run64[0], run)
    # a row past the checkpoint (as if interrupted between the two writes) is dropped
    with (run / "curve.jsonl").open("a") as f:
        f.write(json.dumps({"num_timesteps": 96, "frames": 96, "success_rate": 0.5}) + "\n")
    summary = main(_cfg(run, total_timesteps=128))
    assert summary["resumed_from"] == 64 and summary["num_timesteps"] == 128
    rows = _curve(run)
    assert [r["num_timesteps"] for r in rows] == [64, 128]
    assert "chunk_episodes" in rows[1] and "seconds" in rows[1]  # the real row, not the stale one
    assert summary["episodes"] >= run64[1]["episodes"]
    assert json.loads((run / "progress.json").read_text())["num_timesteps"] == 128
    # nothing left to do: a rerun trains no more steps
    again = main(_cfg(run, total_timesteps=128))
    assert again["num_timesteps"] == 128 and len(_curve(run)) == 2


def test_a_changed_config_is_refused(run64, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(run64[0], run)
    msg = r"differing in learning_rate \(learning_rate: 0.0007 there, 0.001 now.*start fresh"
    with pytest.raises(ValueError, match=msg):
        main(_cfg(run, learning_rate=1e-3))


def test_restore_and_load_policy_round_trip(tmp_path):
    cfg = ModelFreeConfig(**{k: v for k, v in _cfg(tmp_path / "r").items() if k != "progress"})
    run = tmp_path / "r"
    run.mkdir()
    (run / "config.json").write_text(json.dumps(cfg.to_dict()))
    venv = mf.make_vec_env(cfg)
    try:
        model = mf.build_model(cfg, venv)
        fresh = {k: v.clone() for k, v in model.policy.state_dict().items()}
        model.learn(16)
        mf.save_checkpoint(model, run, {"num_timesteps": model.num_timesteps, "episodes": 0})
        trained = model.policy.state_dict()
        assert any(not torch.equal(fresh[k], trained[k]) for k in fresh)  # it learned
        frames = np.random.default_rng(1).integers(0, 256, (4, 9, S, S), dtype=np.uint8)
        want, _ = model.policy.predict({"frames": frames}, deterministic=True)

        policy, loaded_cfg = load_policy(run)
        assert loaded_cfg == cfg and not policy.training
        got, _ = policy.predict({"frames": frames}, deterministic=True)
        np.testing.assert_array_equal(got, want)
        assert np.abs(want).max() <= 1.0

        other = mf.build_model(cfg, venv, seed=5)
        restore_checkpoint(other, run)
        assert other.num_timesteps == 16
        for k, v in trained.items():
            assert torch.equal(other.policy.state_dict()[k], v), k
        a, b = other.policy.optimizer.state_dict(), model.policy.optimizer.state_dict()
        for i, st in b["state"].items():
            torch.testing.assert_close(a["state"][i]["square_avg"], st["square_avg"])
    finally:
        venv.close()


def test_missing_or_corrupt_checkpoints_are_clear_errors(run64, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(run64[0], run)
    with pytest.raises(ValueError, match=f"trained on {S} px .* env renders 64 px"):
        load_policy(run, EnvConfig(image_size=64))
    (run / "policy.safetensors").write_bytes(b"not a safetensors file")
    with pytest.raises(ValueError, match="corrupt or mismatched.*policy.safetensors"):
        load_policy(run)
    (run / "policy.safetensors").unlink()
    with pytest.raises(FileNotFoundError, match="vreact train modelfree --out"):
        load_policy(run)
    (run / "config.json").unlink()
    with pytest.raises(FileNotFoundError, match="config.json is missing"):
        load_policy(run)
    with pytest.raises(FileNotFoundError, match="vreact train modelfree --out"):
        load_policy(tmp_path / "nowhere")


def test_ppo_trains_too(tmp_path):
    run = tmp_path / "ppo"
    summary = main(_cfg(run, algo="ppo", n_steps=16, total_timesteps=32, checkpoint_every=32))
    assert summary["algo"] == "ppo" and summary["num_timesteps"] == 32
    policy, cfg = load_policy(run)
    assert cfg.algo == "ppo" and cfg.batch_size == 4
    assert isinstance(policy.optimizer, torch.optim.Adam)


def test_two_env_processes_with_spawn(tmp_path):
    run = tmp_path / "sub"
    summary = main(_cfg(run, n_envs=2, n_steps=4, total_timesteps=32, checkpoint_every=32))
    assert summary["num_timesteps"] == 32
    assert [r["num_timesteps"] for r in _curve(run)] == [32]
