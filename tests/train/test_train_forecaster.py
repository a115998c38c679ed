"""Forecaster training: it learns, checkpoints, resumes, and refuses to mix runs."""

import json

import pytest

from vreact.data.generate import main as generate
from vreact.forecast.checkpoint import load_forecaster
from vreact.train.forecaster import main as train


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    generate(
        {
            "out": str(out),
            "split": "train",
            "episodes": 6,
            "image_size": 16,
            "workers": 1,
            "progress": False,
            "n_samples": 100,
        }
    )
    return out


def _cfg(data, out, **kw):
    return {
        "data": str(data),
        "out": str(out),
        "image_size": 16,
        "batch_size": 16,
        "val_every": 10,
        "val_batches": 2,
        **kw,
    }


def test_training_reduces_the_loss_and_saves_a_loadable_best(data, tmp_path):
    summary = train(_cfg(data, tmp_path / "run", iterations=60))
    log = [json.loads(x) for x in (tmp_path / "run" / "log.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in log] == [10, 20, 30, 40, 50, 60]
    assert log[-1]["val_l2_position"] < log[0]["val_l2_position"]
    net = load_forecaster(tmp_path / "run")
    assert net.cfg.image_size == 16
    assert summary["best_val_l2_position"] == min(r["val_l2_position"] for r in log)
    assert (tmp_path / "run" / "tb").is_dir()


def test_resume_continues_where_it_stopped(data, tmp_path):
    run = tmp_path / "run"
    train(_cfg(data, run, iterations=20))
    train(_cfg(data, run, iterations=40))  # resume: 20 more, not 40
    log = [json.loads(x) for x in (run / "log.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in log] == [10, 20, 30, 40]


def test_cpp_heads_and_config_refusal(data, tmp_path):
    run = tmp_path / "cpp"
    train(_cfg(data, run, iterations=10, heads="position"))
    assert load_forecaster(run).cfg.heads == ("position",)
    with pytest.raises(ValueError, match="another config"):
        train(_cfg(data, run, iterations=10, lr=0.5))


def test_bad_input(tmp_path):
    with pytest.raises(FileNotFoundError, match="vreact generate"):
        train({"data": str(tmp_path / "nope"), "out": str(tmp_path / "r")})
    with pytest.raises(ValueError, match="unknown training options"):
        train({"data": str(tmp_path), "out": str(tmp_path / "r"), "learning_rate": 1})


def test_init_starts_from_the_given_weights(data, tmp_path):
    import torch

    train(_cfg(data, tmp_path / "a", iterations=10))
    train(_cfg(data, tmp_path / "b", iterations=1, val_every=1, lr=1e-12, init=str(tmp_path / "a")))
    a, b = load_forecaster(tmp_path / "a"), load_forecaster(tmp_path / "b")
    for (name, pa), (_, pb) in zip(a.state_dict().items(), b.state_dict().items(), strict=True):
        if pa.dtype.is_floating_point and "running" not in name:
            torch.testing.assert_close(pa, pb, atol=1e-6, rtol=0)


def test_too_little_data_for_one_batch_is_a_clear_error(data, tmp_path):
    with pytest.raises(ValueError, match="fewer than one batch"):
        train(_cfg(data, tmp_path / "r", iterations=10, batch_size=100000))


def test_several_datasets_train_together(data, tmp_path):
    from vreact.train.forecaster import TrainConfig, _datasets

    both = f"{data},{data}"
    cfg = TrainConfig(data=both, out=str(tmp_path / "r"), val_data=str(data), image_size=16)
    train_set, val_set = _datasets(cfg)
    assert len(train_set) == 2 * len(val_set)  # the two datasets, concatenated
    with pytest.raises(ValueError, match="--val-data"):
        _datasets(TrainConfig(data=both, out=str(tmp_path / "r2"), image_size=16))
    with pytest.raises(FileNotFoundError, match="vreact generate"):
        train({"data": f"{data},{tmp_path / 'nope'}", "out": str(tmp_path / "r3")})
    summary = train(_cfg(both, tmp_path / "r4", val_data=str(data), iterations=10))
    assert summary["iterations"] == 10
