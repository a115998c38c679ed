"""The paper preset end to end from the command line, on tiny settings: record 300 px
frames, train a MobileNetV2 forecaster with ``--preset paper``, train the sampler on it
(``train sampler --forecaster RUN``: the frame size comes from the forecaster's JSON,
never from a flag), evaluate ``ours-full`` with both. Also: a forecaster of another size
and backbone, and a conflicting ``--image-size``, refused with the size to use."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vreact.cli import main


def _run(argv: list[str]) -> None:
    assert main([str(a) for a in argv]) == 0, argv


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


@pytest.fixture(scope="module")
def paper_runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("paper")
    data, fc, sp = tmp / "data", tmp / "fc", tmp / "sp"
    gen = ["generate", "--split", "train", "--episodes", 2, "--policy", "still"]
    _run(gen + ["--image-size", 300, "--out", data, "--no-progress"])
    tf = ["train", "forecaster", "--preset", "paper", "--data", data, "--out", fc]
    _run(tf + ["--iterations", 1, "--batch-size", 2, "--val-every", 1, "--val-batches", 1])
    ts = ["train", "sampler", "--preset", "paper", "--forecaster", fc, "--out", sp]
    ts += ["--updates", 1, "--episodes-per-update", 1, "--workers", 1, "--val-every", 1]
    _run(ts + ["--val-episodes", 1, "--n-samples", 4, "--teacher-samples", 4])
    return tmp, fc, sp


def test_paper_preset_trains_a_300px_mobilenet_forecaster(paper_runs):
    _, fc, _ = paper_runs
    model = _json(fc / "forecaster.json")["model"]
    assert model["image_size"] == 300 and model["backbone"] == "mobilenet_v2"
    assert model["frame"] == "world"  # the paper's direct regression
    cfg = _json(fc / "train_config.json")
    assert cfg["preset"] == "paper" and cfg["optimizer"] == "sgd" and cfg["lr"] == 0.1
    assert cfg["iterations"] == 1 and cfg["batch_size"] == 2  # the flags win over the preset


def test_sampler_trains_on_the_forecasters_frame_size(paper_runs):
    _, _, sp = paper_runs
    cfg = _json(sp / "train_config.json")
    assert cfg["image_size"] == 300 and cfg["preset"] == "paper"
    assert cfg["entropy_weight"] == 0.5 and cfg["imitation_weight"] == 0.0  # the paper's
    assert _json(sp / "summary.json")["updates"] == 1
    assert (sp / "sampler.safetensors").is_file()


def test_ours_full_evaluates_with_the_paper_models(paper_runs):
    tmp, fc, sp = paper_runs
    out = tmp / "eval"
    argv = ["evaluate", "--agent", "ours-full", "--forecaster", fc, "--sampler-run", sp]
    _run(
        argv + ["--episodes", 1, "--split", "val", "--n-samples", 8, "--out", out, "--no-progress"]
    )
    rows = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(rows) == 1 and rows[0]["steps"] >= 1 and "forecast_position_l2" in rows[0]
    cfg = _json(out / "config.json")
    assert cfg["agent"] == "ours-full" and cfg["env_config"]["image_size"] == 300
    assert _json(out / "summary.json")["episodes_done"] == 1


def test_a_conflicting_image_size_is_refused_naming_the_checkpoints(paper_runs, capsys):
    tmp, fc, _ = paper_runs
    argv = ["evaluate", "--agent", "ours-uniform", "--forecaster", str(fc), "--episodes", "1"]
    argv += ["--image-size", "64", "--out", str(tmp / "bad"), "--no-progress"]
    assert main(argv) == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--image-size 64" in last and "300 px" in last and str(fc) in last


def test_train_sampler_takes_any_forecasters_size_and_backbone(tmp_path):
    import torch

    from vreact.forecast.checkpoint import save_forecaster
    from vreact.forecast.model import Forecaster, ForecasterConfig

    torch.manual_seed(0)
    fc = tmp_path / "fc96"
    save_forecaster(Forecaster(ForecasterConfig(backbone="keypoint_cnn", image_size=96)), fc)
    sp = tmp_path / "sp"
    ts = ["train", "sampler", "--forecaster", fc, "--out", sp, "--updates", 1]
    ts += ["--episodes-per-update", 1, "--workers", 1, "--val-every", 1, "--val-episodes", 1]
    _run(ts + ["--n-samples", 4, "--teacher-samples", 4])
    assert _json(sp / "train_config.json")["image_size"] == 96


def test_experiment_renders_at_the_size_of_the_models_given(paper_runs):
    tmp, fc, _ = paper_runs
    out = tmp / "exp"
    ex = ["experiment", "horizon", "--forecaster", fc, "--only", "ours-uniform_N8_H1"]
    _run(ex + ["--episodes", 1, "--n-samples", 8, "--out", out, "--no-progress"])
    assert _json(out / "experiment.json")["settings"]["image_size"] == 300  # not cpu's 64
    assert _json(out / "ours-uniform_N8_H1" / "summary.json")["episodes_done"] == 1
