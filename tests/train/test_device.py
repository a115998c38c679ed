"""``--device`` (issue 35, item 6) on a machine without a GPU: every trainer takes the
option, records it where it ran, keeps it out of the run's identity (a run made before the
option resumes), refuses a device this machine lacks with the fix, and an experiment hands
its device to the trainers it runs without changing their recipe."""

from __future__ import annotations

import json

import pytest
import torch

from vreact.errors import UsageError
from vreact.experiments import runner as ER
from vreact.experiments.retrain import Step
from vreact.train.forecaster import TrainConfig, to_device
from vreact.train.sampler_config import SamplerTrainConfig

NO_GPU = not torch.cuda.is_available()


@pytest.mark.skipif(not NO_GPU, reason="this machine has a CUDA GPU")
def test_a_missing_gpu_is_refused_with_the_fix():
    with pytest.raises(UsageError, match="no CUDA GPU on this machine; use --device cpu"):
        TrainConfig(data="d", out="o", device="cuda")
    with pytest.raises(UsageError, match="no CUDA GPU on this machine; use --device cpu"):
        SamplerTrainConfig(forecaster="f", out="o", device="cuda")
    from vreact.train.long_head import main as long_head

    with pytest.raises(UsageError, match="no CUDA GPU on this machine; use --device cpu"):
        long_head({"out": "o", "device": "cuda", "progress": False})


def test_to_device_moves_tensors_and_keeps_the_rest():
    batch = {"frames": torch.zeros(2, 9, 4, 4, dtype=torch.uint8), "episode": [3, 4]}
    moved = to_device(batch, "cpu")
    assert moved["frames"] is batch["frames"]  # on the cpu: the same tensor, nothing copied
    assert moved["episode"] == [3, 4]
    assert to_device(batch, "meta")["frames"].device.type == "meta"


def test_a_forecaster_run_from_before_the_option_resumes(tmp_path):
    """train_config.json without ``device`` (every run before it) is the same run."""
    from vreact.train.forecaster import train

    cfg = TrainConfig(data=str(tmp_path / "data"), out=str(tmp_path / "run"), iterations=5)
    run = tmp_path / "run"
    run.mkdir()
    saved = {k: v for k, v in json.loads(json.dumps(cfg.__dict__)).items() if k != "device"}
    (run / "train_config.json").write_text(json.dumps(saved))
    # the identity check passes; training then stops at the missing recordings
    with pytest.raises((FileNotFoundError, UsageError, ValueError)) as got:
        train(cfg, progress=False)
    assert "another" not in str(got.value) and "device" not in str(got.value)


def _fake_retrain(tmp_path, monkeypatch) -> tuple[dict, object, list]:
    """Three retrain steps whose jobs only record the call they get: (calls, root, steps)."""
    calls: dict[str, dict] = {}

    def job(kind):
        def run(cfg):
            calls[kind] = dict(cfg)
            out = tmp_path / "exp" / "models" / "c" / kind
            out.mkdir(parents=True, exist_ok=True)
            return {"ok": True}

        return run

    monkeypatch.setattr(ER, "step_job", job)
    monkeypatch.setattr(ER, "missing_model_files", lambda out, role: [])
    (tmp_path / "exp").mkdir()
    (tmp_path / "exp" / "experiment.json").write_text("{}")
    root = tmp_path / "exp" / "models" / "c"
    steps = [
        Step("generate", str(root / "generate"), {"split": "train", "out": str(root / "g")}),
        Step("forecaster", str(root / "forecaster"), {"data": "x", "out": str(root / "f")}),
        Step("sampler", str(root / "sampler"), {"forecaster": "f", "out": str(root / "s")}),
    ]
    return calls, root, steps


def test_an_experiment_hands_its_device_to_the_trainers_not_to_their_recipe(tmp_path, monkeypatch):
    calls, root, steps = _fake_retrain(tmp_path, monkeypatch)
    for s in steps:
        assert ER.run_step(s, {"device": "cpu", "backend": "process"}) == "ran"
    assert "device" not in calls["generate"]
    assert calls["forecaster"]["device"] == calls["sampler"]["device"] == "cpu"
    for s in steps:  # the recipe each step is resumed by holds no device
        marker = json.loads((root / (s.out.rsplit("/", 1)[1] + ER.STEP_SUFFIX)).read_text())
        assert "device" not in marker["cfg"]
        assert ER.run_step(s, {"device": "cuda:3"}) == "done"  # another device: done still


def test_no_progress_reaches_the_retrain_steps_not_their_recipe(tmp_path, monkeypatch):
    calls, root, steps = _fake_retrain(tmp_path, monkeypatch)
    for s in steps:
        assert ER.run_step(s, {"progress": False, "backend": "process"}) == "ran"
        marker = json.loads((root / (s.out.rsplit("/", 1)[1] + ER.STEP_SUFFIX)).read_text())
        assert "progress" not in marker["cfg"]  # a bar is not part of the recipe
    assert [calls[k]["progress"] for k in ("generate", "forecaster", "sampler")] == [False] * 3
    # the trainers take it as the bar's switch, not as a recipe field
    from vreact.train import forecaster, sampler

    with pytest.raises(FileNotFoundError, match="no dataset directory"):
        forecaster.main(
            {"data": str(tmp_path / "none"), "out": str(tmp_path / "f"), "progress": False}
        )
    with pytest.raises(ValueError, match="--forecaster RUN is required"):
        sampler.main({"out": str(tmp_path / "s"), "progress": False})
